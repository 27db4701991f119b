#pragma once
// Time-domain execution of a pose primitive, one control period per call: the Stepper's
// commands, states and guarantees (stepper.hpp; the table in docs/design.md) for position and
// orientation.
//
// It runs the 6-DOF chart primitive (PosePrimitive::chart_primitive()) with a Stepper, so
// the timing, the state machine, the blends, the goal filter and the bounds are the Stepper's,
// and maps each setpoint to a pose: q = exp(r / 2) * g_ref (unit by construction, renormalized
// as a round-off guard), omega = J(r) r_dot, omega_dot = J(r) r_ddot + J_dot r_dot (J the left
// Jacobian of SO(3)). A goal change of orientation is filtered in the chart, a smooth chart of
// SO(3): angular velocity and acceleration stay continuous.
//
// Real-time contract: the constructor allocates everything; every other member is noexcept and
// allocation-free, takes no lock, and reports through return codes.
#include <cstdint>
#include <memory>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "aldmp/pose.hpp"
#include "aldmp/stepper.hpp"

namespace aldmp {

struct PoseStepperOptions {
  // period, integrator, ramps, goal time constant, finish tolerance, blend times; its
  // velocity_bound and acceleration_bound must be empty (the four bounds below set them).
  StepperOptions stepper;
  // Bounds that shape transitions (as StepperOptions' per-DOF bounds), per axis: linear in
  // [length / s] and [length / s^2] of each world axis, angular in [rad / s] and [rad / s^2] of
  // each chart axis (|omega| <= |r_dot| everywhere, = near the goal). 0 = the primitive's own
  // peak of each axis.
  double linear_velocity_bound = 0.0;
  double linear_acceleration_bound = 0.0;
  double angular_velocity_bound = 0.0;
  double angular_acceleration_bound = 0.0;
};

struct PoseSetpoint {
  double time = 0.0;  // [s] since the stepper was made
  std::uint64_t tick = 0;
  MotionState state = MotionState::kIdle;
  double phase = 1.0;
  double arc_length = 0.0;  // in the pose metric
  double arc_speed = 0.0;
  double speed_scale = 0.0;
  double speed_scale_rate = 0.0;
  Eigen::Vector3d position = Eigen::Vector3d::Zero();
  Eigen::Quaterniond orientation = Eigen::Quaterniond::Identity();  // sign continuous tick to tick
  Eigen::Vector3d linear_velocity = Eigen::Vector3d::Zero();
  Eigen::Vector3d angular_velocity = Eigen::Vector3d::Zero();  // world frame [rad/s]
  Eigen::Vector3d linear_acceleration = Eigen::Vector3d::Zero();
  Eigen::Vector3d angular_acceleration = Eigen::Vector3d::Zero();
};

class PoseStepper {
 public:
  // Throws aldmp::Error for bad options. Starts idle, holding the primitive's start.
  explicit PoseStepper(PosePrimitive primitive, PoseStepperOptions options = {});
  ~PoseStepper();
  PoseStepper(const PoseStepper&) = delete;
  PoseStepper& operator=(const PoseStepper&) = delete;

  const PosePrimitive& primitive() const noexcept;
  const PoseStepperOptions& options() const noexcept;
  // The Stepper of the chart primitive (for its peaks, bounds and solver errors).
  const Stepper& chart_stepper() const noexcept;
  // The chart setpoint of the last tick (position, r; their rates), for analysis and tests.
  const Setpoint& chart_setpoint() const noexcept;

  // Commands: those of Stepper with poses (nullptr = keep / the primitive's, as there). A pose's
  // quaternion sign is free: of the chart points of its rotation (either sign, any number of
  // full turns) the one nearest the current chart point is taken, so goals are reached the
  // shortest way and a measured pose equal to the published one re-syncs to it exactly.
  // Quaternions must be unit within 1e-6, and the chosen point not within 1e-3 rad of a
  // singular sphere of the chart (|r| = 2 pi m, m >= 1): kOutOfRange otherwise.
  // start: as Stepper::start; the accelerations (nullptr: this stepper's current ones) are what
  // the robot has at the command, for a switch from another stepper's setpoints.
  CommandResult start(const Pose* from = nullptr, const Eigen::Vector3d* linear_velocity = nullptr,
                      const Eigen::Vector3d* angular_velocity = nullptr, const Pose* goal = nullptr,
                      const Eigen::Vector3d* linear_acceleration = nullptr,
                      const Eigen::Vector3d* angular_acceleration = nullptr) noexcept;
  CommandResult set_goal(const Pose& goal) noexcept;
  CommandResult set_speed_scale(double scale) noexcept;
  CommandResult pause() noexcept;
  CommandResult resume() noexcept;
  CommandResult stop() noexcept;
  CommandResult seek_phase(double phase) noexcept;
  CommandResult seek_arc_length(double arc_length) noexcept;
  CommandResult reset_state(const Pose& measured, const Eigen::Vector3d* linear_velocity = nullptr,
                            const Eigen::Vector3d* angular_velocity = nullptr) noexcept;
  CommandResult hold(const Pose& pose) noexcept;
  CommandResult set_speed_cap(double cap) noexcept;

  // Advances exactly one period and writes the setpoint at the new time.
  StepResult step(PoseSetpoint& out) noexcept;

  MotionState state() const noexcept;
  double time() const noexcept;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace aldmp
