#include "executive_core.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "aldmp/error.hpp"
#include "aldmp/executive/driver_clock.hpp"
#include "aldmp/wire_names.hpp"
#include "robot_loop.hpp"

namespace aldmp {

const char* to_string(CommandKind kind) noexcept {
  return wire::name_of(wire::kCommandNames, static_cast<int>(kind)).data();
}

const char* to_string(Rejection rejection) noexcept {
  switch (rejection) {
    case Rejection::kNone: return "";
    case Rejection::kUnknownPrimitive: return "unknown primitive";
    case Rejection::kWrongDofCount: return "wrong number of degrees of freedom";
    case Rejection::kNonFinite: return "NaN or Inf in the command";
    case Rejection::kOutsideLimits: return "outside the position limits";
    case Rejection::kOutOfSequence: return "out of sequence";
    case Rejection::kOutOfRange: return "value out of range";
    case Rejection::kNotApplicable: return "not applicable in this state";
    case Rejection::kStartWhileMoving:
      return "a start position is accepted only at rest (idle or finished); "
             "omit it to start from the current setpoint";
    case Rejection::kWrongPrimitive: return "the goal names a primitive that is not active";
    case Rejection::kUnknownAction: return "unknown action";
    case Rejection::kQueueFull: return "command queue full";
    case Rejection::kAboveMaxSpeed: return "speed scale above limits.max_speed_scale";
    case Rejection::kDuringApproach: return "not applicable while approaching the start position";
    case Rejection::kMalformed: return "malformed message";
    case Rejection::kWaitingForRobot: return "waiting for the first robot state";
    case Rejection::kRobotStateStale: return "the robot state is stale";
    case Rejection::kTrackingError: return "the robot is too far from the setpoint";
    case Rejection::kFaultRecovery:
      return "recovering from a tracking fault: only stop and pause until at rest";
    case Rejection::kSuperseded: return "superseded by a stop or pause that arrived after it";
    case Rejection::kSupervisorHold:
      return "the safety supervisor is braking after a fault: only stop and pause until at rest";
    case Rejection::kShuttingDown: return "aldmpd is shutting down: only stop and pause";
    case Rejection::kDriverPeriod:
      return "the driver's status period is shorter than the configured rate allows";
    case Rejection::kNotSigned: return "not authenticated: a MAC is needed";
    case Rejection::kBadMac: return "not authenticated: bad MAC";
    case Rejection::kUnknownKey: return "not authenticated: unknown key id";
    case Rejection::kStaleSession: return "not authenticated: stale session";
    case Rejection::kReplayed: return "not authenticated: replayed or out of sequence";
  }
  return "unknown";
}

const char* to_string(HoldReason reason) noexcept {
  switch (reason) {
    case HoldReason::kNone: return "";
    case HoldReason::kWaitingForRobot: return "waiting for the robot state";
    case HoldReason::kRobotStateStale: return "robot state stale";
    case HoldReason::kPhaseStopping: return "slowed by phase stopping";
    case HoldReason::kTrackingPause: return "paused: tracking error";
    case HoldReason::kTrackingStop: return "stopped: tracking error";
    case HoldReason::kCommanderSilent: return "paused: commander silent";
    case HoldReason::kSupervisor: return "stopped by the safety supervisor";
    case HoldReason::kRobotOutliers: return "stopped: robot state outliers";
    case HoldReason::kSpeedCap: return "slowed by the speed cap (limits)";
    case HoldReason::kExternalTorque: return "slowed by phase stopping on the external torque";
    case HoldReason::kDriverPeriod: return "stopped: the driver's status period";
    case HoldReason::kStartFromRest:
      return "waiting for rest: the accepted START is made from rest";
  }
  return "unknown";
}

Rejection rejection_of(CommandResult result) noexcept {
  switch (result) {
    case CommandResult::kAccepted: return Rejection::kNone;
    case CommandResult::kNonFinite: return Rejection::kNonFinite;
    case CommandResult::kOutOfRange: return Rejection::kOutOfRange;
    case CommandResult::kNotApplicable: return Rejection::kNotApplicable;
  }
  return Rejection::kNotApplicable;
}

void validate_common(const ExecutiveOptions& options) {
  if (!(options.rate > 0.0) || !std::isfinite(options.rate) || options.rate > 1e5) {
    throw Error("executive: rate must be in (0, 100000] Hz, got " + std::to_string(options.rate));
  }
  if (options.max_catch_up_ticks < 1) throw Error("executive: max_catch_up_ticks must be >= 1");
  if (!(options.shaping_velocity_fraction > 0.0 && options.shaping_velocity_fraction <= 1.0) ||
      !(options.shaping_acceleration_fraction > 0.0 &&
        options.shaping_acceleration_fraction <= 1.0)) {
    throw Error("executive: the shaping fractions must be in (0, 1]");
  }
  if (options.max_commands_per_tick < 1)
    throw Error("executive: max_commands_per_tick must be >= 1");
  validate(options.robot, "executive");
}

ExecutiveBase::Core::Core(const ExecutiveOptions& o, CommandInbox& inbox)
    : options(o),
      reader(inbox),
      commander(o.robot.commander_timeout),
      compute_window(o.timing_window),
      latency_window(o.timing_window) {
  period_ns = std::llround(1e9 / o.rate);
  schedule.period_ns = period_ns;
  dt = static_cast<double>(period_ns) * 1e-9;
  options.stepper.period = dt;
  supervisor.set_period(dt);
}

ExecutiveBase::Core::~Core() = default;

void ExecutiveBase::Core::trip(SupervisorFault fault) noexcept {
  cancel_pending_start();
  supervisor.trip(fault);
  mode->tripped();
}

void ExecutiveBase::Core::discard(const Command& command) noexcept {
  if (command.kind == CommandKind::kStart && command.primitive != active && slots != nullptr) {
    slots->abandon(command.primitive);
  }
}

void ExecutiveBase::Core::report(const Command& command, Rejection rejection,
                                 MotionState before) noexcept {
  if (!outcomes.try_push(outcome_of(command, rejection, before, active, schedule.last_tick)))
    bump(lost_outcomes);
}

// One wake-up: the robot loop's measured state, the watchdogs, the halts and then the queued
// commands at the last tick's time, the periods up to the tick whose time has come (the
// setpoints of missed ticks skipped, so there is no burst), that tick's setpoint published.
std::int64_t ExecutiveBase::Core::tick(std::int64_t now) noexcept {
  TickSchedule::Due when;
  if (!schedule.due(now, options.max_catch_up_ticks, when)) {
    return schedule.deadline_of(schedule.last_tick + 1);  // early: nothing to do
  }
  return tick_due(now, when);
}

std::int64_t ExecutiveBase::Core::tick_due(std::int64_t now,
                                           const TickSchedule::Due& when) noexcept {
  if (when.missed > 0) {
    bump(deadline_misses);
    bump(skipped_ticks, when.missed);
  }
  now_ns = now;
  if (robot != nullptr) robot->supervise(when.steps);
  watch_commander();
  drain_commands();
  // Before the robot loop's first state nothing is published and nothing moves.
  for (std::int64_t k = 0; k < when.steps && publishing; ++k) advance();
  schedule.last_tick = when.tick;
  store_report();
  if (publishing) {
    SetpointInfo info;
    info.tick = when.tick;
    info.utime = schedule.utime_of(when.tick);
    info.primitive = active;
    info.sequence = accepted_sequence;
    mode->publish(info);
    bump(ticks);
    store_published();
  }
  published_tick.store(when.tick, std::memory_order_relaxed);
  return schedule.done(when.tick);
}

void ExecutiveBase::Core::store_published() noexcept {
  state.store(static_cast<std::uint8_t>(mode->state()), std::memory_order_relaxed);
  active_primitive.store(active, std::memory_order_relaxed);
  published_cap.store(cap, std::memory_order_relaxed);
  at_rest.store(supervisor.at_rest(), std::memory_order_relaxed);
  stop_time.store(path_stop_time(), std::memory_order_relaxed);
  brake_time.store(supervisor.stop_time(), std::memory_order_relaxed);
  supervisor_fault.store(static_cast<std::uint8_t>(supervisor.fault()), std::memory_order_relaxed);
}

// The halts latched since the last tick, before any queued command; then their outcomes.
void ExecutiveBase::Core::take_halts() noexcept {
  if (reader.take_brake() && publishing && !supervisor.at_rest()) {
    latch(HoldReason::kSupervisor, static_cast<double>(SupervisorFault::kBrakeRequested), 0.0);
    trip(SupervisorFault::kBrakeRequested);
  }
  const MotionState before = mode->state();
  CommandKind kind = CommandKind::kStop;
  if (reader.take_halt(kind)) {
    // The operator halted: no recovery move on its own.
    if (publishing && robot != nullptr) robot->decline_recovery();
    halt(kind);
  }
  Command command;
  while (reader.next_halt(command)) report(command, Rejection::kNone, before);
}

void ExecutiveBase::Core::drain_commands() noexcept {
  take_halts();
  Command command;
  bool late = false;
  for (int n = 0; n < options.max_commands_per_tick && reader.next(command, late); ++n) {
    const MotionState before = mode->state();
    Rejection rejection = Rejection::kNone;
    if (late) {
      rejection = Rejection::kSuperseded;
      bump(superseded);
      discard(command);
    } else {
      rejection = publishing ? apply(command) : refuse_while_waiting(command);
    }
    if (rejection == Rejection::kNone) accepted(command);
    report(command, rejection, before);
  }
}

void ExecutiveBase::Core::accepted(const Command& command) noexcept {
  accepted_sequence = command.sequence;
  last_sequence.store(command.sequence, std::memory_order_relaxed);
  // A start or a resume the operator gave clears what the executive had latched.
  if ((command.kind == CommandKind::kStart || command.kind == CommandKind::kResume) &&
      latched != HoldReason::kWaitingForRobot) {
    latched = HoldReason::kNone;
  }
  if (command.kind == CommandKind::kStart && !pending_start.active) started();
}

// A start made: what a STOP or a fault left behind (the stop's watch, the supervisor's hold,
// the speed cap, a declined recovery) ends with it.
void ExecutiveBase::Core::started() noexcept {
  stop_watch.cancel();
  supervisor.release();
  cap = std::numeric_limits<double>::infinity();
  if (robot != nullptr) robot->allow_recovery();
}

// A START from rest is made at once; one while the published setpoint moves pauses the
// motion along its path (a STOP or an approach's ramp under way ends first) and is made from
// rest, so that it enters within the motion's own acceleration like a start from rest, where
// one blended in at speed added up to 3.7x the motion's own peak |a| (docs/daemon.md,
// "Restarts"). One with a start position is refused while moving (the mode's start()). A
// START that is refused changes nothing, a pending start included.
Rejection ExecutiveBase::Core::start(const Command& command) noexcept {
  if (command.has_start || ready_to_start()) {
    // At rest the speed cap is released (limits.hpp): the start is not made under a cap the
    // last ticks of a pause left (a ramp to it, then a slow one to the commanded speed).
    const double before = cap;
    if (ready_to_start()) cap = std::numeric_limits<double>::infinity();
    const Rejection rejection = mode->start(command);
    if (rejection == Rejection::kNone) {
      cancel_pending_start();
    } else {
      cap = before;
    }
    return rejection;
  }
  const Rejection refused = mode->admit(command);
  if (refused != Rejection::kNone) {
    discard(command);
    return refused;
  }
  cancel_pending_start();
  pending_start.active = true;
  pending_start.command = command;
  if (mode->advancing()) mode->path_command(CommandKind::kPause, 0.0);
  return Rejection::kNone;  // an installed primitive's slot stays busy until the start
}

// A goal while a start is pending is the goal of that start (it is not the paused motion's).
Rejection ExecutiveBase::Core::set_goal(const Command& command) noexcept {
  if (!pending_start.active) return mode->set_goal(command);
  Command& next = pending_start.command;
  if (command.primitive >= 0 && command.primitive != next.primitive)
    return Rejection::kWrongPrimitive;
  const Rejection rejection = mode->admit(command);
  if (rejection != Rejection::kNone) return rejection;
  next.goal = command.goal;
  next.has_goal = true;
  return Rejection::kNone;
}

// The pending start, at rest. It fails only where a start from rest would (a non-finite
// state): the motion is then held by the supervisor with the step failure as the reason.
void ExecutiveBase::Core::start_pending() noexcept {
  // What was checked on receipt is checked again now: a robot state gone stale or a tracking
  // error meanwhile (RobotLoop::gate()), and a commander silent for longer than its timeout
  // (the watchdog pauses only what advances): the start is not made, the motion stays paused.
  if (commander.trips(now_ns, true)) {
    cancel_pending_start();
    latch(HoldReason::kCommanderSilent, commander.age(now_ns), commander.timeout());
    return;
  }
  if (robot != nullptr && robot->gate(pending_start.command) != Rejection::kNone) {
    cancel_pending_start();
    return;
  }
  pending_start.active = false;
  cap = std::numeric_limits<double>::infinity();  // at rest (Core::start)
  const Rejection rejection = mode->start(pending_start.command);
  if (rejection == Rejection::kNone) {
    started();
    return;
  }
  bump(step_failures);
  trip(SupervisorFault::kStepFailure);
}

void ExecutiveBase::Core::cancel_pending_start() noexcept {
  if (!pending_start.active) return;
  pending_start.active = false;
  discard(pending_start.command);
}

// Before the first robot state nothing moves: stop and pause are no-ops, the rest waits.
Rejection ExecutiveBase::Core::refuse_while_waiting(const Command& command) noexcept {
  if (command.kind == CommandKind::kStop || command.kind == CommandKind::kPause)
    return Rejection::kNone;
  discard(command);
  return Rejection::kWaitingForRobot;
}

Rejection ExecutiveBase::Core::apply(const Command& command) noexcept {
  const bool halting = command.kind == CommandKind::kStop || command.kind == CommandKind::kPause;
  if (braking() || (robot != nullptr && robot->recovering())) {
    // After a fault: nothing but stopping until at rest. Stop and pause are done already: the
    // brake ends at rest, and the move after a tracking fault goes towards the robot (a stale
    // robot state stops it, RobotLoop::supervise()).
    if (halting) return Rejection::kNone;
    discard(command);
    if (latched == HoldReason::kTrackingStop) return Rejection::kFaultRecovery;
    return braking() ? Rejection::kSupervisorHold : Rejection::kNotApplicable;
  }
  if (robot != nullptr) {
    const Rejection gated = robot->gate(command);
    if (gated != Rejection::kNone) {
      discard(command);
      return gated;
    }
  }
  if (halting) cancel_pending_start();  // (submit() latches halts: halt() does it there)
  switch (command.kind) {
    case CommandKind::kStart: return start(command);
    case CommandKind::kSetGoal: return set_goal(command);
    case CommandKind::kPause: {
      // Idle or already stopping: nothing to pause, and nothing moves on: done.
      const Rejection rejection = mode->path_command(command.kind, command.value);
      const MotionState now = mode->path_state();
      const bool still = now == MotionState::kIdle || now == MotionState::kStopping;
      return rejection == Rejection::kNotApplicable && still ? Rejection::kNone : rejection;
    }
    case CommandKind::kStop: {
      // A stop always works: at rest, or already stopping, it is done.
      const Rejection rejection = mode->path_command(command.kind, command.value);
      return rejection == Rejection::kNotApplicable ? Rejection::kNone : rejection;
    }
    case CommandKind::kSpeed: {
      const Rejection rejection = mode->path_command(command.kind, command.value);
      if (rejection == Rejection::kNone) speed_scale = command.value;
      return rejection;
    }
    case CommandKind::kResume:
      // A start under way moves the motion again: a RESUME has nothing left to do.
      if (pending_start.active) return Rejection::kNone;
      return mode->path_command(command.kind, command.value);
    case CommandKind::kSeekPhase:
    case CommandKind::kSeekArcLength:
      // Of the motion a pending start replaces: a seek is the started motion's, after it.
      if (pending_start.active) return Rejection::kNotApplicable;
      return mode->path_command(command.kind, command.value);
  }
  return Rejection::kUnknownAction;
}

// STOP or PAUSE, in every state: never refused, and nothing queued before it undoes it. A
// recovery move is stopped (a pause of it too); a brake ends at rest with no move after it.
void ExecutiveBase::Core::halt(CommandKind kind) noexcept {
  cancel_pending_start();
  if (!publishing) return;
  if (robot != nullptr) robot->cancel_recovery();
  if (braking()) return;
  // A recovery move is stopped by a PAUSE too (JointMode::halt): watched as a STOP.
  const bool stops = kind == CommandKind::kStop || (robot != nullptr && robot->recovering());
  if (stops && !stop_watch.watching() && !supervisor.at_rest()) {
    stop_watch.start(path_stop_time() + mode->speed_ramp_time());
  }
  mode->halt(kind);
}

// Before each period: brakes a STOP (along the path, or of an approach move) that would not be
// at rest in time (stop_watch.hpp; the brake from the published state takes
// supervisor.stop_time() at most).
void ExecutiveBase::Core::watch_stop() noexcept {
  if (braking()) {
    stop_watch.cancel();
    return;
  }
  const bool rested = supervisor.at_rest() && mode->path_state() == MotionState::kIdle;
  if (stop_watch.overrun(dt, supervisor.stop_time(), rested)) trip(SupervisorFault::kStopOverrun);
}

// How long a STOP along the path takes from the published state: the motion's speed ramp to
// rest, then the supervisor's brake time as a margin; while a STOP is under way, at least what
// is left of its budget (a stop in progress keeps the ramp it began with).
double ExecutiveBase::Core::path_stop_time() const noexcept {
  if (supervisor.at_rest()) return 0.0;
  return std::max(mode->stop_ramp_time() + supervisor.stop_time(), stop_watch.remaining());
}

// A commander silent for longer than robot.commander_timeout pauses a moving motion, with or
// without the robot loop (commander_watchdog.hpp).
void ExecutiveBase::Core::watch_commander() noexcept {
  if (!publishing || !commander.trips(now_ns, advancing())) return;
  latch(HoldReason::kCommanderSilent, commander.age(now_ns), commander.timeout());
  halt(CommandKind::kPause);
}

void ExecutiveBase::Core::advance() noexcept {
  watch_stop();
  if (pending_start.active && !braking() && ready_to_start()) start_pending();
  // While the supervisor brakes from the published state nothing else moves.
  if (!braking() && !mode->advance()) {
    bump(step_failures);
    trip(SupervisorFault::kStepFailure);
  }
  supervise_output();
  mode->after_period();
}

// The last stage of every period: the supervisor admits the setpoint or brakes. Whatever it
// publishes is the published state; when its brake reaches rest the motion holds there.
void ExecutiveBase::Core::supervise_output() noexcept {
  const bool was_braking = braking();
  Components& p = components_p;
  Components& v = components_v;
  Components& a = components_a;
  mode->pack(p, v, a);
  const SupervisorFault fault = supervisor.admit(p.data(), v.data(), a.data());
  if (supervisor.bounded()) bump(limit_interventions);
  mode->unpack(p, v, a);
  if (fault == SupervisorFault::kNone) return;
  const bool tripped = supervisor.faults() != faults_seen;
  if (tripped) {
    cancel_pending_start();  // a fault ends it, as trip() does: only a later START moves
    faults_seen = supervisor.faults();
    hold_pending = true;
    bump(supervisor_faults);
    mode->tripped();  // a fault admit() found ends the mode's own transitions as trip() does
    if (latched == HoldReason::kNone || latched == HoldReason::kPhaseStopping ||
        latched == HoldReason::kSpeedCap) {
      latch(HoldReason::kSupervisor, static_cast<double>(fault), 0.0);
    }
  }
  if (tripped || was_braking) bump(limit_interventions);
  mode->braked();
  if (hold_pending && !supervisor.braking()) {
    hold_pending = false;
    cap = std::numeric_limits<double>::infinity();
    mode->brake_done();
  }
}

// The report for the status (relaxed stores; the status reads each value whole).
void ExecutiveBase::Core::store_report() noexcept {
  Report& r = report_out;
  r.waiting.store(!publishing, std::memory_order_relaxed);
  r.commander_age.store(commander.age(now_ns), std::memory_order_relaxed);
  HoldReason reason = latched;
  double value = latched_value;
  double limit = latched_limit;
  const double factor = robot != nullptr ? robot->phase_factor() : 1.0;
  if (!publishing) {
    reason = HoldReason::kWaitingForRobot;
  } else if (reason == HoldReason::kNone && factor < 1.0 && in_motion() &&
             robot->slowed_by_torque()) {
    reason = HoldReason::kExternalTorque;
    value = robot->external_torque();
    limit = options.robot.torque_slow_from;
  } else if (reason == HoldReason::kNone && factor < 1.0 && in_motion()) {
    reason = HoldReason::kPhaseStopping;
    value = robot->tracking_error();
    limit = options.robot.slow_from;
  } else if (reason == HoldReason::kNone && pending_start.active) {
    reason = HoldReason::kStartFromRest;
    value = 0.0;
    limit = 0.0;
  } else if (reason == HoldReason::kNone && cap < 0.99 * speed_scale && in_motion()) {
    reason = HoldReason::kSpeedCap;
    value = cap;
    limit = speed_scale;
  }
  r.reason.store(static_cast<std::uint8_t>(reason), std::memory_order_relaxed);
  r.value.store(value, std::memory_order_relaxed);
  r.limit.store(limit, std::memory_order_relaxed);
  if (robot != nullptr) robot->store_report(r);
  double arc_length = 0.0;
  double progress = 0.0;
  mode->report(r.goal, arc_length, progress);
  r.arc_length.store(arc_length, std::memory_order_relaxed);
  r.progress.store(progress, std::memory_order_relaxed);
  r.speed_scale.store(speed_scale, std::memory_order_relaxed);
}

// ---- ExecutiveBase: the core's face to the command thread, the status and the tick thread.

ExecutiveBase::ExecutiveBase() = default;
ExecutiveBase::~ExecutiveBase() = default;

void ExecutiveBase::attach(std::unique_ptr<Core> core) noexcept { core_ = std::move(core); }

int ExecutiveBase::dofs() const noexcept { return core_->values; }
const Limits& ExecutiveBase::limits() const noexcept { return *core_->limits; }
int ExecutiveBase::primitive_count() const noexcept { return core_->mode->primitive_count(); }
int ExecutiveBase::find_primitive(std::string_view name) const noexcept {
  for (int i = 0; i < primitive_count(); ++i) {
    if (core_->mode->primitive_name(i) == name) return i;
  }
  return -1;
}
const std::string& ExecutiveBase::primitive_name(int index) const {
  return core_->mode->primitive_name(index);
}
ExecutiveBase::Summary ExecutiveBase::summary(int index) const {
  return core_->mode->summary(index);
}
std::int64_t ExecutiveBase::period_ns() const noexcept { return core_->period_ns; }
const ExecutiveOptions& ExecutiveBase::options() const noexcept { return core_->options; }
bool ExecutiveBase::pose_mode() const noexcept { return core_->pose; }
PrimitiveSlots* ExecutiveBase::slots() noexcept { return core_->slots; }
ExecutiveBase::OutcomeQueue& ExecutiveBase::outcomes() noexcept { return core_->outcomes; }

void ExecutiveBase::begin(std::int64_t origin_ns, std::int64_t origin_utime) noexcept {
  core_->commander.note(origin_ns);
  core_->now_ns = origin_ns;
  core_->schedule.begin(origin_ns, origin_utime);
  // The status is right before the first tick too (on a driver's clock that is its first
  // status, or state_timeout later): waiting for the robot, not idle.
  core_->store_report();
}
std::int64_t ExecutiveBase::tick(std::int64_t now) noexcept { return core_->tick(now); }

void ExecutiveBase::record_timing(std::int64_t latency_ns, std::int64_t compute_ns,
                                  std::int64_t end, std::int64_t next_deadline) noexcept {
  Core& s = *core_;
  s.latency_window.record(latency_ns);
  s.compute_window.record(compute_ns);
  s.latency_histogram.record(latency_ns);
  s.compute_histogram.record(compute_ns);
  if (end > next_deadline) bump(s.deadline_misses);
}

void ExecutiveBase::run(Clock& clock, const std::atomic<bool>& stop) noexcept {
  std::int64_t deadline = core_->schedule.next_deadline;
  while (!stop.load(std::memory_order_relaxed)) {
    clock.sleep_until(deadline);
    const std::int64_t woke = clock.now();
    const std::int64_t next = tick(woke);
    const std::int64_t done = clock.now();
    if (woke >= deadline) record_timing(woke - deadline, done - woke, done, next);
    deadline = next;
  }
}

namespace {
// A driver's status period shorter than kDriverPeriodTolerance periods: the motion would run
// faster than the driver's time allows for the configured period.
bool shorter_than_allowed(std::int64_t driver_period_ns, std::int64_t period_ns) noexcept {
  return static_cast<double>(driver_period_ns) <
         ExecutiveBase::kDriverPeriodTolerance * static_cast<double>(period_ns);
}
}  // namespace

void ExecutiveBase::tick_cycles(std::int64_t now, std::int64_t cycles,
                                std::int64_t driver_period_ns) noexcept {
  Core& s = *core_;
  s.driver_period_ns = driver_period_ns;
  const bool too_fast = driver_period_ns > 0 && shorter_than_allowed(driver_period_ns, s.period_ns);
  if (too_fast && !s.driver_too_fast && s.publishing) {
    s.latch(HoldReason::kDriverPeriod, 1e-9 * static_cast<double>(driver_period_ns),
            1e-9 * static_cast<double>(s.period_ns));
    s.halt(CommandKind::kStop);  // along the path: the motion runs at most at the wall clock
  }
  s.driver_too_fast = too_fast;
  TickSchedule::Due when;
  when.tick = s.schedule.last_tick + std::max<std::int64_t>(cycles, 1);
  when.missed = when.tick - s.schedule.last_tick - 1;
  when.steps =
      std::min<std::int64_t>(when.tick - s.schedule.last_tick, s.options.max_catch_up_ticks);
  s.tick_due(now, when);
}

// Latency on the driver's clock: from the status' arrival to the wake-up; an overrun is a
// setpoint made later than one period after the status it answers (the driver's next cycle).
// A driver that pauses pauses the motion; one silent for longer than the robot loop's stale
// timeout (and a period) gets ticks on aldmpd's own clock, whose first finds the state stale.
void ExecutiveBase::run_on_driver(Clock& clock, DriverClock& driver,
                                  const std::atomic<bool>& stop) noexcept {
  const std::int64_t period = core_->period_ns;
  const double timeout = core_->options.robot.state_timeout;
  const std::int64_t grace =
      period +
      (timeout > 0.0 ? static_cast<std::int64_t>(std::llround(timeout * 1e9)) : 5 * period);
  const std::int64_t early = period - period / 10;
  // The motion's time on the wall clock: the last tick's, at most half a period ahead of it
  // and at most kDriverLagPeriods behind (statuses the transport delivered late, in a burst
  // whose first one woke the tick, are each a period of the motion when they come).
  constexpr std::int64_t kDriverLagPeriods = 5;
  std::int64_t motion = clock.now();
  std::int64_t deadline = motion + grace;
  std::int64_t pending = 0;  // statuses not answered yet
  while (!stop.load(std::memory_order_relaxed)) {
    pending += driver.wait_until(deadline);
    const std::int64_t woke = clock.now();
    // A driver whose period is measured and not shorter than the configured one: a tick per
    // status. Otherwise (not measured yet, or too fast) the wall clock bounds the motion.
    const std::int64_t measured = driver.measured_period();
    const bool bounded = shorter_than_allowed(measured, period);  // 0: not measured yet
    if (bounded && pending > 0 && woke - motion < early) {  // wait for the motion's next period
      deadline = motion + early;
      continue;
    }
    const bool silent = pending == 0;
    const std::int64_t steps =
        silent || !bounded
            ? std::max<std::int64_t>(pending, 1)
            : std::clamp<std::int64_t>((woke - motion + period / 2) / period, 1, pending);
    tick_cycles(woke, steps, measured);
    const std::int64_t done = clock.now();
    motion = std::max(motion + steps * period, woke - kDriverLagPeriods * period);
    if (!silent) {
      const std::int64_t arrived = std::min(driver.last_arrival(), woke);
      record_timing(woke - arrived, done - woke, done, arrived + period);
      deadline = woke + grace;
    } else {  // silent: on its own clock until the statuses come back
      record_timing(woke - deadline, done - woke, done, deadline + period);
      deadline += period;
    }
    pending = 0;
  }
}

void ExecutiveBase::submit_robot_state(const RobotState& state) noexcept {
  if (core_->robot != nullptr) core_->robot->submit(state);
}
void ExecutiveBase::note_command(std::int64_t now_ns) noexcept { core_->commander.note(now_ns); }

ExecutiveCounters ExecutiveBase::counters() const noexcept {
  const Core& s = *core_;
  constexpr auto relaxed = std::memory_order_relaxed;
  ExecutiveCounters c;
  c.ticks = s.ticks.load(relaxed);
  c.last_tick = s.published_tick.load(relaxed);
  c.deadline_misses = s.deadline_misses.load(relaxed);
  c.skipped_ticks = s.skipped_ticks.load(relaxed);
  c.lost_outcomes = s.lost_outcomes.load(relaxed);
  c.step_failures = s.step_failures.load(relaxed);
  c.limit_interventions = s.limit_interventions.load(relaxed);
  c.last_sequence = s.last_sequence.load(relaxed);
  c.state = static_cast<MotionState>(s.state.load(relaxed));
  c.primitive = s.active_primitive.load(relaxed);
  c.speed_cap = s.published_cap.load(relaxed);
  c.at_rest = s.at_rest.load(relaxed);
  c.stop_time = s.stop_time.load(relaxed);
  c.brake_time = s.brake_time.load(relaxed);
  c.supervisor_fault = s.supervisor_fault.load(relaxed);
  c.supervisor_faults = s.supervisor_faults.load(relaxed);
  c.robot_outliers = s.robot_outliers.load(relaxed);
  c.superseded = s.superseded.load(relaxed);
  c.phase_brakes = s.phase_brakes.load(relaxed);
  return c;
}

RobotLoopReport ExecutiveBase::robot_report() const noexcept {
  const Core::Report& r = core_->report_out;
  constexpr auto relaxed = std::memory_order_relaxed;
  RobotLoopReport out;
  out.waiting = r.waiting.load(relaxed);
  out.fresh = r.fresh.load(relaxed);
  out.received = r.received.load(relaxed);
  out.age = r.age.load(relaxed);
  out.tracking_error = r.error.load(relaxed);
  out.phase_stop_factor = r.factor.load(relaxed);
  out.commander_age = r.commander_age.load(relaxed);
  out.reason = static_cast<HoldReason>(r.reason.load(relaxed));
  out.reason_value = r.value.load(relaxed);
  out.reason_limit = r.limit.load(relaxed);
  for (std::size_t i = 0; i < out.measured.size(); ++i) {
    out.measured[i] = r.measured[i].load(relaxed);
    out.goal[i] = r.goal[i].load(relaxed);
  }
  out.arc_length = r.arc_length.load(relaxed);
  out.progress = r.progress.load(relaxed);
  out.speed_scale = r.speed_scale.load(relaxed);
  return out;
}

const TimingWindow& ExecutiveBase::compute_window() const noexcept { return core_->compute_window; }
const TimingWindow& ExecutiveBase::latency_window() const noexcept { return core_->latency_window; }
const TimingHistogram& ExecutiveBase::compute_histogram() const noexcept {
  return core_->compute_histogram;
}
const TimingHistogram& ExecutiveBase::latency_histogram() const noexcept {
  return core_->latency_histogram;
}

}  // namespace aldmp
