#pragma once
// The robot in the loop (private to executive/src; docs/daemon.md "Robot in the loop"): the
// newest measured state as a sensor reading (outliers refused, confirmed before it is trusted),
// staleness, the tracking error and what it does (phase stopping, pause, the hard fault and
// the recovery move), and the braking room to a robot that might be held. Joint mode.
#include <array>
#include <cstdint>

#include <Eigen/Core>

#include "aldmp/executive/latest_value.hpp"
#include "executive_core.hpp"

namespace aldmp {

class JointMode;

// The speed per DOF from which the phase, stopped at the acceleration limits, still stops
// within the braking room to a held robot (robot_loop.cpp); the Stepper plans within it.
Eigen::VectorXd held_robot_speed(const ExecutiveOptions& options);

class RobotLoop {
 public:
  RobotLoop(ExecutiveBase::Core& core, JointMode& joint) noexcept;

  // LCM thread (one producer): the newest validated state. Wait-free.
  void submit(const RobotState& state) noexcept { mailbox_.write(state); }

  // Tick thread. Once per wake-up, before the commands: takes the newest state and supervises
  // the motion with it.
  void supervise(std::int64_t steps) noexcept;
  // What the robot loop refuses: starts and resumes on a stale state or with the robot far
  // from the setpoint (it would have to catch up first).
  Rejection gate(const Command& command) const noexcept;
  // The move towards the measured robot after a hard tracking fault is under way.
  bool recovering() const noexcept;
  // The operator halted, or a START was accepted: no recovery move on its own / again allowed.
  void decline_recovery() noexcept { recovery_declined_ = true; }
  void allow_recovery() noexcept { recovery_declined_ = false; }
  // A halt: the recovery move planned after a brake is not made.
  void cancel_recovery() noexcept { retarget_pending_ = false; }
  // The active stepper started a motion (start() ends urgent ramps).
  void started() noexcept { phase_braking_ = false; }
  // The supervisor's brake is at rest: after a hard tracking fault, the move on to the
  // confirmed measured position.
  void brake_done() noexcept;
  double phase_factor() const noexcept { return phase_factor_sent_; }
  double tracking_error() const noexcept { return tracking_error_; }
  // The low-passed max_j |tau_ext_j| [N m] (0 without a driver's estimate), and whether it, not
  // the tracking error, sets the phase-stopping factor now.
  double external_torque() const noexcept { return torque_; }
  bool slowed_by_torque() const noexcept { return torque_binding_; }
  void store_report(ExecutiveBase::Core::Report& report) const noexcept;

 private:
  // The braking room to a robot that might be held (robot_loop.cpp).
  enum class Room : std::uint8_t { kEnough, kStopThePhase, kBrake };
  Room room_left() noexcept;
  bool is_outlier(const RobotState& sample) const noexcept;
  void take_robot_state() noexcept;
  bool first_state() noexcept;
  void check_tracking(Room room, bool trusted) noexcept;
  void phase_stop(Room room) noexcept;
  double raw_tracking_error() const noexcept;
  double raw_external_torque() const noexcept;
  bool towards_setpoint(const RobotState& sample, int j) const noexcept;

  ExecutiveBase::Core& core_;
  JointMode& joint_;
  LatestValue<RobotState> mailbox_;  // written by the LCM thread
  RobotState robot_;
  bool have_robot_ = false;
  bool fresh_ = false;
  bool stale_ = false;
  std::int64_t state_timeout_ns_ = 0;
  double tracking_error_ = 0.0;     // low-passed
  double torque_ = 0.0;             // low-passed max_j |tau_ext_j|
  bool torque_binding_ = false;     // the torque sets the phase-stopping factor
  double phase_factor_sent_ = 1.0;  // in the active stepper's speed scale
  bool phase_braking_ = false;      // the active stepper's speed ramps are urgent (room_left)
  std::array<double, kMaxCommandDofs> urgent_{};  // their bound
  bool retarget_pending_ = false;                 // after the brake of a hard tracking fault
  std::int64_t states_taken_ = 0;
  std::int64_t first_taken_ns_ = -1;   // when the first state taken arrived (start_guard)
  std::uint32_t recent_outliers_ = 0;  // one bit per sample taken, newest lowest
  int confirmed_ = 0;                  // accepted samples in a row (up to kConfirming)
  bool rebase_ = false;                // after an outlier fault: the next sample is the reference
  bool recovery_declined_ = false;     // no automatic recovery move until a START
  double recovery_error_ = 0.0;        // the tracking error when the recovery move began
};

}  // namespace aldmp
