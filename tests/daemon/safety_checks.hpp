#pragma once
// What the random-command safety tests check on every tick, shared by joint mode
// (test_safety.cpp) and pose mode (test_safety_pose.cpp): docs/daemon.md, "What aldmpd
// guarantees".
#include <cstddef>
#include <functional>
#include <limits>
#include <string>

#include <Eigen/Core>

#include "aldmp/stepper.hpp"

namespace aldmp::test {

// The seeds to run: 1 .. ALDMP_SAFETY_SEEDS (default `fallback`, `sanitized` under
// AddressSanitizer), or only ALDMP_SAFETY_SEED (a failure's seed, to reproduce it alone).
struct SeedRange {
  unsigned first = 1;
  unsigned last = 0;
  unsigned count() const { return last >= first ? last - first + 1 : 0; }
};
SeedRange safety_seeds(unsigned fallback, unsigned sanitized);

// The limits of a group of components that share norm limits (a joint: one component; the
// linear or the angular part of a pose: three).
struct NormLimits {
  double velocity = 0.0;
  double acceleration = 0.0;
  double jerk = std::numeric_limits<double>::infinity();  // Inf: not checked
};

using Values = Eigen::Ref<const Eigen::VectorXd>;

// One setpoint of a group: finite, |v| and |a| within the limits (relative slack 1e-9).
// nullptr if so, else what failed.
const char* value_violation(const Values& v, const Values& a, const NormLimits& limits);

// Two setpoints of a group one period dt apart: |moved| <= v_max dt, |v1 - v0| <= a_max dt and
// |a1 - a0| <= j_max dt;
// `moved` (the position's change; for an orientation the rotation vector of q1 q0^-1) as the
// velocities say by the trapezoid, per component within the supervisor's continuity bound
// min(10 a_max dt^2, v_max dt / 4), and the velocity as the accelerations say to a_max dt (the
// supervisor's brake steps the acceleration to -a_max; a motion's own is far smoother).
// nullptr if so, else what failed.
const char* step_violation(const Values& moved, const Values& v0, const Values& a0, const Values& v1,
                           const Values& a1, const NormLimits& limits, double dt, double agreement = 1.0);

// The published setpoints as the check after a STOP reads them.
struct Trace {
  std::size_t size = 0;
  std::function<MotionState(std::size_t)> state;
  std::function<bool(std::size_t)> at_rest;            // zero velocity
  std::function<bool(std::size_t, std::size_t)> same;  // the same position (pose) at both
};

// The setpoints from `stopped_at` (the first after an accepted STOP) on: none running, settling
// or approaching; at rest by setpoint `deadline` (npos: not checked) and not moving from then
// on. Empty if so, else what and where.
std::string after_stop(const Trace& trace, std::size_t stopped_at, std::size_t deadline = std::string::npos);

}  // namespace aldmp::test
