#pragma once
// The safety supervisor (issue 21): the last stage of every tick, in joint and pose mode alike.
// Whatever produced the setpoint (a primitive, an approach, a recovery move), the supervisor
// admits it only if the published stream stays
//   - finite,
//   - inside the position limits, with a braking reserve: from every admitted state the brake
//     below comes to rest inside them,
//   - within the velocity, acceleration and jerk limits (norms for a group of components, e.g.
//     the linear velocity of a pose), with a velocity reserve (the brake's first ramp of the
//     acceleration must not take |v| above v_max), and continuous: |v - v_prev| <= a_max dt,
//     |p - p_prev| <= v_max dt per tick, and the position moving as the velocities say
//     (|p - p_prev - (v_prev + v) dt / 2| <= min(10 a_max dt^2, v_max dt / 4)).
// An acceleration or a velocity change per tick up to twice its limit (a transition's excess
// over a tick or a few) is bounded to the limit (counted); a generator that then moves further
// from the published position than the continuity bound above is a fault. The acceleration's
// change per tick is bounded to j_max dt, whatever its size (counted, never a fault: the
// velocity and the position, which the robot follows, stay the generator's and are checked).
// Any other setpoint that is not admissible is a fault of whatever made it: the supervisor
// trips, brakes from the last published state to rest, and holds there until release() (an
// accepted START).
//
// The brake (ruckig's brake profile), per component; a component of a group of n brakes at
// a_max / sqrt(n) and j_max / sqrt(n), so that the group's norms stay within a_max and j_max:
// the acceleration ramps at the jerk limit towards -a_max against the velocity, stays there,
// and ramps back to 0 so that it reaches 0 exactly when the velocity does (on the curve
// v = a^2 / (2 j); for piecewise linear accelerations the trapezoid p += (v0 + v1) dt / 2,
// v += (a0 + a1) dt / 2 it publishes is exact). A component that decelerates harder at the
// fault than it can ramp out before rest overshoots rest, and comes back to it. Without a
// jerk limit the acceleration steps to -a_max; without an acceleration limit the brake stops
// in one tick. From |v| = s and acceleration a (alpha along v) a component's brake takes at
// most |a|/j + (s + a^2/(2 j))/a_max + a_max/j + 3 dt (stop_time()) and travels at most
//   s' max(alpha, 0)/j + D(s') + a_max dt^2 / 8,   s' = s + max(alpha, 0)^2 / (2 j),
// D(s') = s' (s'/a_max + a_max/j) / 2 for s' >= a_max^2 / j, else s' sqrt(s'/j)
// (s^2 / (2 a_max) without a jerk limit) ahead: that is the braking reserve admit() checks.
//
// Real-time: fixed storage, noexcept, no allocation.
#include <array>
#include <cstdint>

#include "aldmp/executive/command.hpp"

namespace aldmp {

enum class SupervisorFault : std::uint8_t {
  kNone = 0,
  kNonFinite,          // a NaN or Inf in the setpoint
  kPositionLimit,      // outside the position limits, or too fast to stop inside them
  kVelocityLimit,      // |v| above the velocity limit
  kAccelerationLimit,  // |a| above the acceleration limit, or |v - v_prev| > a_max dt
  kJump,               // |p - p_prev| > v_max dt
  kStepFailure,        // the integrator failed
  kTrackingStop,       // the robot is too far from the setpoint (robot.tracking.stop_beyond)
  kRobotOutliers,      // several of the last measured states were outliers
  kRobotStale,         // the robot state went stale
  kBrakeRequested,     // request_brake(): a shutdown whose stop along the path took too long
  kStopOverrun,        // a STOP along the path would not be at rest within the stop time it
                       // reported (plus one speed ramp): braked at the limits instead
};
const char* to_string(SupervisorFault fault) noexcept;

class Supervisor {
 public:
  static constexpr int kMaxComponents = kMaxCommandDofs;
  static constexpr int kMaxGroups = kMaxCommandDofs;

  // Setup (before the tick runs). A group of `size` consecutive components shares the norm
  // limits (0 or Inf: not limited); positional groups integrate and check positions. Returns
  // the group's first component, or -1 if there is no room.
  int add_group(int size, double velocity_limit, double acceleration_limit, double jerk_limit,
                bool positional) noexcept;
  void set_position_limits(int component, double low, double high) noexcept;
  void set_period(double dt) noexcept { dt_ = dt; }
  int components() const noexcept { return components_; }

  // At rest at `position` (the non-positional components' entries are ignored), no fault.
  void reset(const double* position) noexcept;

  // The last stage of a tick: admits the setpoint (p, v, a: one entry per component) or, when
  // braking, overwrites it with the brake's next state. Returns the fault in force after this
  // tick (kNone: the setpoint was admitted as it was).
  SupervisorFault admit(double* position, double* velocity, double* acceleration) noexcept;
  // A fault found outside the supervisor: brake from the published state, then hold.
  void trip(SupervisorFault fault) noexcept;
  // An accepted START: the hold ends, the generator takes over from the published state.
  void release() noexcept;

  bool braking() const noexcept { return fault_ != SupervisorFault::kNone && !at_rest_; }
  bool holding() const noexcept { return fault_ != SupervisorFault::kNone && at_rest_; }
  SupervisorFault fault() const noexcept { return fault_; }
  // The newest fault that tripped it (kept after release, for the status).
  SupervisorFault last_fault() const noexcept { return last_fault_; }
  std::int64_t faults() const noexcept { return faults_; }
  // The last admit() bounded an acceleration or a velocity change (at most twice its limit)
  // to the limit: counted by the executives, not a fault.
  bool bounded() const noexcept { return bounded_; }
  // The published state.
  const double* position() const noexcept { return position_.data(); }
  const double* velocity() const noexcept { return velocity_.data(); }
  const double* acceleration() const noexcept { return acceleration_.data(); }
  bool at_rest() const noexcept { return at_rest_; }
  // An upper bound of the brake's time to rest from the published state [s].
  double stop_time() const noexcept { return stop_time_; }
  // The speed of group g's published velocity (its norm).
  double group_speed(int group) const noexcept;
  // How far the brake from the published state travels along `component` at most, ahead in
  // the direction of its velocity (the reserve's bound above; no acceleration limit: half a
  // tick's travel; a non-positional component: 0).
  double brake_distance(int component) const noexcept;

  // True if (p, v) could be published next to the published state: the checks of admit()
  // without the continuity to the previous tick (e.g. a goal or a start at rest).
  bool inside(const double* position) const noexcept;

 private:
  struct Group {
    int first = 0;
    int size = 1;
    double velocity = 0.0;      // Inf: unlimited
    double acceleration = 0.0;  // Inf: unlimited
    double jerk = 0.0;          // Inf: unlimited
    bool positional = true;
  };
  SupervisorFault check(const double* p, const double* v, const double* a) const noexcept;
  void brake_step(double* p, double* v, double* a) noexcept;
  // Each component of a group of n brakes on its own at a_max / sqrt(n) and j_max / sqrt(n)
  // (so that the group's norms stay within a_max and j_max).
  double component_acceleration(const Group& g) const noexcept;
  double component_jerk(const Group& g) const noexcept;
  // Keeps the norm of a group's next braking accelerations `a` within a_max.
  void limit_growth(const Group& g, double* a) const noexcept;
  // The brake's next acceleration of a component at (v, a); true if it is at rest next tick.
  bool brake_acceleration(const Group& g, double v, double a, double& next) const noexcept;
  // Upper bounds of a component's brake from `speed` and its acceleration: the time, and the
  // distance ahead (alpha: the acceleration along the velocity).
  double brake_time(const Group& g, double speed, double acceleration) const noexcept;
  double brake_distance(const Group& g, double speed, double alpha) const noexcept;
  bool bound_excess(double* p, double* v, double* a) noexcept;
  double continuity(const Group& g) const noexcept;
  void publish(const double* p, const double* v, const double* a) noexcept;
  // stop_time() computed from the published state (publish() caches it).
  double brake_time_now() const noexcept;

  double dt_ = 1e-3;
  int components_ = 0;
  int groups_ = 0;
  std::array<Group, kMaxGroups> group_{};
  std::array<double, kMaxComponents> low_{}, high_{};
  std::array<double, kMaxComponents> position_{}, velocity_{}, acceleration_{};
  SupervisorFault fault_ = SupervisorFault::kNone;
  SupervisorFault last_fault_ = SupervisorFault::kNone;
  bool at_rest_ = true;
  bool bounded_ = false;
  double stop_time_ = 0.0;  // brake_time_now() of the published state
  std::int64_t faults_ = 0;
};

}  // namespace aldmp
