#pragma once
// The command intake of aldmpd as the LCM thread drives it (CommandIntake::on_target /
// on_phase with the raw bytes of a message), over an Executive of two small primitives fitted
// in memory, whose setpoints go nowhere. Each input gets a fresh intake (so a crash reproduces
// from its one file); the commands it queued are drained and checked: whatever the intake
// lets through to the tick must be finite and name a loaded primitive.
#include <cmath>
#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "aldmp/executive/executive.hpp"
#include "aldmp/executive/executive_node.hpp"
#include "aldmp/fit.hpp"
#include "fuzz_target.hpp"

namespace aldmp::fuzz {

class NullSink final : public SetpointSink {
 public:
  void publish(const Setpoint&, const SetpointInfo&) noexcept override {}
};

// "line": (0, 0) -> (0.5, -0.3) in 1 s; "arc": a quarter circle of radius 0.4 in 1.5 s.
inline std::vector<Primitive> primitives() {
  const auto demo = [](double duration, auto path) {
    Demonstration d;
    const int samples = 201;
    d.time = Eigen::VectorXd::LinSpaced(samples, 0.0, duration);
    d.positions.resize(samples, 2);
    for (int k = 0; k < samples; ++k) {
      const double u = static_cast<double>(k) / (samples - 1);
      const double s = u * u * u * (10.0 + u * (-15.0 + 6.0 * u));  // minimum jerk
      d.positions.row(k) = path(s).transpose();
    }
    return d;
  };
  constexpr double kQuarter = 1.5707963267948966;
  FitOptions options;
  options.basis_count = 10;
  options.name = "line";
  std::vector<Primitive> out;
  out.push_back(
      fit(demo(1.0, [](double s) { return Eigen::Vector2d(0.5 * s, -0.3 * s); }), options));
  options.name = "arc";
  out.push_back(fit(demo(1.5,
                         [&](double s) {
                           return Eigen::Vector2d(0.4 * std::cos(kQuarter * s),
                                                  0.4 * std::sin(kQuarter * s));
                         }),
                    options));
  return out;
}

// Position limits [-1, 1] per DOF, so that goals and starts outside them are refused.
inline ExecutiveOptions options() {
  ExecutiveOptions out;
  out.limits.position_min = Eigen::Vector2d(-1.0, -1.0);
  out.limits.position_max = Eigen::Vector2d(1.0, 1.0);
  return out;
}

inline Executive& executive() {
  static NullSink sink;
  static Executive instance(primitives(), options(), sink);
  return instance;
}

// The commands queued for the tick, removed and checked.
inline void drain_and_check(Executive& executive) {
  Command command;
  std::uint64_t newest_halt = 0;
  std::uint64_t newest_stop = 0;
  (void)executive.inbox().take_halts(newest_halt, newest_stop);
  while (executive.inbox().pop_halt(command)) {
    require(command.kind == CommandKind::kStop || command.kind == CommandKind::kPause,
            "a halt that is neither stop nor pause");
  }
  while (executive.inbox().pop(command)) {
    require(command.primitive >= -1 && command.primitive < executive.primitive_count() + 2,
            "a command names no loaded primitive");
    const bool uses_value = command.kind == CommandKind::kSpeed ||
                            command.kind == CommandKind::kSeekPhase ||
                            command.kind == CommandKind::kSeekArcLength;
    require(!uses_value || std::isfinite(command.value),
            "a command with a non-finite value was queued");
    for (int j = 0; j < executive.dofs(); ++j) {
      require(!command.has_start || std::isfinite(command.start_position[j]),
              "a command with a non-finite start was queued");
      require(!command.has_goal || std::isfinite(command.goal[j]),
              "a command with a non-finite goal was queued");
    }
  }
}

}  // namespace aldmp::fuzz
