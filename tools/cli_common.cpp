#include "cli_common.hpp"

#include <charconv>
#include <cmath>
#include <cstdio>

#include "aldmp/envelope.hpp"
#include "aldmp/error.hpp"

namespace aldmp::cli {

std::vector<OptionSpec> csv_option_specs() {
  return {
      {"--time-column", "", "INDEX", "0-based column of the time stamps (default 0)"},
      {"--time-scale", "", "K", "multiply the time column by K, e.g. 1e-3 for ms (default 1)"},
      {"--columns", "", "A,B,..", "degrees of freedom to take, by header name (default: all)"},
  };
}

CsvOptions csv_options(const Arguments& args) {
  CsvOptions options;
  if (const auto column = args.integer("--time-column", 0, bounds::kMaxTimeColumn)) {
    options.time_column = *column;
  }
  if (const auto scale =
          args.bounded("--time-scale", bounds::kMinTimeScale, bounds::kMaxTimeScale)) {
    options.time_scale = *scale;
  }
  if (auto columns = args.names("--columns")) options.columns = std::move(*columns);
  return options;
}

std::vector<OptionSpec> rollout_option_specs() {
  return {
      {"--rate", "", "HZ", "control rate of the stepper (default 1000)"},
      {"--start", "", "A,B,..", "start position (default: the primitive's)"},
      {"--goal", "", "A,B,..", "goal position (default: the primitive's)"},
      {"--speed-scale", "", "K", "multiply the speed along the path by K > 0 (default 1)"},
      {"--integrator", "", "erk|cvode", "ARKODE ERK fixed step or CVODE Adams (default erk)"},
      {"--max-time", "", "SEC", "stop at this time if not finished (default 3 T / K + 1 s)"},
  };
}

RolloutOptions rollout_options(const Arguments& args) {
  RolloutOptions options;
  if (const auto rate = args.bounded("--rate", bounds::kMinRate, bounds::kMaxRate)) {
    options.stepper.period = 1.0 / *rate;
  }
  if (const auto start = args.reals("--start", bounds::kMaxPosition)) options.start = *start;
  if (const auto goal = args.reals("--goal", bounds::kMaxPosition)) options.goal = *goal;
  if (const auto scale =
          args.bounded("--speed-scale", bounds::kMinSpeedScale, bounds::kMaxSpeedScale)) {
    options.speed_scale = *scale;
  }
  if (const auto integrator = args.text("--integrator")) {
    if (*integrator == "erk") {
      options.stepper.integrator = Integrator::kErk;
    } else if (*integrator == "cvode") {
      options.stepper.integrator = Integrator::kCvode;
    } else {
      throw UsageError("option --integrator: '" + *integrator + "' is not erk or cvode");
    }
  }
  if (const auto max_time = args.real("--max-time", Arguments::Range::kPositive)) {
    if (*max_time > bounds::kMaxTime) {
      throw UsageError("option --max-time: must be in (0, " + short_number(bounds::kMaxTime) +
                       "], got '" + *args.text("--max-time") + "'");
    }
    options.max_time = *max_time;
  }
  return options;
}

namespace {

void check_rollout_length(const Primitive& primitive, const RolloutOptions& options,
                          const std::string& input) {
  const double max_time =
      options.max_time.value_or(3.0 * primitive.duration() / options.speed_scale + 1.0);
  const double samples = max_time / options.stepper.period;
  if (!(samples <= bounds::kMaxRolloutSamples)) {
    throw Error(input + ": a rollout of up to " + short_number(max_time) + " s at " +
                short_number(1.0 / options.stepper.period) + " Hz is " + short_number(samples) +
                " samples, more than " + short_number(bounds::kMaxRolloutSamples) +
                " (T = " + short_number(primitive.duration()) +
                " s): lower --rate or --max-time, or raise --speed-scale");
  }
}

void check_finite(const Trajectory& trajectory, const std::string& input) {
  for (int k = 0; k < trajectory.samples(); ++k) {
    if (!trajectory.position.row(k).allFinite() || !trajectory.velocity.row(k).allFinite() ||
        !trajectory.acceleration.row(k).allFinite() || !std::isfinite(trajectory.arc_speed[k]) ||
        !std::isfinite(trajectory.arc_length[k]) || !std::isfinite(trajectory.phase[k])) {
      throw Error(input + ": the rollout is not finite at t = " + short_number(trajectory.time[k]) +
                  " s (the primitive's motion overflows); nothing written");
    }
  }
}

}  // namespace

Trajectory checked_rollout(const Primitive& primitive, const RolloutOptions& options,
                           const std::string& input) {
  check_plausible(primitive, input);
  check_rollout_length(primitive, options, input);
  Trajectory trajectory;
  try {
    trajectory = rollout(primitive, options);
  } catch (const Error& e) {
    throw Error(input + ": " + e.what());
  }
  check_finite(trajectory, input);
  return trajectory;
}

void check_rollout_dofs(const RolloutOptions& options, const Primitive& primitive) {
  for (const auto& [name, values] :
       {std::pair{"--start", &options.start}, {"--goal", &options.goal}}) {
    if (values->size() != 0 && values->size() != primitive.dofs()) {
      throw UsageError(std::string("option ") + name + ": " + std::to_string(values->size()) +
                       " values, the primitive has " + std::to_string(primitive.dofs()) +
                       " degrees of freedom");
    }
  }
}

void append(std::vector<OptionSpec>& to, const std::vector<OptionSpec>& more) {
  to.insert(to.end(), more.begin(), more.end());
}

void append_number(std::string& out, double value) {
  char buffer[32];
  const auto result =
      std::to_chars(buffer, buffer + sizeof buffer, value, std::chars_format::general, 17);
  out.append(buffer, result.ptr);
}

std::string format_number(double value) {
  std::string out;
  append_number(out, value);
  return out;
}

std::string short_number(double value, int digits) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.*g", digits, value);
  return buffer;
}

std::string join_numbers(const Eigen::VectorXd& values, const char* separator) {
  std::string out;
  for (Eigen::Index i = 0; i < values.size(); ++i) {
    if (i > 0) out += separator;
    out += short_number(values[i]);
  }
  return out;
}

std::string trajectory_csv(const Trajectory& trajectory) {
  const Eigen::Index dofs = trajectory.position.cols();
  std::string out = "t,phase,s,sdot";
  for (const char* prefix : {"pos_", "vel_", "acc_"}) {
    for (Eigen::Index j = 1; j <= dofs; ++j) out += "," + std::string(prefix) + std::to_string(j);
  }
  out += "\n";
  out.reserve(out.size() + static_cast<std::size_t>(trajectory.samples()) *
                               static_cast<std::size_t>(4 + 3 * dofs) * 24);
  for (int k = 0; k < trajectory.samples(); ++k) {
    append_number(out, trajectory.time[k]);
    for (const double value :
         {trajectory.phase[k], trajectory.arc_length[k], trajectory.arc_speed[k]}) {
      out += ',';
      append_number(out, value);
    }
    for (const Eigen::MatrixXd* block :
         {&trajectory.position, &trajectory.velocity, &trajectory.acceleration}) {
      for (Eigen::Index j = 0; j < dofs; ++j) {
        out += ',';
        append_number(out, (*block)(k, j));
      }
    }
    out += '\n';
  }
  return out;
}

std::string file_stem(const std::string& path) {
  const auto slash = path.find_last_of('/');
  std::string base = slash == std::string::npos ? path : path.substr(slash + 1);
  const auto dot = base.find_last_of('.');
  if (dot != std::string::npos && dot > 0) base.erase(dot);
  return base;
}

double polyline_length(const Demonstration& demo) {
  double length = 0.0;
  for (int k = 1; k < demo.samples(); ++k) {
    length += (demo.positions.row(k) - demo.positions.row(k - 1)).norm();
  }
  return length;
}

}  // namespace aldmp::cli
