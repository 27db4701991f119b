#pragma once
// The executive of aldmpd in pose mode: one PoseStepper per loaded pose primitive, in the one
// executive core (ExecutiveBase: the same commands, queues, tick, supervisor, acknowledgements
// and status as joint mode; executive/src/pose_mode.cpp), one PoseSetpoint per tick to a
// PoseSetpointSink.
// Commands carry a pose as 7 values (x, y, z, qw, qx, qy, qz) in Command::goal and
// Command::start_position (the intake normalizes the quaternion).
//
// Limits are on the norms: |v| <= linear_velocity, |a| <= linear_acceleration,
// |omega| <= angular_velocity, |omega_dot| <= angular_acceleration. They are kept by slowing
// the motion along its path (speed_cap of limits.hpp on the norms), with the PoseStepper's
// transitions shaped within shaping fractions of them and an output guard behind both.
//
// The commander watchdog (robot.commander_timeout) works as in joint mode: a moving motion
// pauses when no accepted command or known sender's HEARTBEAT (note_command) arrived for that
// long, reason HoldReason::kCommanderSilent.
//
// Not in pose mode (refused by the constructor): the robot loop, installed (generalized)
// primitives; an explicit start pose is accepted only where the setpoint already is (there is
// no approach move).
//
// Real-time contract as Executive: the constructor allocates everything; tick() and what it
// calls are noexcept, allocation-free, lock-free and use no strings.
#include <array>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "aldmp/executive/executive.hpp"
#include "aldmp/pose.hpp"
#include "aldmp/pose_stepper.hpp"

namespace aldmp {

// Values of a pose in a command: x, y, z, qw, qx, qy, qz.
inline constexpr int kPoseValues = 7;

// Limits on the norms of the linear and angular velocity, acceleration and jerk (0 = derived
// from the primitives: derived_factor x their peak at limits.max_speed_scale, as for joints).
struct PoseLimits {
  double linear_velocity = 0.0;       // [m/s]
  double linear_acceleration = 0.0;   // [m/s^2]
  double angular_velocity = 0.0;      // [rad/s]
  double angular_acceleration = 0.0;  // [rad/s^2]
  double linear_jerk = 0.0;           // [m/s^3] (kept by the supervisor)
  double angular_jerk = 0.0;          // [rad/s^3]
  // The workspace box of the position [m], both or neither (NaN: derived from the primitives'
  // range, widened as joint position limits are). Goals and starts outside are refused; the
  // supervisor keeps every setpoint inside, braking ahead of a face.
  static constexpr double kUnset = std::numeric_limits<double>::quiet_NaN();
  std::array<double, 3> workspace_min{kUnset, kUnset, kUnset};
  std::array<double, 3> workspace_max{kUnset, kUnset, kUnset};
  bool has_workspace() const noexcept { return !std::isnan(workspace_min[0]); }
};

// Throws aldmp::Error "<where>: pose_limits.<key>: ..." for a negative or non-finite value.
void validate(const PoseLimits& limits, const std::string& where);

struct PoseExecutiveOptions {
  // rate, stepper (its bounds must be empty), limits.max_speed_scale / derived_factor / margin,
  // shaping fractions, max_commands_per_tick, max_catch_up_ticks, timing_window. Its per-DOF
  // limits and initial_position must be empty and the robot loop off (robot.commander_timeout
  // applies: the commander watchdog).
  ExecutiveOptions executive;
  PoseLimits limits;
  std::optional<Pose>
      initial_pose;  // held until the first start; unset: the first primitive's start
};

class PoseSetpointSink {
 public:
  virtual ~PoseSetpointSink() = default;
  virtual void publish(const PoseSetpoint& setpoint, const SetpointInfo& info) noexcept = 0;
};

class PoseExecutive final : public ExecutiveBase {
 public:
  // Throws aldmp::Error for no primitives, duplicate names, bad options or limits, the robot
  // loop, per-DOF joint limits or an initial_position.
  PoseExecutive(std::vector<PosePrimitive> primitives, const PoseExecutiveOptions& options,
                PoseSetpointSink& sink);
  ~PoseExecutive();

  // The limits in force (configured, the derived ones filled in) and where they came from.
  const PoseLimits& pose_limits() const noexcept;
  const std::string& pose_limits_source() const noexcept;
  const PosePrimitive& primitive(int index) const;
};

}  // namespace aldmp
