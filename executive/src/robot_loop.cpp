#include "robot_loop.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <string>

#include "aldmp/error.hpp"
#include "joint_mode.hpp"

namespace aldmp {

void validate(const RobotLoopOptions& o, const std::string& where) {
  const auto fail = [&](const char* key, double value, const char* bound) {
    std::ostringstream message;
    message << where << ": robot." << key << ": " << bound << ", got " << value;
    throw Error(message.str());
  };
  const auto finite = [&](const char* key, double value, double low, double high) {
    if (!(value >= low && value <= high)) {
      std::ostringstream bound;
      bound << "must be in [" << low << ", " << high << "]";
      fail(key, value, bound.str().c_str());
    }
  };
  finite("state_timeout", o.state_timeout, 0.0, 10.0);
  finite("error_filter_time", o.error_filter_time, 0.0, 1.0);
  finite("commander_timeout", o.commander_timeout, 0.0, 3600.0);
  finite("start_guard", o.start_guard, 0.0, 10.0);
  if (o.torque_halt_at != 0.0) {
    finite("torque.halt_at", o.torque_halt_at, 0.0, 1e4);
    finite("torque.slow_from", o.torque_slow_from, 0.0, 1e4);
    if (!(o.torque_halt_at > o.torque_slow_from))
      fail("torque.halt_at", o.torque_halt_at, "must be above torque.slow_from");
  }
  finite("tracking.slow_from", o.slow_from, 0.0, 1e6);
  finite("tracking.stop_beyond", o.stop_beyond, 0.0, 1e6);
  if (!(o.halt_at > o.slow_from))
    fail("tracking.halt_at", o.halt_at, "must be above tracking.slow_from");
  if (!(o.pause_beyond >= o.halt_at)) {
    fail("tracking.pause_beyond", o.pause_beyond, "must be at least tracking.halt_at");
  }
  if (!(o.stop_beyond >= o.pause_beyond)) {
    fail("tracking.stop_beyond", o.stop_beyond, "must be at least tracking.pause_beyond");
  }
}

namespace {

// Braking room for a held robot (docs/daemon.md, "Phase stopping"): the setpoints are kept
// within (1 - kRoomMargin) stop_beyond of where the robot was last measured, should it stay
// there; the supervisor brakes beyond (1 - kRoomMargin / 2) stop_beyond.
constexpr double kRoomMargin = 0.05;
// Ticks of travel added to the stop's own (room_left()): the check runs once a tick and the need
// grows by about |v| dt a tick, so it is acted on a tick before it would pass the limit; one
// for the measured state's age; one for the rounding of the ramp's time to ticks.
constexpr double kReactionTicks = 3.0;
// A C1 speed ramp to rest within a bound A (Stepper: 1.5 dk |v_unit_j| / T <= A_j, with 1.25
// for the unit velocity changing along it) lasts T = 1.875 max_j |v_j| / A_j and travels
// |v_j| T / 2 along DOF j.
constexpr double kRampTimePerSpeed = 1.875;

// A measured state is a sensor reading, not the truth: a sample that repeats or goes back in
// the robot's time stamps, implies a speed the robot cannot have (twice the velocity limit
// since the last accepted sample, beyond robot.tracking.slow_from) or jumps beyond
// robot.tracking.stop_beyond from it is an outlier: counted and ignored. A robot that catches
// up with its setpoint (released after it was held, or after a setpoint that skipped missed
// ticks) may move faster than the limits of the motion: a sample between the last accepted one
// and the setpoint (with slow_from to spare) is no outlier. kOutliersToFault among the last
// kOutlierWindow samples are a fault, in a row or interleaved with plausible ones (a second
// publisher): the motion stops in place, and the newest sample becomes the reference.
constexpr int kOutliersToFault = 3;
constexpr int kOutlierWindow = 8;
// Accepted samples in a row, each consistent with the one before, that confirm a position.
constexpr int kConfirming = 3;

}  // namespace

// The speed per DOF from which a stop of the phase at the acceleration limits (room_left())
// still ends within (1 - kRoomMargin) stop_beyond of a robot that lags by halt_at (phase
// stopping holds a following robot below it) and is then held:
// halt_at + kReactionTicks dt v + (kRampTimePerSpeed / 2) v^2 / (margin a_max) <= room.
// The Stepper plans the speed ahead within it (C1 ramps before the motion gets there), so
// that a robot that merely lags is not stopped at the limits. Inf where there is no room.
Eigen::VectorXd held_robot_speed(const ExecutiveOptions& options) {
  const RobotLoopOptions& o = options.robot;
  Eigen::VectorXd speed = Eigen::VectorXd::Constant(options.limits.acceleration.size(),
                                                    std::numeric_limits<double>::infinity());
  const double room = (1.0 - kRoomMargin) * o.stop_beyond - o.halt_at;
  if (!(room > 0.0)) return speed;
  const double b = kReactionTicks * options.stepper.period;
  for (Eigen::Index j = 0; j < speed.size(); ++j) {
    const double c =
        0.5 * kRampTimePerSpeed / (options.limits.margin * options.limits.acceleration[j]);
    speed[j] = (std::sqrt(b * b + 4.0 * c * room) - b) / (2.0 * c);
  }
  return speed;
}

RobotLoop::RobotLoop(ExecutiveBase::Core& core, JointMode& joint) noexcept
    : core_(core), joint_(joint) {
  const RobotLoopOptions& o = core.options.robot;
  state_timeout_ns_ =
      o.state_timeout > 0.0 ? std::llround(o.state_timeout * 1e9) : 5 * core.period_ns;
}

bool RobotLoop::recovering() const noexcept { return joint_.approach.recovery(); }

Rejection RobotLoop::gate(const Command& command) const noexcept {
  if (command.kind != CommandKind::kStart && command.kind != CommandKind::kResume)
    return Rejection::kNone;
  if (stale_ || !fresh_) return Rejection::kRobotStateStale;
  if (core_.driver_too_fast) return Rejection::kDriverPeriod;
  if (raw_tracking_error() > core_.options.robot.pause_beyond) return Rejection::kTrackingError;
  return Rejection::kNone;
}

double RobotLoop::raw_tracking_error() const noexcept {
  if (!have_robot_) return 0.0;
  double error = 0.0;
  for (int j = 0; j < joint_.dofs; ++j) {
    error = std::max(error, std::abs(robot_.position[static_cast<std::size_t>(j)] -
                                     joint_.published_position(j)));
  }
  return error;
}

double RobotLoop::raw_external_torque() const noexcept {
  if (!robot_.has_torque) return 0.0;
  double torque = 0.0;
  for (int j = 0; j < joint_.dofs; ++j)
    torque = std::max(torque, std::abs(robot_.external_torque[static_cast<std::size_t>(j)]));
  return torque;
}

bool RobotLoop::is_outlier(const RobotState& sample) const noexcept {
  if (!have_robot_) return false;
  if (sample.utime > 0 && robot_.utime > 0 && sample.utime <= robot_.utime) return true;
  const double arrived = 1e-9 * static_cast<double>(sample.received_ns - robot_.received_ns);
  double elapsed = std::max(core_.dt, arrived);
  // Where the robot stamps its states, its own clock says how long it moved between them: a
  // burst that the transport delivered late comes in microseconds apart. The transport can
  // have held the earlier one back by at most the stale timeout.
  if (sample.utime > 0 && robot_.utime > 0) {
    const double stamped = 1e-6 * static_cast<double>(sample.utime - robot_.utime);
    elapsed = std::max(elapsed,
                       std::min(stamped, arrived + 1e-9 * static_cast<double>(state_timeout_ns_)));
  }
  const RobotLoopOptions& o = core_.options.robot;
  for (int j = 0; j < joint_.dofs; ++j) {
    const std::size_t i = static_cast<std::size_t>(j);
    const double jump = std::abs(sample.position[i] - robot_.position[i]);
    if (!(jump <= o.stop_beyond)) return true;
    const double reach = joint_.has_guard ? 2.0 * joint_.guard_velocity[i] * elapsed : jump;
    if (jump > std::max(reach, o.slow_from) && !(core_.publishing && towards_setpoint(sample, j)))
      return true;
  }
  return false;
}

// Between the last accepted sample and the setpoint published last, along DOF j.
bool RobotLoop::towards_setpoint(const RobotState& sample, int j) const noexcept {
  const std::size_t i = static_cast<std::size_t>(j);
  const double from = robot_.position[i];
  const double to = joint_.published_position(j);
  const double margin = core_.options.robot.slow_from;
  return sample.position[i] >= std::min(from, to) - margin &&
         sample.position[i] <= std::max(from, to) + margin;
}

void RobotLoop::take_robot_state() noexcept {
  RobotState newest;
  if (!mailbox_.read(newest)) return;
  const bool outlier = !rebase_ && is_outlier(newest);
  recent_outliers_ = static_cast<std::uint32_t>(((recent_outliers_ << 1U) | (outlier ? 1U : 0U)) &
                                                ((1U << kOutlierWindow) - 1U));
  if (outlier) {
    bump(core_.robot_outliers);
    int count = 0;
    for (std::uint32_t bits = recent_outliers_; bits != 0U; bits &= bits - 1U) ++count;
    if (count < kOutliersToFault) return;
    // A fault: stop in place and hold. The next sample becomes the reference, trusted for
    // the tracking checks and a recovery only once further samples confirm it.
    if (core_.publishing && core_.in_motion()) {
      core_.latch(HoldReason::kRobotOutliers, static_cast<double>(count), kOutlierWindow);
      retarget_pending_ = false;
      core_.trip(SupervisorFault::kRobotOutliers);
    }
    recent_outliers_ = 0;
    confirmed_ = 0;
    rebase_ = true;
    recovery_declined_ = true;  // never a move towards where a doubtful sensor says
    return;
  }
  confirmed_ = std::min(confirmed_ + 1, kConfirming);
  robot_ = newest;
  have_robot_ = true;
  ++states_taken_;
  if (rebase_) tracking_error_ = raw_tracking_error();
  rebase_ = false;
}

// The braking room to a robot that might be held (issue 21, defect 13). Phase stopping
// reacts to the (filtered) error with ramps within the shaping share of the limits; a robot
// held during a fast motion would see the setpoints run on by such a ramp's distance. So every
// tick, on the path, the question is asked in advance: if the robot stayed where it was last
// measured (the confirmed position r, unfiltered: the filter adds no delay; the sample is
// older than the setpoint, which for a robot behind the setpoint only overstates the gap),
// would the setpoint p still come to rest within the tolerance? Per DOF, along the published
// velocity v (direction d_j = sign v_j), from the published state:
//   |p_j - r_j + d_j (|v_j| (kReactionTicks dt + T / 2 + max(k'/k, 0) T^2 / 12)
//                     + max(a_j d_j, 0) T^2 / 4)|  <  (1 - kRoomMargin) stop_beyond,
// the travel of a C1 stop of the phase whose ramp may use the acceleration limits (urgent,
// per DOF: margin a_max_j, less the path's own acceleration where that already brakes, at
// least the shaping share), T = kRampTimePerSpeed max_j |v_j| / urgent_j; the k'/k term is a
// rising ramp's overshoot, the a_j term the path's own acceleration along the motion. When it
// fails the phase stops at once with that ramp (kStopThePhase); the ramp then keeps the
// inequality (its travel is what it predicts). When even the supervisor's brake (per DOF
// within a_max and j_max, off the path: brake_distance) plus a tick could no longer stop within
// (1 - kRoomMargin / 2) stop_beyond, it brakes (kBrake, a tracking fault).
RobotLoop::Room RobotLoop::room_left() noexcept {
  const RobotLoopOptions& o = core_.options.robot;
  const double dt = core_.dt;
  const int dofs = joint_.dofs;
  const Setpoint& setpoint = joint_.setpoint;
  const Eigen::VectorXd& v = setpoint.velocity;  // the published state (Core::supervise_output)
  const Eigen::VectorXd& a = setpoint.acceleration;
  const bool nominal =
      setpoint.path_velocity.size() == dofs && setpoint.path_acceleration.size() == dofs;
  const Eigen::VectorXd& path_v = nominal ? setpoint.path_velocity : v;
  const Eigen::VectorXd& path_a = nominal ? setpoint.path_acceleration : a;
  const double k = setpoint.speed_scale;
  const double k_rate = k > 0.0 ? setpoint.speed_scale_rate / k : 0.0;
  double ratio = 0.0;
  for (int j = 0; j < dofs; ++j) {
    const std::size_t i = static_cast<std::size_t>(j);
    const double full = core_.options.limits.margin * joint_.guard_acceleration[i];
    const double own = path_a[j] - k_rate * path_v[j];  // the path's own (scales with k^2)
    urgent_[i] =
        own * v[j] > 0.0 ? full : std::max(joint_.shape_acceleration[i], full - std::abs(own));
    // The stop shapes the next setpoint on at the earliest: from about v + a dt.
    const double next = std::max(std::abs(path_v[j] + path_a[j] * dt), std::abs(v[j] + a[j] * dt));
    ratio = std::max(ratio, next / urgent_[i]);
  }
  const double T = std::max(2.0 * dt, kRampTimePerSpeed * ratio) + dt;  // rounded up to a tick
  const double overshoot = std::max(k_rate, 0.0) * T * T / 12.0;
  const double limit = (1.0 - kRoomMargin) * o.stop_beyond;
  const double last = (1.0 - 0.5 * kRoomMargin) * o.stop_beyond;
  Room room = Room::kEnough;
  for (int j = 0; j < dofs; ++j) {
    const std::size_t i = static_cast<std::size_t>(j);
    const double speed = std::abs(v[j]);
    const double direction = v[j] < 0.0 ? -1.0 : 1.0;
    const double gap = joint_.published_position(j) - robot_.position[i];
    const double next = std::abs(v[j] + a[j] * dt);
    const double along = speed * kReactionTicks * dt + next * (0.5 * T + overshoot) +
                         std::max(a[j] * direction, 0.0) * T * T / 4.0;
    if (std::abs(gap + direction * along) >= limit) room = Room::kStopThePhase;
    const double brake = speed * dt + core_.supervisor.brake_distance(j);
    if (std::abs(gap + direction * brake) >= last) return Room::kBrake;
  }
  return room;
}

// Before the first robot state nothing is published; the first valid one is held, from rest.
// False while still waiting.
// A driver's start-up guard (robot.start_guard) counts from the first state taken; the hold is
// where the robot's own controller commands it, where the driver says so, else the measured
// position.
bool RobotLoop::first_state() noexcept {
  if (!fresh_) return false;
  if (first_taken_ns_ < 0) first_taken_ns_ = robot_.received_ns;
  const double guard = core_.options.robot.start_guard;
  if (1e-9 * static_cast<double>(core_.now_ns - first_taken_ns_) < guard) {
    core_.latch(HoldReason::kWaitingForRobot, 2.0, guard);
    return false;
  }
  const double* hold = robot_.has_commanded ? robot_.commanded.data() : robot_.position.data();
  // A robot outside the position limits is not commanded: keep waiting (the status says so).
  if (position_violation(core_.options.limits, robot_.position.data()) >= 0 ||
      position_violation(core_.options.limits, hold) >= 0) {
    core_.latch(HoldReason::kWaitingForRobot, 1.0, 0.0);
    return false;
  }
  for (auto& each : joint_.steppers) each->hold(hold);
  core_.supervisor.reset(hold);
  for (int j = 0; j < joint_.dofs; ++j) {
    const std::size_t i = static_cast<std::size_t>(j);
    joint_.goal_in_force[i] = hold[i];
    joint_.setpoint.position[j] = hold[i];
    joint_.setpoint.velocity[j] = 0.0;
    joint_.setpoint.acceleration[j] = 0.0;
  }
  core_.publishing = true;
  core_.latched = HoldReason::kNone;
  return true;
}

void RobotLoop::supervise(std::int64_t steps) noexcept {
  const RobotLoopOptions& o = core_.options.robot;
  take_robot_state();
  fresh_ = have_robot_ && core_.now_ns - robot_.received_ns <= state_timeout_ns_;
  if (!core_.publishing && !first_state()) return;
  // The tracking checks trust only a confirmed robot state (kConfirming consistent samples).
  const bool trusted = confirmed_ >= kConfirming;
  const double raw = raw_tracking_error();
  const double span = static_cast<double>(steps) * core_.dt;
  const double gain = span / (o.error_filter_time + span);
  if (trusted) tracking_error_ += (raw - tracking_error_) * gain;
  if (fresh_) torque_ += (raw_external_torque() - torque_) * gain;
  // The braking room, on the path while moving, with a confirmed robot position.
  const Room room = fresh_ && trusted && !joint_.approach.active && !core_.braking() &&
                            !core_.supervisor.at_rest()
                        ? room_left()
                        : Room::kEnough;
  if (!fresh_) {
    if (!stale_) {  // stop along the path within the limits, then hold; START again later
      stale_ = true;
      const double age =
          have_robot_ ? 1e-9 * static_cast<double>(core_.now_ns - robot_.received_ns) : -1.0;
      if (core_.latched != HoldReason::kTrackingStop) {
        core_.latch(HoldReason::kRobotStateStale, age,
                    1e-9 * static_cast<double>(state_timeout_ns_));
      }
      core_.halt(CommandKind::kStop);  // no move towards a robot that is not heard
    }
  } else {
    stale_ = false;
    check_tracking(room, trusted);
  }
  phase_stop(room);
}

// The tracking error with a fresh robot state: the recovery move checked, the hard fault
// (brake, then a move to the confirmed measured position) and the pause.
void RobotLoop::check_tracking(Room room, bool trusted) noexcept {
  const RobotLoopOptions& o = core_.options.robot;
  const bool recovery = recovering();
  if (recovery && raw_tracking_error() > recovery_error_ + o.pause_beyond) {
    // The robot disagrees with the recovery move (it does not come along): stop it there.
    core_.latch(HoldReason::kTrackingStop, raw_tracking_error(), recovery_error_ + o.pause_beyond);
    core_.trip(SupervisorFault::kTrackingStop);
    return;
  }
  if (core_.braking() || recovery || !trusted) return;
  // A recovery cut short (by a stale robot state) is taken up again once the robot is heard;
  // one the operator halted, or one after outliers, waits for a START.
  const bool at_rest_away = core_.latched == HoldReason::kTrackingStop && !core_.in_motion() &&
                            !recovery_declined_ && tracking_error_ > o.pause_beyond;
  const bool inside = position_violation(core_.options.limits, robot_.position.data()) < 0;
  const bool no_room = room == Room::kBrake;
  if ((tracking_error_ > o.stop_beyond || no_room || at_rest_away) && (inside || !at_rest_away)) {
    // Hard fault (moving or at rest): brake at the limits, then move to where the robot was
    // measured (only inside the position limits), hold there. The recovery goes only to a
    // position confirmed by several consistent samples.
    if (!at_rest_away) {
      core_.latch(HoldReason::kTrackingStop, std::max(tracking_error_, raw_tracking_error()),
                  o.stop_beyond);
    }
    retarget_pending_ = inside && confirmed_ >= kConfirming && !recovery_declined_;
    core_.trip(SupervisorFault::kTrackingStop);
  } else if (tracking_error_ > o.pause_beyond && joint_.advancing()) {
    core_.latch(HoldReason::kTrackingPause, tracking_error_, o.pause_beyond);
    core_.halt(CommandKind::kPause);
  }
}

// Phase stopping on the path (the approach keeps its own timing): the speed scale times a
// smoothstep of the tracking error; out of braking room, the phase stops at once, its ramps
// urgent (within the acceleration limits) until the robot follows again (the factor rises) or
// the motion is at rest.
namespace {
// 1 up to `from`, 0 from `to` on, a smoothstep in between.
double smooth_factor(double value, double from, double to) noexcept {
  const double c = std::clamp((to - value) / (to - from), 0.0, 1.0);
  return c * c * (3.0 - 2.0 * c);
}
}  // namespace

void RobotLoop::phase_stop(Room room) noexcept {
  const RobotLoopOptions& o = core_.options.robot;
  Stepper& stepper = joint_.stepper();
  double factor = 1.0;
  torque_binding_ = false;
  if (fresh_ && !joint_.approach.active) {
    factor = smooth_factor(tracking_error_, o.slow_from, o.halt_at);
    if (o.torque_halt_at > 0.0) {
      const double by_torque = smooth_factor(torque_, o.torque_slow_from, o.torque_halt_at);
      torque_binding_ = by_torque < factor;
      factor = std::min(factor, by_torque);
    }
  }
  if (phase_braking_ && stepper.state() == MotionState::kIdle) phase_braking_ = false;  // held
  if (room == Room::kStopThePhase && !core_.braking()) {
    factor = 0.0;
    if (!phase_braking_ && stepper.set_urgent_ramps(urgent_.data()) == CommandResult::kAccepted) {
      phase_braking_ = true;
      bump(core_.phase_brakes);
    }
  } else if (phase_braking_ && (factor > 0.0 || core_.supervisor.at_rest())) {
    stepper.set_urgent_ramps(nullptr);
    phase_braking_ = false;
  }
  const bool reached_end = (factor == 0.0) != (phase_factor_sent_ == 0.0) ||
                           (factor == 1.0 && phase_factor_sent_ != 1.0);
  if (std::abs(factor - phase_factor_sent_) >= 0.02 || reached_end) {
    if (stepper.set_speed_scale(core_.speed_scale * factor) == CommandResult::kAccepted) {
      phase_factor_sent_ = factor;
    }
  }
}

void RobotLoop::brake_done() noexcept {
  if (!retarget_pending_) return;
  retarget_pending_ = false;
  // Where the robot is now, confirmed by several consistent samples, inside the limits.
  if (confirmed_ < kConfirming ||
      position_violation(core_.options.limits, robot_.position.data()) >= 0)
    return;
  const double duration = joint_.approach_duration(robot_.position.data());
  if (duration > 0.0 && joint_.has_guard && fresh_) {
    core_.supervisor.release();
    Command hold_there;
    hold_there.kind = CommandKind::kStart;
    hold_there.primitive = -1;
    hold_there.has_start = true;
    hold_there.start_position = robot_.position;
    recovery_error_ = raw_tracking_error();
    joint_.begin_approach(hold_there, duration);
  }
}

void RobotLoop::store_report(ExecutiveBase::Core::Report& r) const noexcept {
  constexpr auto relaxed = std::memory_order_relaxed;
  r.fresh.store(fresh_, relaxed);
  r.received.store(states_taken_, relaxed);
  r.age.store(have_robot_ ? 1e-9 * static_cast<double>(core_.now_ns - robot_.received_ns) : -1.0,
              relaxed);
  r.error.store(tracking_error_, relaxed);
  r.factor.store(phase_factor_sent_, relaxed);
  for (int j = 0; j < joint_.dofs; ++j) {
    const std::size_t i = static_cast<std::size_t>(j);
    r.measured[i].store(robot_.position[i], relaxed);
  }
}

}  // namespace aldmp
