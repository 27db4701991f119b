// Tick compute time of aldmpd's executive for a 7-DOF, N = 50 primitive (docs/daemon.md).
//   aldmpd_bench_tick [--ticks N] [--lcm-url URL]
// Fits data/arm7.csv with 50 basis functions, then times Executive::tick() while the motion
// runs (a goal change, a pause/resume and a restart every 4 s of motion), back to back and at
// 1 kHz with absolute-deadline sleeps in between (N ticks each: N ms of wall time). Three sinks:
// none (the tick alone), encoding the lcmt_setpoint into a buffer, and the daemon's publisher
// (encode + lcm_publish) when
// --lcm-url is given (udpm: run it in a network namespace, see docs/daemon.md).
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include <lcm/lcm-cpp.hpp>

#include "aldmp/demonstration.hpp"
#include "aldmp/error.hpp"
#include "aldmp/executive/executive.hpp"
#include "aldmp/executive/executive_node.hpp"
#include "aldmp/executive/realtime.hpp"
#include "aldmp/fit.hpp"

namespace {

class NullSink final : public aldmp::SetpointSink {
 public:
  void publish(const aldmp::Setpoint& setpoint, const aldmp::SetpointInfo&) noexcept override {
    checksum_ += setpoint.position[0];
  }
  double checksum_ = 0.0;
};

// What LcmSetpointPublisher does before lcm_publish.
class EncodeSink final : public aldmp::SetpointSink {
 public:
  explicit EncodeSink(int dofs) {
    message_.primitive = "arm7_n50";
    message_.num_dofs = dofs;
    message_.joint_names = aldmp::joint_names({}, dofs);  // one per DOF, as the daemon's
    message_.position.assign(static_cast<std::size_t>(dofs), 0.0);
    message_.velocity = message_.position;
    message_.acceleration = message_.position;
    buffer_.resize(static_cast<std::size_t>(message_.getEncodedSize()));
  }
  void publish(const aldmp::Setpoint& setpoint, const aldmp::SetpointInfo& info) noexcept override {
    message_.tick = info.tick;
    message_.utime = info.utime;
    for (int j = 0; j < message_.num_dofs; ++j) {
      message_.position[static_cast<std::size_t>(j)] = setpoint.position[j];
      message_.velocity[static_cast<std::size_t>(j)] = setpoint.velocity[j];
      message_.acceleration[static_cast<std::size_t>(j)] = setpoint.acceleration[j];
    }
    message_.encode(buffer_.data(), 0, static_cast<int>(buffer_.size()));
  }

 private:
  aldmp::lcmt_setpoint message_;
  std::vector<std::uint8_t> buffer_;
};

aldmp::Command command(aldmp::CommandKind kind, std::int64_t sequence) {
  aldmp::Command c;
  c.kind = kind;
  c.sequence = sequence;
  c.primitive = 0;
  return c;
}

struct Result {
  double p50, p99, max;
};

// Back to back, or (sleeping) at the real rate with absolute-deadline sleeps as aldmpd does,
// where each tick starts with the caches cooled by the sleep.
Result time_ticks(const aldmp::Primitive& primitive, aldmp::SetpointSink& sink, int ticks,
                  bool sleeping) {
  // Wide position limits: each cycle restarts from where the last one left the motion, and
  // with the derived ones the motion drifts into a limit within three cycles, where the
  // supervisor brakes and holds (and the restarts that follow are refused). Velocity,
  // acceleration and jerk limits are derived as in aldmpd.
  aldmp::ExecutiveOptions options;
  options.limits.position_min = Eigen::VectorXd::Constant(primitive.dofs(), -1e3);
  options.limits.position_max = Eigen::VectorXd::Constant(primitive.dofs(), 1e3);
  aldmp::Executive executive({primitive}, options, sink);
  aldmp::MonotonicClock clock;
  const std::int64_t origin = sleeping ? clock.now() : 0;
  executive.begin(origin, 0);
  std::vector<std::int64_t> samples;
  samples.reserve(static_cast<std::size_t>(ticks));
  std::int64_t sequence = 0;
  int refused = 0;
  aldmp::Command goal = command(aldmp::CommandKind::kSetGoal, 0);
  goal.has_goal = true;
  for (int j = 0; j < primitive.dofs(); ++j) {
    goal.goal[static_cast<std::size_t>(j)] = primitive.data().goal[j] + 0.05;
  }
  for (int n = 1; n <= ticks; ++n) {
    // A motion cycle of 4 s: start, goal change at 1 s, pause at 2 s, resume at 2.5 s.
    switch (n % 4000) {
      case 1: executive.submit(command(aldmp::CommandKind::kStart, ++sequence)); break;
      case 1000:
        goal.sequence = ++sequence;
        executive.submit(goal);
        break;
      case 2000: executive.submit(command(aldmp::CommandKind::kPause, ++sequence)); break;
      case 2500: executive.submit(command(aldmp::CommandKind::kResume, ++sequence)); break;
      default: break;
    }
    const std::int64_t deadline = origin + static_cast<std::int64_t>(n) * executive.period_ns();
    if (sleeping) clock.sleep_until(deadline);
    const std::int64_t begin = clock.now();
    executive.tick(sleeping ? std::max(begin, deadline) : deadline);
    samples.push_back(clock.now() - begin);
    aldmp::CommandOutcome outcome;
    while (executive.outcomes().try_pop(outcome)) {
      if (outcome.rejection != aldmp::Rejection::kNone) ++refused;
    }
  }
  if (refused != 0 || executive.counters().supervisor_faults != 0) {
    std::fprintf(stderr,
                 "aldmpd_bench_tick: %d commands refused, %lld supervisor faults: the timed motion "
                 "is not the one described\n",
                 refused, static_cast<long long>(executive.counters().supervisor_faults));
  }
  std::sort(samples.begin(), samples.end());
  const auto at = [&](double q) {
    return 1e-3 *
           static_cast<double>(
               samples[static_cast<std::size_t>(q * static_cast<double>(samples.size() - 1))]);
  };
  return {at(0.5), at(0.99), 1e-3 * static_cast<double>(samples.back())};
}

void print(const char* what, const Result& r) {
  std::printf("%-34s p50 %7.2f us   p99 %7.2f us   max %8.2f us\n", what, r.p50, r.p99, r.max);
}

}  // namespace

int main(int argc, char** argv) {
  try {
    int ticks = 60000;
    std::string url;
    for (int i = 1; i < argc; ++i) {
      if (std::strcmp(argv[i], "--ticks") == 0 && i + 1 < argc) {
        ticks = std::max(100, std::atoi(argv[++i]));
      } else if (std::strcmp(argv[i], "--lcm-url") == 0 && i + 1 < argc) {
        url = argv[++i];
      } else {
        std::fprintf(stderr, "usage: aldmpd_bench_tick [--ticks N] [--lcm-url URL]\n");
        return 2;
      }
    }
    aldmp::FitOptions options;
    options.basis_count = 50;
    options.name = "arm7_n50";
    const aldmp::Primitive primitive =
        aldmp::fit(aldmp::read_csv(std::string(ALDMP_DATA_DIR) + "/arm7.csv"), options);
    std::printf("aldmpd tick compute time, %s: %d DOF, N = %d, ERK order 4, 1 kHz; %d ticks\n",
                primitive.name().c_str(), primitive.dofs(), primitive.basis_count(), ticks);
    for (const bool sleeping : {false, true}) {
      std::printf("%s\n", sleeping ? "at 1 kHz, sleeping to each deadline (as in aldmpd):"
                                   : "back to back (warm caches):");
      NullSink null_sink;
      print("  tick (no publishing)", time_ticks(primitive, null_sink, ticks, sleeping));
      EncodeSink encode_sink(primitive.dofs());
      print("  tick + encode lcmt_setpoint", time_ticks(primitive, encode_sink, ticks, sleeping));
      if (!url.empty()) {
        lcm::LCM lcm(url);
        if (!lcm.good()) throw aldmp::Error("cannot open LCM at '" + url + "'");
        aldmp::LcmSetpointPublisher publisher(lcm, std::string(aldmp::wire::kSetpointChannel),
                                              {primitive.name()}, primitive.dofs());
        print(("  tick + encode + lcm_publish (" + url.substr(0, url.find(':')) + ")").c_str(),
              time_ticks(primitive, publisher, ticks, sleeping));
      }
    }
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "aldmpd_bench_tick: %s\n", e.what());
    return 1;
  }
}
