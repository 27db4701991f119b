#pragma once
// Joint mode of the executive (private to executive/src): one Stepper per joint-space
// primitive, per-DOF limits, approach moves to an explicit start position, goal shaping, and
// PrimitiveSlots::kSlots slots for generalized primitives. The robot loop (robot_loop.hpp) works on
// it.
#include <array>
#include <atomic>
#include <memory>
#include <vector>

#include <Eigen/Core>

#include "approach.hpp"
#include "executive_core.hpp"

namespace aldmp {

class JointMode final : public ExecutiveMode {
 public:
  JointMode(ExecutiveBase::Core& core, SetpointSink& sink) : core_(core), sink_(sink) {}

  // Setup (the Executive's constructor). Allocates.
  std::unique_ptr<Stepper> make_stepper(Primitive primitive) const;

  // ExecutiveMode.
  int primitive_count() const noexcept override { return static_cast<int>(steppers.size()); }
  const std::string& primitive_name(int index) const override { return primitive(index).name(); }
  ExecutiveBase::Summary summary(int index) const override;
  MotionState state() const noexcept override;
  MotionState path_state() const noexcept override { return stepper().state(); }
  bool advancing() const noexcept override;
  bool in_motion() const noexcept override;
  Rejection start(const Command& command) noexcept override;
  Rejection set_goal(const Command& command) noexcept override;
  Rejection path_command(CommandKind kind, double value) noexcept override;
  void halt(CommandKind kind) noexcept override;
  double stop_ramp_time() const noexcept override;
  double speed_ramp_time() const noexcept override { return stepper().options().speed_ramp_time; }
  bool advance() noexcept override;
  void pack(Components& p, Components& v, Components& a) noexcept override;
  void unpack(const Components& p, const Components& v, const Components& a) noexcept override;
  void braked() noexcept override { mark_off_path(setpoint, core_.supervisor.braking()); }
  void after_period() noexcept override;
  void tripped() noexcept override;
  void brake_done() noexcept override;
  void report(std::array<std::atomic<double>, kMaxCommandDofs>& goal, double& arc_length,
              double& progress) const noexcept override;
  void publish(const SetpointInfo& info) noexcept override { sink_.publish(setpoint, info); }

  // Installed primitives (generalized on the command thread). A slot is written by the command
  // thread only while not busy; busy is set (release) before its start is queued and cleared by
  // the tick (release) when the slot is no longer needed.
  const Primitive& primitive(int index) const;
  int install(Primitive primitive);
  void release_slot(int index) noexcept;

  Stepper& at(int index) noexcept;
  Stepper& stepper() noexcept { return at(core_.active); }
  const Stepper& stepper() const noexcept { return const_cast<JointMode*>(this)->at(core_.active); }
  double published_position(int j) const noexcept { return core_.supervisor.position()[j]; }
  // The speed factor of phase stopping (robot loop), 1 without one.
  double phase_factor() const noexcept;

  // An approach move from the setpoint to `command.start_position` over `duration` (at time
  // scale 1); then the start of command.primitive, or (-1) a hold there.
  void begin_approach(const Command& command, double duration) noexcept;
  // The shortest approach within the shaping limits from the setpoint to `target`.
  double approach_duration(const double* target) const noexcept;
  void hold(const double* position) noexcept;

  int dofs = 0;
  bool has_guard = false;  // velocity and acceleration limits for every DOF
  bool has_dynamic_limits = false;
  std::vector<std::unique_ptr<Stepper>> steppers;
  std::array<std::unique_ptr<Stepper>, PrimitiveSlots::kSlots> slots;
  std::array<std::atomic<bool>, PrimitiveSlots::kSlots> slot_busy{};
  Setpoint setpoint;     // what the active stepper (or the approach) made this period
  Eigen::VectorXd rest;  // zeros: the velocity of an explicit start
  Approach approach;
  GoalShaper shaper;
  std::array<double, kMaxCommandDofs> goal_in_force{};  // of the active motion (shaped)
  // Bounds of the shaped transitions (fractions of the limits) and of the output guard.
  std::array<double, kMaxCommandDofs> shape_velocity{}, shape_acceleration{};
  std::array<double, kMaxCommandDofs> guard_velocity{}, guard_acceleration{};

 private:
  Rejection start_now(const Command& command) noexcept;
  Rejection approach_command(const Command& command) noexcept;
  double approach_ramp_time(double k) const noexcept;
  void advance_approach() noexcept;
  void end_approach() noexcept;
  void update_cap() noexcept;

  ExecutiveBase::Core& core_;
  SetpointSink& sink_;
};

}  // namespace aldmp
