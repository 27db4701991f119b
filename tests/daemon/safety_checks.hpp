#pragma once
// What the random-command safety tests check on every tick, shared by joint mode
// (test_safety.cpp) and pose mode (test_safety_pose.cpp): docs/daemon.md, "What aldmpd
// guarantees".
#include <cstddef>
#include <cstdint>
#include <functional>
#include <limits>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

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
const char* step_violation(const Values& moved, const Values& v0, const Values& a0,
                           const Values& v1, const Values& a1, const NormLimits& limits, double dt,
                           double agreement = 1.0);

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
std::string after_stop(const Trace& trace, std::size_t stopped_at,
                       std::size_t deadline = std::string::npos);

// A setpoint as a client receives it over LCM (test_daemon_random.cpp): joint mode, the DOFs in
// position, velocity and acceleration; pose mode, the linear parts there (3) and the
// orientation and the angular parts beside. Ticks may have gaps (ticks the daemon skipped,
// datagrams lost).
struct StreamPoint {
  std::int64_t tick = 0;
  std::int64_t utime = 0;  // the time the setpoint is for [us since the epoch]
  MotionState state = MotionState::kIdle;
  Eigen::VectorXd position, velocity, acceleration;
  Eigen::Quaterniond orientation = Eigen::Quaterniond::Identity();
  Eigen::Vector3d angular_velocity = Eigen::Vector3d::Zero();
  Eigen::Vector3d angular_acceleration = Eigen::Vector3d::Zero();
  bool at_rest() const { return velocity.isZero(0.0) && angular_velocity.isZero(0.0); }
  bool same_place(const StreamPoint& other) const {
    return position == other.position && orientation.coeffs() == other.orientation.coeffs();
  }
};

// The limits a stream is checked against, as the daemon reports them in force.
struct StreamLimits {
  bool pose = false;
  Eigen::VectorXd position_min, position_max;  // per DOF; pose: the workspace box
  std::vector<NormLimits> groups;              // joint: one per DOF; pose: linear, angular
  double dt = 1e-3;
  double agreement =
      1.0;  // v as a says within agreement a_max dt (pose mode: 2, see test_safety_pose.cpp)
};

// Every invariant of one received setpoint, and of the step from `previous` (nullptr: none)
// to it: finite; inside the position limits (the box); per group |v| <= v_max, |a| <= a_max
// (value_violation); pose: a unit quaternion within 1e-9 and no sign flip; one tick apart,
// step_violation() (the position as v says, the rotation vector 2 log(q1 q0^-1) as omega
// says); k > 1 ticks apart (skipped or lost), |dp| <= k v_max dt, |dv| <= k a_max dt,
// |da| <= k j_max dt per group. Empty, or the invariant broken with the values at both.
std::string stream_violation(const StreamLimits& limits, const StreamPoint* previous,
                             const StreamPoint& point);

// The largest |v| / v_max and |a| / a_max over the groups of one setpoint.
void stream_ratios(const StreamLimits& limits, const StreamPoint& point, double& velocity,
                   double& acceleration);

// A StreamPoint in words (tick, state, p, v, a; pose: q, omega, alpha), for failure messages.
std::string describe(const StreamPoint& point);

}  // namespace aldmp::test
