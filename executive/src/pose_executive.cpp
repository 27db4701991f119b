#include "aldmp/executive/pose_executive.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <unordered_set>

#include "aldmp/error.hpp"
#include "aldmp/envelope.hpp"
#include "aldmp/executive/commander_watchdog.hpp"
#include "aldmp/executive/limits.hpp"
#include "aldmp/executive/stop_watch.hpp"
#include "aldmp/executive/supervisor.hpp"
#include "aldmp/quaternion.hpp"

namespace aldmp {
namespace {

void bump(std::atomic<std::int64_t>& counter, std::int64_t by = 1) noexcept {
  counter.store(counter.load(std::memory_order_relaxed) + by, std::memory_order_relaxed);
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

Pose pose_of(const std::array<double, kMaxCommandDofs>& values) noexcept {
  Pose pose;
  pose.position = Eigen::Vector3d(values[0], values[1], values[2]);
  pose.orientation = Eigen::Quaterniond(values[3], values[4], values[5], values[6]);
  return pose;
}

// An explicit start pose is accepted where the setpoint is (no approach move in pose mode).
constexpr double kStartPositionTolerance = 1e-4;  // [m]
constexpr double kStartAngleTolerance = 1e-4;     // [rad]

}  // namespace

void validate(const PoseLimits& limits, const std::string& where) {
  const auto check = [&](double value, const char* key) {
    if (!(value >= 0.0) || !std::isfinite(value)) {
      std::ostringstream message;
      message << where << ": pose_limits." << key << ": must be finite and > 0 (0 = derived), got " << value;
      throw Error(message.str());
    }
  };
  check(limits.linear_velocity, "linear_velocity");
  check(limits.linear_acceleration, "linear_acceleration");
  check(limits.angular_velocity, "angular_velocity");
  check(limits.angular_acceleration, "angular_acceleration");
  check(limits.linear_jerk, "linear_jerk");
  check(limits.angular_jerk, "angular_jerk");
  if (std::isnan(limits.workspace_min[0]) && std::isnan(limits.workspace_max[0])) return;
  for (std::size_t i = 0; i < 3; ++i) {
    if (!(limits.workspace_min[i] < limits.workspace_max[i]) || !std::isfinite(limits.workspace_min[i]) ||
        !std::isfinite(limits.workspace_max[i])) {
      std::ostringstream message;
      message << where << ": pose_limits.workspace_min[" << i << "] = " << limits.workspace_min[i]
              << " must be finite and below workspace_max[" << i << "] = " << limits.workspace_max[i]
              << " (give both, or neither for the derived box)";
      throw Error(message.str());
    }
  }
}

struct PoseExecutive::Impl {
  PoseExecutiveOptions options;
  PoseSetpointSink& sink;
  std::vector<std::unique_ptr<PoseStepper>> steppers;
  PoseLimits limits;            // in force
  std::string limits_source;
  Limits status_limits;         // what the status and the intake read (max_speed_scale, sources)
  Limits cap_limits;            // 2 "DOFs": the linear and the angular norm
  std::string workspace_source;
  Setpoint cap_input;           // the norms of the last setpoint, for speed_cap
  TickSchedule schedule;
  double dt = 0.0;

  InboxReader reader;
  OutcomeQueue outcomes;

  // Tick-thread state.
  int active = 0;
  PoseSetpoint setpoint;
  double speed_scale = 1.0;  // commanded, kept across primitives
  double cap = std::numeric_limits<double>::infinity();
  std::int64_t accepted_sequence = 0;
  std::array<double, kPoseValues> goal_in_force{};
  Pose published;
  Eigen::Vector3d published_linear_velocity = Eigen::Vector3d::Zero();
  Eigen::Vector3d published_angular_velocity = Eigen::Vector3d::Zero();
  // The last stage (supervisor.hpp): components 0-2 the position (the workspace box, the linear
  // norms), 3-5 the rotation (the angular norms; the orientation follows from omega).
  Supervisor supervisor;
  std::int64_t faults_seen = 0;
  bool hold_pending = false;
  bool braking() const noexcept { return supervisor.braking() || hold_pending; }
  // Why the executive itself holds the motion back (the status's reason), as Executive's.
  CommanderWatchdog commander{options.executive.robot.commander_timeout};  // fed by the LCM thread
  std::int64_t now_ns = 0;  // this wake-up
  HoldReason latched = HoldReason::kNone;
  double latched_value = 0.0;
  double latched_limit = 0.0;
  // An accepted STOP is at rest within the stop time reported at it plus one speed ramp: the
  // PoseStepper's stop ramps the speed scale, but offsets it blends out (a start away from the
  // primitive's path) and its goal filter run on in time; a stop that would overrun brakes at
  // the limits (SupervisorFault::kStopOverrun).
  StopWatch stop_watch;

  // Shared with other threads.
  std::atomic<std::int64_t> ticks{0}, published_tick{0}, deadline_misses{0}, skipped_ticks{0},
      lost_outcomes{0}, step_failures{0}, limit_interventions{0}, last_sequence{0}, superseded{0};
  std::atomic<bool> published_at_rest{true};
  std::atomic<double> stop_time{0.0}, brake_time{0.0};
  std::atomic<std::uint8_t> supervisor_fault{0};
  std::atomic<std::int64_t> supervisor_faults{0};
  std::atomic<std::uint8_t> state{static_cast<std::uint8_t>(MotionState::kIdle)};
  std::atomic<int> active_primitive{0};
  std::atomic<double> published_cap{std::numeric_limits<double>::infinity()};
  std::atomic<double> report_arc_length{0.0}, report_progress{0.0}, report_speed_scale{1.0};
  std::atomic<double> report_commander_age{-1.0}, report_value{0.0}, report_limit{0.0};
  std::atomic<std::uint8_t> report_reason{0};
  std::array<std::atomic<double>, kPoseValues> report_goal{};
  TimingWindow compute_window;
  TimingWindow latency_window;
  TimingHistogram compute_histogram;
  TimingHistogram latency_histogram;

  Impl(const PoseExecutiveOptions& o, PoseSetpointSink& s, CommandInbox& in)
      : options(o), sink(s), reader(in), compute_window(o.executive.timing_window),
        latency_window(o.executive.timing_window) {}

  PoseStepper& stepper() noexcept { return *steppers[static_cast<std::size_t>(active)]; }
  const PoseStepper& stepper() const noexcept { return *steppers[static_cast<std::size_t>(active)]; }

  bool in_workspace(const Pose& pose) const noexcept {
    const std::array<double, 6> p{pose.position.x(), pose.position.y(), pose.position.z(), 0.0, 0.0, 0.0};
    return supervisor.inside(p.data());
  }

  void store_goal(const Pose& pose) noexcept {
    goal_in_force = {pose.position.x(), pose.position.y(), pose.position.z(), pose.orientation.w(),
                     pose.orientation.x(), pose.orientation.y(), pose.orientation.z()};
  }

  void report(const Command& command, Rejection rejection, MotionState before) noexcept {
    if (!outcomes.try_push(outcome_of(command, rejection, before, active, schedule.last_tick))) bump(lost_outcomes);
  }

  Rejection start(const Command& command) noexcept {
    const MotionState now = setpoint.state;
    const bool at_rest = now == MotionState::kIdle || now == MotionState::kFinished;
    if (braking()) return Rejection::kSupervisorHold;
    if (command.primitive < 0 || command.primitive >= static_cast<int>(steppers.size())) {
      return Rejection::kUnknownPrimitive;  // the intake names only loaded ones
    }
    if (command.has_start) {
      if (!at_rest) return Rejection::kStartWhileMoving;
      const Pose from = pose_of(command.start_position);
      if ((from.position - setpoint.position).norm() > kStartPositionTolerance ||
          angle_between(from.orientation, setpoint.orientation) > kStartAngleTolerance) {
        return Rejection::kOutOfRange;  // no approach move in pose mode (docs/daemon.md)
      }
    }
    PoseStepper& next = *steppers[static_cast<std::size_t>(command.primitive)];
    if (&next != &stepper()) {
      next.set_speed_scale(speed_scale);
      next.set_speed_cap(cap);
    }
    Pose from;
    from.position = setpoint.position;
    from.orientation = setpoint.orientation;
    const Eigen::Vector3d zero = Eigen::Vector3d::Zero();
    const Eigen::Vector3d& linear = command.has_start ? zero : setpoint.linear_velocity;
    const Eigen::Vector3d& angular = command.has_start ? zero : setpoint.angular_velocity;
    const Eigen::Vector3d& linear_acceleration = command.has_start ? zero : setpoint.linear_acceleration;
    const Eigen::Vector3d& angular_acceleration = command.has_start ? zero : setpoint.angular_acceleration;
    const Pose goal = command.has_goal ? pose_of(command.goal) : next.primitive().data().goal;
    if (!in_workspace(goal)) return Rejection::kOutsideLimits;
    // From the published state, accelerations included: a switch between primitives is
    // continuous in acceleration too.
    const Rejection rejection = rejection_of(
        next.start(&from, &linear, &angular, &goal, &linear_acceleration, &angular_acceleration));
    if (rejection != Rejection::kNone) return rejection;
    active = command.primitive;
    store_goal(goal);
    return rejection;
  }

  Rejection apply(const Command& command) noexcept {
    PoseStepper& current = stepper();
    const MotionState now = current.state();
    if (braking() && command.kind != CommandKind::kStop && command.kind != CommandKind::kPause) {
      return Rejection::kSupervisorHold;  // after a fault: nothing but stopping until at rest
    }
    switch (command.kind) {
      case CommandKind::kStart: return start(command);
      case CommandKind::kSetGoal: {
        if (command.primitive >= 0 && command.primitive != active) return Rejection::kWrongPrimitive;
        if (now == MotionState::kIdle) return Rejection::kNotApplicable;
        const Pose goal = pose_of(command.goal);
        if (!in_workspace(goal)) return Rejection::kOutsideLimits;
        const Rejection rejection = rejection_of(current.set_goal(goal));
        if (rejection == Rejection::kNone) store_goal(goal);
        return rejection;
      }
      case CommandKind::kPause: {
        const Rejection r = rejection_of(current.pause());
        return r == Rejection::kNotApplicable && (now == MotionState::kIdle || now == MotionState::kStopping)
                   ? Rejection::kNone
                   : r;
      }
      case CommandKind::kResume: return rejection_of(current.resume());
      case CommandKind::kStop: {
        const Rejection r = rejection_of(current.stop());
        return r == Rejection::kNotApplicable ? Rejection::kNone : r;  // a stop always works
      }
      case CommandKind::kSpeed: {
        const Rejection rejection = rejection_of(current.set_speed_scale(command.value));
        if (rejection == Rejection::kNone) speed_scale = command.value;
        return rejection;
      }
      case CommandKind::kSeekPhase: return rejection_of(current.seek_phase(command.value));
      case CommandKind::kSeekArcLength: return rejection_of(current.seek_arc_length(command.value));
    }
    return Rejection::kUnknownAction;
  }

  // STOP or PAUSE: never refused, never undone by a command queued before it.
  void halt(CommandKind kind) noexcept {
    if (braking()) return;
    if (kind == CommandKind::kStop && !stop_watch.watching() && !supervisor.at_rest()) {
      stop_watch.start(path_stop_time() + options.executive.stepper.speed_ramp_time);
    }
    halt_along_path(stepper(), kind);
  }

  // Before each period: brakes a STOP along the path that would not be at rest in time (the
  // brake from the published state takes supervisor.stop_time() at most).
  void watch_stop() noexcept {
    if (braking()) return;
    const bool at_rest = supervisor.at_rest() && stepper().state() == MotionState::kIdle;
    if (stop_watch.overrun(dt, supervisor.stop_time(), at_rest)) supervisor.trip(SupervisorFault::kStopOverrun);
  }

  void latch(HoldReason reason, double value, double limit) noexcept {
    latched = reason;
    latched_value = value;
    latched_limit = limit;
  }

  // Moving on along the path (what a pause would stop).
  bool advancing() const noexcept {
    const MotionState now = stepper().state();
    return !braking() && (now == MotionState::kRunning || now == MotionState::kSettling);
  }

  // A commander silent for longer than robot.commander_timeout pauses a moving motion
  // (commander_watchdog.hpp), as in joint mode.
  void watch_commander() noexcept {
    if (!commander.trips(now_ns, advancing())) return;
    latch(HoldReason::kCommanderSilent, commander.age(now_ns), commander.timeout());
    halt(CommandKind::kPause);
  }

  // How long a STOP along the path takes from the published state: the chart Stepper's speed
  // ramp to rest, at least speed_ramp_time and 1.5 x 1.25 |v_j| / A_j in every chart axis (its
  // replan of the speed scale, stepper.hpp; A_j its acceleration bounds, which are the
  // primitive's own peaks where those are below the shaping share of the limits, and the
  // angular axes' rates |r_dot| >= |omega|), plus a period, then the supervisor's brake time.
  double path_stop_time() const noexcept {
    if (supervisor.at_rest()) return 0.0;
    const Eigen::VectorXd& bound = stepper().chart_stepper().acceleration_bound();
    const Eigen::VectorXd& rate = stepper().chart_setpoint().velocity;
    double ramp = options.executive.stepper.speed_ramp_time;
    for (Eigen::Index j = 0; j < bound.size() && j < rate.size(); ++j) {
      if (bound[j] > 0.0) ramp = std::max(ramp, 1.875 * std::abs(rate[j]) / bound[j]);
    }
    // A stop in progress keeps the ramp it began with: what is left of its budget.
    return std::max(ramp + dt + supervisor.stop_time(), stop_watch.remaining());
  }

  void drain_commands() noexcept {
    if (reader.take_brake() && !supervisor.at_rest()) supervisor.trip(SupervisorFault::kBrakeRequested);
    const MotionState first = setpoint.state;
    CommandKind kind = CommandKind::kStop;
    if (reader.take_halt(kind)) halt(kind);
    Command command;
    while (reader.next_halt(command)) report(command, Rejection::kNone, first);
    bool late = false;
    for (int n = 0; n < options.executive.max_commands_per_tick && reader.next(command, late); ++n) {
      const MotionState before = setpoint.state;
      const Rejection rejection = late ? Rejection::kSuperseded : apply(command);
      if (late) bump(superseded);
      if (rejection == Rejection::kNone) {
        accepted_sequence = command.sequence;
        last_sequence.store(command.sequence, std::memory_order_relaxed);
        // A start or a resume the operator gave clears what the executive had latched.
        if (command.kind == CommandKind::kStart || command.kind == CommandKind::kResume) latched = HoldReason::kNone;
        if (command.kind == CommandKind::kStart) {
          stop_watch.cancel();
          supervisor.release();
          cap = std::numeric_limits<double>::infinity();
        }
      }
      report(command, rejection, before);
    }
  }

  // The norms of the setpoint as two DOFs of speed_cap (limits.hpp): along a fixed path
  // a = k^2 a_1 + (k'/k) v holds for the vectors, so the path part |a - (k'/k) v| is passed as
  // |a - (k'/k) v| + (k'/k) |v|, which speed_cap turns back into it.
  void update_cap() noexcept {
    const double k = setpoint.speed_scale;
    const double ratio = k > 0.0 ? setpoint.speed_scale_rate / k : 0.0;
    cap_input.speed_scale = k;
    cap_input.speed_scale_rate = setpoint.speed_scale_rate;
    const double linear_speed = setpoint.linear_velocity.norm();
    const double angular_speed = setpoint.angular_velocity.norm();
    cap_input.velocity[0] = linear_speed;
    cap_input.velocity[1] = angular_speed;
    cap_input.acceleration[0] =
        (setpoint.linear_acceleration - ratio * setpoint.linear_velocity).norm() + ratio * linear_speed;
    cap_input.acceleration[1] =
        (setpoint.angular_acceleration - ratio * setpoint.angular_velocity).norm() + ratio * angular_speed;
    const MotionState now = stepper().state();
    cap = now == MotionState::kIdle || now == MotionState::kFinished || now == MotionState::kPaused
              ? std::numeric_limits<double>::infinity()
              : speed_cap(cap_limits, cap_input, dt, cap);
    stepper().set_speed_cap(cap);
  }

  // The supervisor's components: 0-2 position, linear velocity and acceleration; 3-5 the
  // angular ones (no position).
  using Components = std::array<double, 6>;
  void unpack(const Components& p, const Components& v, const Components& a) noexcept {
    for (int i = 0; i < 3; ++i) {
      const std::size_t k = static_cast<std::size_t>(i);
      setpoint.position[i] = p[k];
      setpoint.linear_velocity[i] = v[k];
      setpoint.angular_velocity[i] = v[k + 3];
      setpoint.linear_acceleration[i] = a[k];
      setpoint.angular_acceleration[i] = a[k + 3];
    }
  }

  // The last stage of the tick: the supervisor admits the setpoint or brakes from the
  // published state; the orientation follows the admitted angular velocity.
  void supervise_output() noexcept {
    const bool was_braking = braking();
    const double angle = angle_between(published.orientation, setpoint.orientation);
    const double most = limits.angular_velocity * dt;
    if (angle > most * (1.0 + 1e-9)) {  // bounded as the linear part is (counted)
      setpoint.orientation = published.orientation.slerp(most / angle, setpoint.orientation).normalized();
      bump(limit_interventions);
    }
    Components p{}, v{}, a{};
    for (int i = 0; i < 3; ++i) {
      const std::size_t k = static_cast<std::size_t>(i);
      p[k] = setpoint.position[i];
      v[k] = setpoint.linear_velocity[i];
      v[k + 3] = setpoint.angular_velocity[i];
      a[k] = setpoint.linear_acceleration[i];
      a[k + 3] = setpoint.angular_acceleration[i];
    }
    if (!setpoint.orientation.coeffs().allFinite() || !std::isfinite(setpoint.phase) ||
        !std::isfinite(setpoint.arc_length) || !std::isfinite(setpoint.speed_scale)) {
      supervisor.trip(SupervisorFault::kNonFinite);
    }
    const SupervisorFault fault = supervisor.admit(p.data(), v.data(), a.data());
    if (supervisor.bounded()) {
      bump(limit_interventions);
      unpack(p, v, a);
    }
    if (fault == SupervisorFault::kNone) return;
    const bool tripped = supervisor.faults() != faults_seen;
    if (tripped) {
      faults_seen = supervisor.faults();
      hold_pending = true;
      if (latched == HoldReason::kNone) latch(HoldReason::kSupervisor, static_cast<double>(fault), 0.0);
    }
    if (tripped || was_braking) bump(limit_interventions);
    const Eigen::Vector3d w0 = published_angular_velocity;
    unpack(p, v, a);
    // At rest the held orientation stays bit for bit (normalizing it again moves it by ulps).
    const Eigen::Vector3d turn = 0.25 * (w0 + setpoint.angular_velocity) * dt;
    setpoint.orientation = turn.isZero(0.0) ? published.orientation
                                            : (quaternion_exp(turn) * published.orientation).normalized();
    setpoint.phase = std::isfinite(setpoint.phase) ? setpoint.phase : 1.0;
    setpoint.arc_length = std::isfinite(setpoint.arc_length) ? setpoint.arc_length : 0.0;
    setpoint.arc_speed = 0.0;
    setpoint.speed_scale = 0.0;
    setpoint.speed_scale_rate = 0.0;
    setpoint.state = supervisor.braking() ? MotionState::kStopping : MotionState::kIdle;
    if (hold_pending && !supervisor.braking()) {
      hold_pending = false;
      cap = std::numeric_limits<double>::infinity();
      Pose here;
      here.position = setpoint.position;
      here.orientation = setpoint.orientation;
      stepper().hold(here);
    }
  }

  void advance() noexcept {
    watch_stop();
    if (!braking()) {
      update_cap();
      if (stepper().step(setpoint) != StepResult::kOk) {
        bump(step_failures);
        supervisor.trip(SupervisorFault::kStepFailure);
      }
    }
    supervise_output();
    if (setpoint.orientation.dot(published.orientation) < 0.0) setpoint.orientation.coeffs() *= -1.0;
    published.position = setpoint.position;
    published.orientation = setpoint.orientation;
    published_linear_velocity = setpoint.linear_velocity;
    published_angular_velocity = setpoint.angular_velocity;
  }

  void store_report() noexcept {
    for (int j = 0; j < kPoseValues; ++j) {
      report_goal[static_cast<std::size_t>(j)].store(goal_in_force[static_cast<std::size_t>(j)],
                                                     std::memory_order_relaxed);
    }
    const double end = stepper().primitive().chart_primitive().end_phase();
    report_arc_length.store(setpoint.arc_length, std::memory_order_relaxed);
    report_progress.store(std::clamp((1.0 - setpoint.phase) / (1.0 - end), 0.0, 1.0),
                          std::memory_order_relaxed);
    report_speed_scale.store(speed_scale, std::memory_order_relaxed);
    report_commander_age.store(commander.age(now_ns), std::memory_order_relaxed);
    // When the executive slows the motion itself and nothing else is latched: the speed cap
    // and its factor (as in joint mode).
    HoldReason reason = latched;
    double value = latched_value, limit = latched_limit;
    if (reason == HoldReason::kNone && cap < 0.99 * speed_scale && advancing()) {
      reason = HoldReason::kSpeedCap;
      value = cap;
      limit = speed_scale;
    }
    report_reason.store(static_cast<std::uint8_t>(reason), std::memory_order_relaxed);
    report_value.store(value, std::memory_order_relaxed);
    report_limit.store(limit, std::memory_order_relaxed);
  }
};

PoseExecutive::PoseExecutive(std::vector<PosePrimitive> primitives, const PoseExecutiveOptions& options,
                             PoseSetpointSink& sink) {
  const ExecutiveOptions& eo = options.executive;
  if (primitives.empty()) throw Error("executive: no pose primitives loaded");
  if (!(eo.rate > 0.0) || !std::isfinite(eo.rate) || eo.rate > 1e5) {
    throw Error("executive: rate must be in (0, 100000] Hz, got " + std::to_string(eo.rate));
  }
  if (eo.robot.enabled) {
    throw Error("executive: robot.state: the robot loop is not supported with pose primitives "
                "(docs/daemon.md, \"Pose mode\")");
  }
  if (eo.limits.position_min.size() != 0 || eo.limits.position_max.size() != 0 ||
      eo.limits.velocity.size() != 0 || eo.limits.acceleration.size() != 0) {
    throw Error("executive: limits: per-DOF joint limits do not apply to pose primitives; "
                "use pose_limits (linear_velocity, linear_acceleration, angular_velocity, angular_acceleration)");
  }
  if (eo.initial_position.size() != 0) {
    throw Error("executive: initial_position does not apply to pose primitives");
  }
  if (eo.max_catch_up_ticks < 1) throw Error("executive: max_catch_up_ticks must be >= 1");
  if (eo.max_commands_per_tick < 1) throw Error("executive: max_commands_per_tick must be >= 1");
  if (!(eo.shaping_velocity_fraction > 0.0 && eo.shaping_velocity_fraction <= 1.0) ||
      !(eo.shaping_acceleration_fraction > 0.0 && eo.shaping_acceleration_fraction <= 1.0)) {
    throw Error("executive: the shaping fractions must be in (0, 1]");
  }
  validate(options.limits, "executive");
  validate(eo.limits, 0, "executive");
  validate(eo.robot, "executive");  // robot.commander_timeout applies in pose mode too
  std::unordered_set<std::string> names;
  for (const PosePrimitive& p : primitives) {
    if (!names.insert(p.name()).second) throw Error("executive: two primitives are named '" + p.name() + "'");
  }
  impl_ = std::make_unique<Impl>(options, sink, inbox_);
  Impl& s = *impl_;
  s.schedule.period_ns = std::llround(1e9 / eo.rate);
  s.dt = static_cast<double>(s.schedule.period_ns) * 1e-9;
  s.options.executive.stepper.period = s.dt;

  // Peaks at speed scale 1 of each primitive (the chart stepper's per-axis peaks; their norms
  // bound |v| and |omega| >= the true peaks, since |omega| <= |r_dot|).
  PoseStepperOptions base;
  base.stepper = s.options.executive.stepper;
  double peak_v = 0.0, peak_a = 0.0, peak_w = 0.0, peak_alpha = 0.0, peak_j = 0.0, peak_omega_jerk = 0.0, rho = 0.0;
  std::vector<std::array<double, 4>> peaks;
  // The charts' rollouts: the range of positions (the workspace) and the jerk peaks.
  std::vector<MotionEnvelope> envelopes;
  for (const PosePrimitive& p : primitives) {
    try {
      envelopes.push_back(motion_envelope(p.chart_primitive()));
    } catch (const Error& error) {
      throw Error("executive: " + std::string(error.what()));
    }
    peak_j = std::max(peak_j, envelopes.back().jerk_peak.head<3>().norm());
    peak_omega_jerk = std::max(peak_omega_jerk, envelopes.back().jerk_peak.tail<3>().norm());
    const PoseStepper probe(p, base);
    const Eigen::VectorXd& v = probe.chart_stepper().peak_velocity();
    const Eigen::VectorXd& a = probe.chart_stepper().peak_acceleration();
    peaks.push_back({v.head(3).norm(), a.head(3).norm(), v.tail(3).norm(), a.tail(3).norm()});
    peak_v = std::max(peak_v, peaks.back()[0]);
    peak_a = std::max(peak_a, peaks.back()[1]);
    peak_w = std::max(peak_w, peaks.back()[2]);
    peak_alpha = std::max(peak_alpha, peaks.back()[3]);
    rho = std::max(rho, p.angular_scale() > 0.0 ? p.angular_scale() : kDefaultAngularScale);
  }
  // A pure rotation has no linear peak (and a pure translation no angular one): those derive
  // from the other through the metric's length per radian, at a tenth.
  peak_v = std::max(peak_v, 0.1 * rho * peak_w);
  peak_a = std::max(peak_a, 0.1 * rho * peak_alpha);
  peak_w = std::max(peak_w, 0.1 * peak_v / rho);
  peak_alpha = std::max(peak_alpha, 0.1 * peak_a / rho);
  peak_j = std::max(peak_j, 0.1 * rho * peak_omega_jerk);
  peak_omega_jerk = std::max(peak_omega_jerk, 0.1 * peak_j / rho);
  const double f = eo.limits.derived_factor;
  const double k = eo.limits.max_speed_scale;
  PoseLimits& l = s.limits;
  l = options.limits;
  std::vector<std::string> configured, derived;
  const auto fill = [&](double& value, double from_peaks, const char* key) {
    if (value > 0.0) {
      configured.push_back(key);
    } else {
      value = from_peaks;
      derived.push_back(key);
    }
  };
  fill(l.linear_velocity, f * k * peak_v, "linear_velocity");
  fill(l.linear_acceleration, f * k * k * peak_a, "linear_acceleration");
  fill(l.angular_velocity, f * k * peak_w, "angular_velocity");
  fill(l.angular_acceleration, f * k * k * peak_alpha, "angular_acceleration");
  fill(l.linear_jerk, f * k * k * k * peak_j, "linear_jerk");
  fill(l.angular_jerk, f * k * k * k * peak_omega_jerk, "angular_jerk");
  if (!(l.linear_velocity > 0.0 && l.linear_acceleration > 0.0 && l.angular_velocity > 0.0 &&
        l.angular_acceleration > 0.0 && l.linear_jerk > 0.0 && l.angular_jerk > 0.0)) {
    throw Error("executive: the primitives do not move: configure every pose_limits key");
  }
  const auto listed = [](const std::vector<std::string>& keys) {
    std::string text;
    for (const std::string& key : keys) text += (text.empty() ? "" : ", ") + key;
    return text;
  };
  std::ostringstream rule_text;
  rule_text << "derived: " << f << " x the primitives' peak at speed scale " << k;
  const std::string rule = rule_text.str();
  s.limits_source = derived.empty()      ? "configured"
                    : configured.empty() ? rule
                                         : "configured: " + listed(configured) + "; " + rule + ": " + listed(derived);
  s.status_limits.max_speed_scale = eo.limits.max_speed_scale;
  s.status_limits.margin = eo.limits.margin;
  s.status_limits.derived_factor = eo.limits.derived_factor;
  s.status_limits.position_source = "none (pose mode)";
  std::ostringstream norms;
  norms << "pose: |v| <= " << l.linear_velocity << " m/s, |omega| <= " << l.angular_velocity << " rad/s; "
        << s.limits_source;
  s.status_limits.velocity_source = norms.str();
  norms.str("");
  norms << "pose: |a| <= " << l.linear_acceleration << " m/s^2, |omega_dot| <= " << l.angular_acceleration
        << " rad/s^2; " << s.limits_source;
  s.status_limits.acceleration_source = norms.str();
  norms.str("");
  norms << "pose: |jerk| <= " << l.linear_jerk << " m/s^3, |omega_ddot| <= " << l.angular_jerk << " rad/s^3; "
        << s.limits_source;
  s.status_limits.jerk_source = norms.str();
  s.cap_limits.velocity = Eigen::Vector2d(l.linear_velocity, l.angular_velocity);
  s.cap_limits.acceleration = Eigen::Vector2d(l.linear_acceleration, l.angular_acceleration);
  s.cap_limits.margin = eo.limits.margin;
  s.cap_input.velocity = Eigen::Vector2d::Zero();
  s.cap_input.acceleration = Eigen::Vector2d::Zero();
  s.cap_input.position = Eigen::Vector2d::Zero();

  // Transitions (seeks, restarts, ramps, goal changes) within min(the primitive's own peaks,
  // the shaping fractions of the limits), as the joint-space Executive shapes them.
  s.steppers.reserve(primitives.size());
  for (std::size_t i = 0; i < primitives.size(); ++i) {
    PoseStepperOptions o = base;
    const auto bound = [](double own, double share) { return own > 0.0 ? std::min(own, share) : share; };
    o.linear_velocity_bound = bound(peaks[i][0], eo.shaping_velocity_fraction * l.linear_velocity);
    o.linear_acceleration_bound = bound(peaks[i][1], eo.shaping_acceleration_fraction * l.linear_acceleration);
    o.angular_velocity_bound = bound(peaks[i][2], eo.shaping_velocity_fraction * l.angular_velocity);
    o.angular_acceleration_bound = bound(peaks[i][3], eo.shaping_acceleration_fraction * l.angular_acceleration);
    s.steppers.push_back(std::make_unique<PoseStepper>(std::move(primitives[i]), o));
  }
  const Pose initial = options.initial_pose ? *options.initial_pose : s.steppers.front()->primitive().data().start;
  if (!initial.position.allFinite() || !initial.orientation.coeffs().allFinite() ||
      std::abs(initial.orientation.norm() - 1.0) > 1e-6) {
    throw Error("executive: the initial pose must be finite with a unit quaternion");
  }
  for (auto& stepper : s.steppers) {
    if (stepper->hold(initial) != CommandResult::kAccepted) {
      throw Error("executive: primitive '" + stepper->primitive().name() +
                  "' cannot hold the initial pose (its orientation chart's far pole)");
    }
  }
  s.setpoint.position = initial.position;
  s.setpoint.orientation = initial.orientation;
  s.published = initial;
  if (!l.has_workspace()) {
    // The primitives' range of positions (their charts' position part), widened on every axis
    // by (derived_factor - 1) x its largest extent: a Cartesian box, so that a motion flat in
    // one axis still has room in it; it always holds the initial position.
    Eigen::Vector3d low = initial.position, high = initial.position;
    for (const MotionEnvelope& e : envelopes) {
      low = low.cwiseMin(e.position_min.head<3>());
      high = high.cwiseMax(e.position_max.head<3>());
    }
    const double widen = (eo.limits.derived_factor - 1.0) * std::max((high - low).maxCoeff(), 1e-3);
    for (std::size_t i = 0; i < 3; ++i) {
      l.workspace_min[i] = low[static_cast<Eigen::Index>(i)] - widen;
      l.workspace_max[i] = high[static_cast<Eigen::Index>(i)] + widen;
    }
    std::ostringstream box;
    box << "derived: the primitives' range widened by " << eo.limits.derived_factor - 1.0
        << " x its largest extent on every side";
    s.workspace_source = box.str();
  } else {
    s.workspace_source = "configured";
  }
  s.supervisor.set_period(s.dt);
  s.supervisor.add_group(3, l.linear_velocity, l.linear_acceleration, l.linear_jerk, true);
  s.supervisor.add_group(3, l.angular_velocity, l.angular_acceleration, l.angular_jerk, false);
  for (int i = 0; i < 3 && l.has_workspace(); ++i) {
    const double low = l.workspace_min[static_cast<std::size_t>(i)];
    const double high = l.workspace_max[static_cast<std::size_t>(i)];
    if (!(initial.position[i] >= low && initial.position[i] <= high)) {
      std::ostringstream message;
      message << "executive: the initial position [" << i << "] = " << initial.position[i]
              << " is outside the workspace [" << low << ", " << high << "] (pose_limits.workspace_min/max, "
              << s.workspace_source << ")";
      throw Error(message.str());
    }
    s.supervisor.set_position_limits(i, low, high);
  }
  const std::array<double, 6> rest_at{initial.position.x(), initial.position.y(), initial.position.z(), 0.0, 0.0, 0.0};
  s.supervisor.reset(rest_at.data());
  s.store_goal(initial);
}

PoseExecutive::~PoseExecutive() = default;

const PoseLimits& PoseExecutive::pose_limits() const noexcept { return impl_->limits; }
const std::string& PoseExecutive::pose_limits_source() const noexcept { return impl_->limits_source; }
const PosePrimitive& PoseExecutive::primitive(int index) const {
  return impl_->steppers.at(static_cast<std::size_t>(index))->primitive();
}
const Limits& PoseExecutive::limits() const noexcept { return impl_->status_limits; }
int PoseExecutive::primitive_count() const noexcept { return static_cast<int>(impl_->steppers.size()); }
int PoseExecutive::find_primitive(std::string_view name) const noexcept {
  for (std::size_t i = 0; i < impl_->steppers.size(); ++i) {
    if (impl_->steppers[i]->primitive().name() == name) return static_cast<int>(i);
  }
  return -1;
}
const std::string& PoseExecutive::primitive_name(int index) const { return primitive(index).name(); }
ExecutiveBase::Summary PoseExecutive::summary(int index) const {
  const PosePrimitive& p = primitive(index);
  const PosePrimitiveData& d = p.data();
  return {p.kind() == Kind::kAlDmp ? p.length() : (d.goal.position - d.start.position).norm(), p.duration()};
}
std::int64_t PoseExecutive::period_ns() const noexcept { return impl_->schedule.period_ns; }
const ExecutiveOptions& PoseExecutive::options() const noexcept { return impl_->options.executive; }
int PoseExecutive::install(Primitive primitive) {
  throw Error("executive: generalized primitive '" + primitive.name() +
              "': a library is not supported with pose primitives");
}
ExecutiveBase::OutcomeQueue& PoseExecutive::outcomes() noexcept { return impl_->outcomes; }

void PoseExecutive::begin(std::int64_t origin_ns, std::int64_t origin_utime) noexcept {
  impl_->commander.note(origin_ns);
  impl_->now_ns = origin_ns;
  impl_->schedule.begin(origin_ns, origin_utime);
}
void PoseExecutive::note_command(std::int64_t now_ns) noexcept { impl_->commander.note(now_ns); }
std::int64_t PoseExecutive::first_deadline() const noexcept { return impl_->schedule.next_deadline; }

std::int64_t PoseExecutive::tick(std::int64_t now) noexcept {
  Impl& s = *impl_;
  TickSchedule::Due when;
  if (!s.schedule.due(now, s.options.executive.max_catch_up_ticks, when)) {
    return s.schedule.deadline_of(s.schedule.last_tick + 1);  // early: nothing to do
  }
  if (when.missed > 0) {
    bump(s.deadline_misses);
    bump(s.skipped_ticks, when.missed);
  }
  s.now_ns = now;
  s.watch_commander();
  s.drain_commands();
  for (std::int64_t k = 0; k < when.steps; ++k) s.advance();
  s.schedule.last_tick = when.tick;
  s.store_report();
  SetpointInfo info;
  info.tick = when.tick;
  info.utime = s.schedule.utime_of(when.tick);
  info.primitive = s.active;
  info.sequence = s.accepted_sequence;
  s.sink.publish(s.setpoint, info);
  bump(s.ticks);
  s.published_tick.store(when.tick, std::memory_order_relaxed);
  s.state.store(static_cast<std::uint8_t>(s.setpoint.state), std::memory_order_relaxed);
  s.active_primitive.store(s.active, std::memory_order_relaxed);
  s.published_cap.store(s.cap, std::memory_order_relaxed);
  s.published_at_rest.store(s.supervisor.at_rest(), std::memory_order_relaxed);
  s.stop_time.store(s.path_stop_time(), std::memory_order_relaxed);
  s.brake_time.store(s.supervisor.stop_time(), std::memory_order_relaxed);
  s.supervisor_fault.store(static_cast<std::uint8_t>(s.supervisor.fault()), std::memory_order_relaxed);
  s.supervisor_faults.store(s.supervisor.faults(), std::memory_order_relaxed);
  return s.schedule.done(when.tick);
}

void PoseExecutive::record_timing(std::int64_t latency_ns, std::int64_t compute_ns, std::int64_t end,
                                  std::int64_t next_deadline) noexcept {
  Impl& s = *impl_;
  s.latency_window.record(latency_ns);
  s.compute_window.record(compute_ns);
  s.latency_histogram.record(latency_ns);
  s.compute_histogram.record(compute_ns);
  if (end > next_deadline) bump(s.deadline_misses);
}

ExecutiveCounters PoseExecutive::counters() const noexcept {
  const Impl& s = *impl_;
  ExecutiveCounters c;
  c.ticks = s.ticks.load(std::memory_order_relaxed);
  c.last_tick = s.published_tick.load(std::memory_order_relaxed);
  c.deadline_misses = s.deadline_misses.load(std::memory_order_relaxed);
  c.skipped_ticks = s.skipped_ticks.load(std::memory_order_relaxed);
  c.lost_outcomes = s.lost_outcomes.load(std::memory_order_relaxed);
  c.step_failures = s.step_failures.load(std::memory_order_relaxed);
  c.limit_interventions = s.limit_interventions.load(std::memory_order_relaxed);
  c.last_sequence = s.last_sequence.load(std::memory_order_relaxed);
  c.state = static_cast<MotionState>(s.state.load(std::memory_order_relaxed));
  c.primitive = s.active_primitive.load(std::memory_order_relaxed);
  c.speed_cap = s.published_cap.load(std::memory_order_relaxed);
  c.at_rest = s.published_at_rest.load(std::memory_order_relaxed);
  c.stop_time = s.stop_time.load(std::memory_order_relaxed);
  c.brake_time = s.brake_time.load(std::memory_order_relaxed);
  c.supervisor_fault = s.supervisor_fault.load(std::memory_order_relaxed);
  c.supervisor_faults = s.supervisor_faults.load(std::memory_order_relaxed);
  c.superseded = s.superseded.load(std::memory_order_relaxed);
  return c;
}

RobotLoopReport PoseExecutive::robot_report() const noexcept {
  const Impl& s = *impl_;
  RobotLoopReport out;
  for (std::size_t i = 0; i < kPoseValues; ++i) out.goal[i] = s.report_goal[i].load(std::memory_order_relaxed);
  out.arc_length = s.report_arc_length.load(std::memory_order_relaxed);
  out.progress = s.report_progress.load(std::memory_order_relaxed);
  out.speed_scale = s.report_speed_scale.load(std::memory_order_relaxed);
  out.commander_age = s.report_commander_age.load(std::memory_order_relaxed);
  out.reason = static_cast<HoldReason>(s.report_reason.load(std::memory_order_relaxed));
  out.reason_value = s.report_value.load(std::memory_order_relaxed);
  out.reason_limit = s.report_limit.load(std::memory_order_relaxed);
  return out;
}

const TimingWindow& PoseExecutive::compute_window() const noexcept { return impl_->compute_window; }
const TimingWindow& PoseExecutive::latency_window() const noexcept { return impl_->latency_window; }
const TimingHistogram& PoseExecutive::compute_histogram() const noexcept { return impl_->compute_histogram; }
const TimingHistogram& PoseExecutive::latency_histogram() const noexcept { return impl_->latency_histogram; }

}  // namespace aldmp
