// aldmp compare: how far one joint path is from another (docs/cli.md, "Teach and repeat"): a
// replayed motion against the taught one, each a CSV or an LCM log of a driver's statuses (cut
// to its motion as `aldmp fit` cuts it). Timing is ignored: the distance of every sample of each
// path to the other's polyline.
#include <algorithm>
#include <cmath>
#include <iostream>

#include "aldmp/error.hpp"
#include "aldmp/lcm_log.hpp"
#include "cli_common.hpp"
#include "teach.hpp"

namespace aldmp::cli {
namespace {

const CommandSpec& compare_spec() {
  static const CommandSpec spec{
      "compare",
      "A B [--channel C] [--within PERCENT]",
      "how far one joint path is from another (a replay against the taught motion)",
      "A and B: demonstration CSVs or LCM logs of a driver's status (cut to the motion as\n"
      "`aldmp fit` cuts them; --channel as there, for both). Prints the largest and the RMS\n"
      "distance of the samples of each path to the other's polyline (timing ignored), in the\n"
      "units and in % of B's path length. --within PERCENT: exit 1 if the largest is above it.",
      {
          {"--channel", "-c", "C", "LCM logs: the status channel (default: the only known one)"},
          {"--within", "", "PERCENT",
           "exit 1 if the largest distance is above PERCENT % of B's length"},
      },
      2,
      2};
  return spec;
}

Demonstration read_path(const std::string& input, const std::string& channel) {
  if (!is_lcm_log(input)) return read_csv(input);
  LogInput log;
  log.channel = channel;
  std::string summary;
  return read_status_log(input, log, summary);
}

// Distance of a point to the polyline of `path`.
double distance_to(const Eigen::VectorXd& q, const Demonstration& path) {
  double nearest = INFINITY;
  for (int i = 0; i + 1 < path.samples(); ++i) {
    const Eigen::VectorXd a = path.positions.row(i);
    const Eigen::VectorXd step = path.positions.row(i + 1).transpose() - a;
    const double span = step.squaredNorm();
    const double w = span > 0.0 ? std::clamp((q - a).dot(step) / span, 0.0, 1.0) : 0.0;
    nearest = std::min(nearest, (q - (a + w * step)).norm());
  }
  return nearest;
}

struct Distances {
  double largest = 0.0;
  double sum_squares = 0.0;
  int count = 0;
};

void add_distances(const Demonstration& from, const Demonstration& to, Distances& out) {
  for (int k = 0; k < from.samples(); ++k) {
    const double d = distance_to(from.positions.row(k).transpose(), to);
    out.largest = std::max(out.largest, d);
    out.sum_squares += d * d;
    ++out.count;
  }
}

}  // namespace

int aldmp_compare_main(int argc, char** argv) {
  const CommandSpec& spec = compare_spec();
  const Arguments args = Arguments::parse(spec, argc, argv);
  if (args.help()) {
    std::cout << help_text(spec);
    return 0;
  }
  const auto within = args.bounded("--within", 0.0, 100.0);
  const std::string channel = args.text("--channel").value_or("");
  const std::string& name_a = args.positional()[0];
  const std::string& name_b = args.positional()[1];
  const Demonstration a = read_path(name_a, channel);
  const Demonstration b = read_path(name_b, channel);
  if (a.dofs() != b.dofs()) {
    throw Error(name_a + " has " + std::to_string(a.dofs()) + " joints, " + name_b + " has " +
                std::to_string(b.dofs()));
  }
  Distances d;
  add_distances(a, b, d);
  add_distances(b, a, d);
  const double length = polyline_length(b);
  const double rms = std::sqrt(d.sum_squares / std::max(1, d.count));
  const double percent = length > 0.0 ? 100.0 * d.largest / length : INFINITY;
  std::cout << name_a << " vs " << name_b << ": largest distance " << short_number(d.largest, 3)
            << " (" << short_number(percent, 3) << "% of the length " << short_number(length, 4)
            << "), RMS " << short_number(rms, 3) << "; " << a.samples() << " and " << b.samples()
            << " samples\n";
  if (within && !(percent <= *within)) {
    std::cerr << "aldmp compare: the paths differ by " << short_number(percent, 3)
              << "% of the length, more than --within " << short_number(*within) << "%\n";
    return 1;
  }
  return 0;
}

}  // namespace aldmp::cli
