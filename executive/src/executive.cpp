#include "aldmp/executive/executive.hpp"

#include <array>
#include <cmath>
#include <limits>
#include <sstream>
#include <string>
#include <unordered_set>

#include "aldmp/error.hpp"
#include "aldmp/envelope.hpp"
#include "aldmp/executive/commander_watchdog.hpp"
#include "aldmp/executive/stop_watch.hpp"
#include "aldmp/executive/supervisor.hpp"

namespace aldmp {

const char* to_string(CommandKind kind) noexcept {
  switch (kind) {
    case CommandKind::kStart: return "start";
    case CommandKind::kSetGoal: return "goal";
    case CommandKind::kPause: return "pause";
    case CommandKind::kResume: return "resume";
    case CommandKind::kStop: return "stop";
    case CommandKind::kSpeed: return "speed";
    case CommandKind::kSeekPhase: return "seek phase";
    case CommandKind::kSeekArcLength: return "seek arc length";
  }
  return "unknown";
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
  }
  return "unknown";
}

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
  finite("tracking.slow_from", o.slow_from, 0.0, 1e6);
  finite("tracking.stop_beyond", o.stop_beyond, 0.0, 1e6);
  if (!(o.halt_at > o.slow_from)) fail("tracking.halt_at", o.halt_at, "must be above tracking.slow_from");
  if (!(o.pause_beyond >= o.halt_at)) {
    fail("tracking.pause_beyond", o.pause_beyond, "must be at least tracking.halt_at");
  }
  if (!(o.stop_beyond >= o.pause_beyond)) {
    fail("tracking.stop_beyond", o.stop_beyond, "must be at least tracking.pause_beyond");
  }
}

namespace {

Rejection rejection_of(CommandResult result) noexcept {
  switch (result) {
    case CommandResult::kAccepted: return Rejection::kNone;
    case CommandResult::kNonFinite: return Rejection::kNonFinite;
    case CommandResult::kOutOfRange: return Rejection::kOutOfRange;
    case CommandResult::kNotApplicable: return Rejection::kNotApplicable;
  }
  return Rejection::kNotApplicable;
}

// Single-writer counter: the tick thread stores, others load.
void bump(std::atomic<std::int64_t>& counter, std::int64_t by = 1) noexcept {
  counter.store(counter.load(std::memory_order_relaxed) + by, std::memory_order_relaxed);
}

// The shortest speed ramp with the robot in the loop [s] (phase stopping reacts within it).
constexpr double kRobotLoopRampTime = 0.05;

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

// The setpoint state of an approach move (lcmt_setpoint.APPROACHING).
constexpr MotionState kApproaching = MotionState::kApproaching;

// Cubic ramp of a time scale from (k0, slope0) to (k1, 0): C1, like the stepper's speed ramps.
struct ScaleRamp {
  double t0 = 0.0, duration = 0.0, k0 = 1.0, slope0 = 0.0, k1 = 1.0;
  void at(double t, double& k, double& slope) const noexcept {
    if (duration <= 0.0 || t >= t0 + duration) {
      k = k1;
      slope = 0.0;
      return;
    }
    const double u = std::max(0.0, (t - t0) / duration);
    k = (2 * u * u * u - 3 * u * u + 1) * k0 + (u * u * u - 2 * u * u + u) * duration * slope0 +
        (3 * u * u - 2 * u * u * u) * k1;
    slope = (6 * u * u - 6 * u) * (k0 - k1) / duration + (3 * u * u - 4 * u + 1) * slope0;
    if (k < 0.0) {
      k = 0.0;
      slope = 0.0;
    }
  }
};

// A straight, minimum-jerk move from rest to rest (the approach to an explicit start position)
// whose progress runs at a time scale k that pause, resume and stop ramp like a path's speed.
struct Approach {
  bool active = false;
  bool stopping = false;   // ends where it is once k reaches 0
  bool paused = false;
  double duration = 0.0;   // at k = 1 [s]
  double u = 0.0;          // progress 0 .. 1
  double time = 0.0;       // [s] since the approach began
  double k = 1.0;          // time scale at `time`
  ScaleRamp ramp;
  Command start;           // the start to make at the end (has_start: its position)
  std::array<double, kMaxCommandDofs> from{};

  static double sigma(double u, double& d1, double& d2) noexcept {
    const double u2 = u * u;
    const double u3 = u2 * u;
    d1 = 30 * u2 - 60 * u3 + 30 * u3 * u;
    d2 = 60 * u - 180 * u2 + 120 * u3;
    return 10 * u3 - 15 * u3 * u + 6 * u3 * u2;
  }
  // Time of a minimum-jerk move over `distance` with peak velocity 1.875 d / T <= v and peak
  // acceleration 5.774 d / T^2 <= a.
  static double duration_for(double distance, double v, double a) noexcept {
    return std::max(1.875 * distance / v, std::sqrt(5.7736 * distance / a));
  }
};

// Moves the goal toward its target per DOF with bounded velocity and acceleration (a
// time-optimal double integrator with a braking curve), so that a far goal does not become an
// acceleration step through the attractor.
struct GoalShaper {
  bool active = false;
  std::array<double, kMaxCommandDofs> goal{}, rate{}, target{};
  // Returns true while moving.
  bool advance(int dofs, const double* vmax, const double* amax, double dt) noexcept {
    bool moving = false;
    for (int j = 0; j < dofs; ++j) {
      const std::size_t i = static_cast<std::size_t>(j);
      const double error = target[i] - goal[i];
      const double a = amax[j];
      if (std::abs(error) <= 0.5 * a * dt * dt && std::abs(rate[i]) <= a * dt) {
        goal[i] = target[i];
        rate[i] = 0.0;
        continue;
      }
      moving = true;
      const double brake = std::sqrt(2.0 * a * std::max(0.0, std::abs(error) - 0.5 * a * dt * dt));
      const double wanted = std::copysign(std::min(vmax[j], brake), error);
      const double change = std::clamp(wanted - rate[i], -a * dt, a * dt);
      const double next = rate[i] + change;
      goal[i] += 0.5 * (rate[i] + next) * dt;
      rate[i] = next;
    }
    return moving;
  }
};

}  // namespace

struct Executive::Impl {
  ExecutiveOptions options;
  SetpointSink& sink;
  std::vector<std::unique_ptr<Stepper>> steppers;
  // Installed primitives (generalized on the command thread). A slot is written by the command
  // thread only while not busy; busy is set (release) before its start is queued and cleared by
  // the tick (release) when the slot is no longer needed.
  std::array<std::unique_ptr<Stepper>, 2> slots;
  std::array<std::atomic<bool>, 2> slot_busy{};
  int dofs = 0;
  std::int64_t period_ns = 0;
  double dt = 0.0;
  bool has_dynamic_limits = false;
  bool has_guard = false;  // velocity and acceleration limits for every DOF

  InboxReader reader;
  OutcomeQueue outcomes;

  // Tick-thread state.
  int active = 0;
  Setpoint setpoint;      // what the active stepper (or the approach) made this tick
  Eigen::VectorXd rest;   // zeros: the velocity of an explicit start
  double speed_scale = 1.0;  // the commanded speed scale, kept across primitives
  double cap = std::numeric_limits<double>::infinity();
  TickSchedule schedule;
  StopWatch stop_watch;  // an accepted STOP at rest in time
  std::int64_t accepted_sequence = 0;
  Approach approach;
  GoalShaper shaper;
  std::array<double, kMaxCommandDofs> goal_in_force{};  // of the active motion (shaped)
  // Bounds of the shaped transitions (fractions of the limits) and of the output guard.
  std::array<double, kMaxCommandDofs> shape_velocity{}, shape_acceleration{};
  std::array<double, kMaxCommandDofs> guard_velocity{}, guard_acceleration{};
  // The last stage of every tick (supervisor.hpp): what it published is the published state.
  Supervisor supervisor;
  std::int64_t faults_seen = 0;  // supervisor.faults() the tick has handled
  bool hold_pending = false;      // a fault whose brake has not reached rest yet
  bool braking() const noexcept { return supervisor.braking() || hold_pending; }
  double published_position(int j) const noexcept { return supervisor.position()[j]; }

  // The robot loop (options.robot): the newest measured state, its supervision, and the
  // latched reason the executive itself holds the motion back.
  LatestValue<RobotState> robot_mailbox;        // written by the LCM thread
  CommanderWatchdog commander{options.robot.commander_timeout};  // fed by the LCM thread
  RobotState robot;
  bool have_robot = false;
  bool robot_fresh = false;
  bool publishing = true;   // false until the first robot state (robot loop on)
  bool stale = false;
  std::int64_t state_timeout_ns = 0;
  std::int64_t now_ns = 0;  // this wake-up
  double tracking_error = 0.0;      // low-passed
  double phase_factor_sent = 1.0;   // in the active stepper's speed scale
  bool phase_braking = false;       // the active stepper's speed ramps are urgent (room_left)
  std::array<double, kMaxCommandDofs> urgent{};  // their bound
  HoldReason latched = HoldReason::kNone;
  double latched_value = 0.0;
  double latched_limit = 0.0;
  bool retarget_pending = false;    // after the brake of a hard tracking fault
  std::array<double, kMaxCommandDofs> retarget{};
  std::int64_t robot_states_taken = 0;
  int outliers_in_row = 0;
  int confirmed = 0;            // accepted samples in a row (up to kConfirming)
  bool rebase = false;          // after an outlier fault: the next sample is the reference
  bool recovery_declined = false;  // no automatic recovery move until a START
  double recovery_error = 0.0;  // the tracking error when the recovery move began

  // Shared with other threads.
  std::atomic<std::int64_t> ticks{0};
  std::atomic<std::int64_t> published_tick{0};
  std::atomic<std::int64_t> deadline_misses{0};
  std::atomic<std::int64_t> skipped_ticks{0};
  std::atomic<std::int64_t> lost_outcomes{0};
  std::atomic<std::int64_t> step_failures{0};
  std::atomic<std::int64_t> limit_interventions{0};
  std::atomic<std::int64_t> supervisor_faults{0}, robot_outliers{0}, superseded{0}, phase_brakes{0};
  std::atomic<std::uint8_t> supervisor_fault{0};
  std::atomic<bool> at_rest{true};
  std::atomic<double> stop_time{0.0}, brake_time{0.0};
  std::atomic<std::int64_t> last_sequence{0};
  std::atomic<std::uint8_t> state{static_cast<std::uint8_t>(MotionState::kIdle)};
  std::atomic<int> active_primitive{0};
  std::atomic<double> published_cap{std::numeric_limits<double>::infinity()};
  TimingWindow compute_window;
  TimingWindow latency_window;
  TimingHistogram compute_histogram;
  TimingHistogram latency_histogram;
  struct Report {
    std::atomic<bool> waiting{false}, fresh{false};
    std::atomic<std::int64_t> received{0};
    std::atomic<double> age{-1.0}, error{0.0}, factor{1.0}, commander_age{-1.0};
    std::atomic<std::uint8_t> reason{0};
    std::atomic<double> value{0.0}, limit{0.0}, arc_length{0.0}, progress{0.0}, speed_scale{1.0};
    std::array<std::atomic<double>, kMaxCommandDofs> measured{}, goal{};
  } report_out;

  Impl(const ExecutiveOptions& o, SetpointSink& s, CommandInbox& in)
      : options(o), sink(s), reader(in), compute_window(o.timing_window), latency_window(o.timing_window) {}

  // A Stepper whose transitions (seeks, restarts, speed ramps, the settle switch) are shaped
  // within min(its primitive's own peaks, the shaping fractions of the limits): with limits far
  // above the motion (derived ones included) an unmodified motion is the primitive's rollout bit
  // for bit, and tight configured limits tighten the transitions. Allocates.
  std::unique_ptr<Stepper> make_stepper(Primitive primitive) const {
    auto stepper = std::make_unique<Stepper>(primitive, options.stepper);
    if (!has_guard) return stepper;
    StepperOptions o = options.stepper;
    o.velocity_bound = stepper->peak_velocity().cwiseMin(options.shaping_velocity_fraction * options.limits.velocity);
    o.acceleration_bound =
        stepper->peak_acceleration().cwiseMin(options.shaping_acceleration_fraction * options.limits.acceleration);
    if (options.robot.enabled) {
      // Phase stopping has to slow the path as fast as the limits allow (a held robot sees the
      // setpoints run ahead while the speed ramps down): speed ramps use the shaping share of
      // the limits, not the primitive's own peaks, and no longer floor.
      o.acceleration_bound = options.shaping_acceleration_fraction * options.limits.acceleration;
      o.speed_ramp_time = std::min(o.speed_ramp_time, kRobotLoopRampTime);
    }
    if (o.velocity_bound != stepper->velocity_bound() || o.acceleration_bound != stepper->acceleration_bound() ||
        o.speed_ramp_time != options.stepper.speed_ramp_time) {
      stepper = std::make_unique<Stepper>(std::move(primitive), o);
    }
    // The Stepper plans its speed ramps ahead along the primitive's own profile
    // (Stepper::set_planning_limits): within the margin of the velocity limits, and of the
    // acceleration limits less the share the shaped transitions (speed ramps) may add on top.
    // The reactive cap (speed_cap()) covers what the profile does not know (goal changes).
    // With the robot in the loop the speed is also planned within held_robot_speed().
    const double reserve = options.limits.margin - options.shaping_acceleration_fraction;
    if (reserve > 0.0) {
      Eigen::VectorXd velocity = options.limits.margin * options.limits.velocity;
      if (options.robot.enabled) velocity = velocity.cwiseMin(held_robot_speed());
      stepper->set_planning_limits(velocity, reserve * options.limits.acceleration);
    }
    return stepper;
  }

  // The speed per DOF from which a stop of the phase at the acceleration limits (room_left())
  // still ends within (1 - kRoomMargin) stop_beyond of a robot that lags by halt_at (phase
  // stopping holds a following robot below it) and is then held:
  // halt_at + kReactionTicks dt v + (kRampTimePerSpeed / 2) v^2 / (margin a_max) <= room.
  // The Stepper plans the speed ahead within it (C1 ramps before the motion gets there), so
  // that a robot that merely lags is not stopped at the limits. Inf where there is no room.
  Eigen::VectorXd held_robot_speed() const {
    const RobotLoopOptions& o = options.robot;
    Eigen::VectorXd speed = Eigen::VectorXd::Constant(options.limits.acceleration.size(),
                                                      std::numeric_limits<double>::infinity());
    const double room = (1.0 - kRoomMargin) * o.stop_beyond - o.halt_at;
    if (!(room > 0.0)) return speed;
    const double b = kReactionTicks * options.stepper.period;
    for (Eigen::Index j = 0; j < speed.size(); ++j) {
      const double c = 0.5 * kRampTimePerSpeed / (options.limits.margin * options.limits.acceleration[j]);
      speed[j] = (std::sqrt(b * b + 4.0 * c * room) - b) / (2.0 * c);
    }
    return speed;
  }

  Stepper& at(int index) noexcept {
    const int loaded = static_cast<int>(steppers.size());
    return index < loaded ? *steppers[static_cast<std::size_t>(index)]
                          : *slots[static_cast<std::size_t>(index - loaded)];
  }
  Stepper& stepper() noexcept { return at(active); }
  const Stepper& stepper() const noexcept { return const_cast<Impl*>(this)->at(active); }
  void release_slot(int index) noexcept {
    const int slot = index - static_cast<int>(steppers.size());
    if (slot >= 0) slot_busy[static_cast<std::size_t>(slot)].store(false, std::memory_order_release);
  }

  MotionState current_state() const noexcept {
    if (approach.active) {
      if (approach.stopping) return MotionState::kStopping;  // decelerating along the approach
      return approach.paused && approach.k <= 0.0 ? MotionState::kPaused : kApproaching;
    }
    return setpoint.state;
  }

  void report(const Command& command, Rejection rejection, MotionState before) noexcept {
    if (!outcomes.try_push(outcome_of(command, rejection, before, active, schedule.last_tick))) bump(lost_outcomes);
  }

  // Starts `command` at once: from the current setpoint (position and velocity), or at rest
  // from its start position, which must then be where the setpoint is.
  //
  // With limits in force the primitive starts translated to where the robot is, towards its
  // own goal translated alike, and the goal is then shaped to the one wanted. Both kinds are
  // translation invariant (the forcing term does not depend on y), so the translated start
  // has no attractor jump; started as it is from elsewhere, the spring of Eqs. (1)/(35) would
  // pull towards the demonstrated path with about alpha_z beta_z |y - y0| (sdot / L)^2, e.g.
  // 78 /s^2 for a 1 s standard DMP half a unit away.
  Rejection start_now(const Command& command) noexcept {
    Stepper& current = stepper();
    Stepper& next = at(command.primitive);
    if (&next != &current) {
      next.set_speed_scale(speed_scale * phase_factor_sent);
      next.set_speed_cap(cap);
    }
    const double* position =
        command.has_start ? command.start_position.data() : setpoint.position.data();
    const double* velocity = command.has_start ? rest.data() : setpoint.velocity.data();
    const double* acceleration = command.has_start ? rest.data() : setpoint.acceleration.data();
    const PrimitiveData& data = next.primitive().data();
    std::array<double, kMaxCommandDofs> wanted{};
    std::array<double, kMaxCommandDofs> translated{};
    bool shaped = false;
    for (int j = 0; j < dofs; ++j) {
      const std::size_t i = static_cast<std::size_t>(j);
      wanted[i] = command.has_goal ? command.goal[i] : data.goal[j];
      translated[i] = has_guard ? data.goal[j] + (position[j] - data.start[j]) : wanted[i];
      shaped = shaped || translated[i] != wanted[i];
    }
    const Rejection rejection =
        rejection_of(next.start(position, velocity, translated.data(), acceleration));
    if (rejection != Rejection::kNone) {
      if (command.primitive != active) release_slot(command.primitive);
      return rejection;
    }
    if (command.primitive != active) release_slot(active);
    active = command.primitive;
    phase_braking = false;  // start() ends urgent ramps
    goal_in_force = translated;
    shaper.active = shaped;
    if (shaped) {
      shaper.goal = translated;
      shaper.rate.fill(0.0);
      shaper.target = wanted;
    }
    return rejection;
  }

  Rejection start(const Command& command) noexcept {
    const MotionState now = current_state();
    if (command.has_start && now != MotionState::kIdle && now != MotionState::kFinished) {
      if (command.primitive != active) release_slot(command.primitive);
      return Rejection::kStartWhileMoving;
    }
    if (approach.active) {  // a start from the current setpoint ends the approach, continuously
      approach.active = false;
      const int pending = approach.start.primitive;
      if (pending != command.primitive && pending != active) release_slot(pending);
      const Rejection rejection = start_now(command);
      if (rejection != Rejection::kNone) supervisor.trip(SupervisorFault::kStepFailure);  // moving: brake
      return rejection;
    }
    if (!command.has_start) return start_now(command);
    // An explicit start position away from the setpoint: move there first (rest to rest,
    // within the shaping fractions of the limits), then start.
    const double duration = approach_duration(command.start_position.data());
    if (duration <= 0.0 || !has_guard) return start_now(command);
    begin_approach(command, duration);
    return Rejection::kNone;  // an installed primitive's slot stays busy until the start
  }

  // Rest-to-rest minimum-jerk move from the setpoint to command.start_position over
  // `duration` (at time scale 1); then the start of command.primitive, or (-1) a hold there.
  void begin_approach(const Command& command, double duration) noexcept {
    approach = Approach{};
    approach.active = true;
    approach.duration = std::max(duration, 10.0 * dt);
    approach.start = command;
    for (int j = 0; j < dofs; ++j) approach.from[static_cast<std::size_t>(j)] = setpoint.position[j];
  }

  // The shortest approach within the shaping limits from the setpoint to `target`.
  double approach_duration(const double* target) const noexcept {
    double duration = 0.0;
    for (int j = 0; j < dofs; ++j) {
      const std::size_t i = static_cast<std::size_t>(j);
      const double distance = std::abs(target[j] - setpoint.position[j]);
      if (distance <= 1e-12 * (1.0 + std::abs(setpoint.position[j]))) continue;
      duration = std::max(duration, Approach::duration_for(distance, shape_velocity[i], shape_acceleration[i]));
    }
    return duration;
  }

  Rejection apply_to_approach(const Command& command) noexcept {
    double k = 0.0;
    double slope = 0.0;
    approach.ramp.at(approach.time, k, slope);
    // A ramp of the time scale by dk adds up to v_peak 1.5 dk / duration to the acceleration
    // (v_peak = 1.875 |span| / T, the cubic's steepest slope): at least speed_ramp_time, longer
    // where that would exceed the shaping acceleration.
    double ramp = options.stepper.speed_ramp_time;
    for (int j = 0; j < dofs; ++j) {
      const std::size_t i = static_cast<std::size_t>(j);
      const double peak = 1.875 * std::abs(approach.start.start_position[i] - approach.from[i]) / approach.duration;
      ramp = std::max(ramp, 1.5 * std::max(k, 1.0) * peak / shape_acceleration[i]);
    }
    switch (command.kind) {
      case CommandKind::kStart: return start(command);
      case CommandKind::kSetGoal:  // the goal of the start that follows
        if (command.primitive >= 0 && command.primitive != approach.start.primitive) {
          return Rejection::kWrongPrimitive;
        }
        approach.start.goal = command.goal;
        approach.start.has_goal = true;
        return Rejection::kNone;
      case CommandKind::kPause:
        if (approach.stopping || approach.paused) return Rejection::kNone;
        approach.paused = true;
        approach.ramp = ScaleRamp{approach.time, ramp, k, slope, 0.0};
        return Rejection::kNone;
      case CommandKind::kResume:
        if (!approach.paused || approach.stopping) return Rejection::kNotApplicable;
        approach.paused = false;
        approach.ramp = ScaleRamp{approach.time, ramp, k, slope, 1.0};
        return Rejection::kNone;
      case CommandKind::kStop:
        if (approach.stopping) return Rejection::kNone;
        approach.stopping = true;
        approach.paused = false;
        approach.ramp = ScaleRamp{approach.time, ramp, k, slope, 0.0};
        return Rejection::kNone;
      case CommandKind::kSpeed:  // for the primitive; the approach keeps its own timing
        if (!(command.value >= 0.0) || !std::isfinite(command.value)) return Rejection::kOutOfRange;
        speed_scale = command.value;
        if (approach.start.primitive >= 0) {
          at(approach.start.primitive).set_speed_scale(command.value * phase_factor_sent);
        }
        return Rejection::kNone;
      case CommandKind::kSeekPhase:
      case CommandKind::kSeekArcLength: return Rejection::kDuringApproach;
    }
    return Rejection::kUnknownAction;
  }

  Rejection set_goal(const Command& command) noexcept {
    if (command.primitive >= 0 && command.primitive != active) return Rejection::kWrongPrimitive;
    const MotionState now = stepper().state();
    // After a STOP nothing moves until a START: a goal while stopping would move the stopped
    // motion's attractor (the Stepper takes it, in time, at any speed scale).
    if (now == MotionState::kIdle || now == MotionState::kStopping) return Rejection::kNotApplicable;
    if (!has_guard) return rejection_of(stepper().set_goal(command.goal.data()));
    if (!shaper.active) {  // shaping starts from the goal in force, at rest
      shaper.goal = goal_in_force;
      shaper.rate.fill(0.0);
    }
    shaper.target = command.goal;
    shaper.active = true;
    return Rejection::kNone;
  }

  Rejection apply(const Command& command) noexcept {
    const bool stopping = command.kind == CommandKind::kStop || command.kind == CommandKind::kPause;
    const bool recovering = braking() || (approach.active && approach.start.primitive < 0);
    if (recovering) {
      // After a fault: nothing but stopping until at rest. Stop and pause are done already: the
      // brake ends at rest, and the move after a tracking fault goes towards the robot (a
      // stale robot state stops it, supervise()).
      if (stopping) return Rejection::kNone;
      if (command.kind == CommandKind::kStart && command.primitive != active) {
        release_slot(command.primitive);
      }
      return latched == HoldReason::kTrackingStop ? Rejection::kFaultRecovery
                                                  : Rejection::kNotApplicable;
    }
    if (const Rejection gated = robot_gate(command); gated != Rejection::kNone) {
      if (command.kind == CommandKind::kStart && command.primitive != active) {
        release_slot(command.primitive);
      }
      return gated;
    }
    if (approach.active) return apply_to_approach(command);
    Stepper& current = stepper();
    switch (command.kind) {
      case CommandKind::kStart: return start(command);
      case CommandKind::kSetGoal: return set_goal(command);
      case CommandKind::kPause: {
        // Idle or already stopping: nothing to pause, and nothing moves on: done.
        const Rejection r = rejection_of(current.pause());
        const MotionState now = current.state();
        return r == Rejection::kNotApplicable &&
                       (now == MotionState::kIdle || now == MotionState::kStopping)
                   ? Rejection::kNone
                   : r;
      }
      case CommandKind::kResume: return rejection_of(current.resume());
      case CommandKind::kStop: {
        const Rejection r = rejection_of(current.stop());
        // A stop always works: at rest, or already stopping, it is done.
        return r == Rejection::kNotApplicable ? Rejection::kNone : r;
      }
      case CommandKind::kSpeed: {
        const Rejection rejection =
            rejection_of(current.set_speed_scale(command.value * phase_factor_sent));
        if (rejection == Rejection::kNone) speed_scale = command.value;
        return rejection;
      }
      case CommandKind::kSeekPhase: return rejection_of(current.seek_phase(command.value));
      case CommandKind::kSeekArcLength:
        return rejection_of(current.seek_arc_length(command.value));
    }
    return Rejection::kUnknownAction;
  }

  // STOP or PAUSE, in every state: never refused, and nothing queued before it undoes it. A
  // recovery move is stopped (a pause of it too); a brake ends at rest with no move after it.
  void halt(CommandKind kind) noexcept {
    if (!publishing) return;
    retarget_pending = false;
    if (kind == CommandKind::kStop) shaper.active = false;
    if (braking()) return;
    if (approach.active) {
      Command command;
      command.kind = approach.start.primitive < 0 ? CommandKind::kStop : kind;
      apply_to_approach(command);
      return;
    }
    if (kind == CommandKind::kStop && !stop_watch.watching() && !supervisor.at_rest()) {
      stop_watch.start(path_stop_time() + stepper().options().speed_ramp_time);
    }
    halt_along_path(stepper(), kind);
  }

  // Before each period: brakes a STOP along the path that would not be at rest in time
  // (stop_watch.hpp).
  void watch_stop() noexcept {
    if (braking() || approach.active) {
      stop_watch.cancel();
      return;
    }
    const bool rested = supervisor.at_rest() && stepper().state() == MotionState::kIdle;
    if (stop_watch.overrun(dt, supervisor.stop_time(), rested)) supervisor.trip(SupervisorFault::kStopOverrun);
  }

  // How long a STOP along the path takes from the published state: the speed ramp to rest,
  // at least speed_ramp_time and longer where 1.5 |v_j| / T would exceed the acceleration
  // bound A_j of the ramps (stepper.hpp), then the supervisor's brake time as a margin; while
  // a STOP is under way, at least what is left of its budget.
  double path_stop_time() const noexcept {
    if (supervisor.at_rest()) return 0.0;
    const Stepper& s = stepper();
    double ramp = s.options().speed_ramp_time;
    for (int j = 0; j < dofs; ++j) {
      const double bound = std::min(s.acceleration_bound()[j], has_guard ? shape_acceleration[static_cast<std::size_t>(j)]
                                                                         : s.acceleration_bound()[j]);
      if (bound > 0.0) ramp = std::max(ramp, 1.5 * std::abs(supervisor.velocity()[j]) / bound);
    }
    // A stop in progress keeps the ramp it began with: what is left of its budget.
    return std::max(ramp + supervisor.stop_time(), stop_watch.remaining());
  }

  // The halts latched since the last tick, before any queued command; then their outcomes.
  void take_halts() noexcept {
    if (reader.take_brake() && publishing && !supervisor.at_rest()) {
      latch(HoldReason::kSupervisor, static_cast<double>(SupervisorFault::kBrakeRequested), 0.0);
      stop_for_fault(SupervisorFault::kBrakeRequested);
    }
    const MotionState before = current_state();
    CommandKind kind = CommandKind::kStop;
    if (reader.take_halt(kind)) {
      if (publishing) recovery_declined = true;  // the operator halted: no recovery move on its own
      halt(kind);
    }
    Command command;
    while (reader.next_halt(command)) report(command, Rejection::kNone, before);
  }

  void drain_commands() noexcept {
    take_halts();
    Command command;
    bool late = false;
    for (int n = 0; n < options.max_commands_per_tick && reader.next(command, late); ++n) {
      const MotionState before = current_state();
      Rejection rejection = Rejection::kNone;
      if (late) {
        rejection = Rejection::kSuperseded;
        bump(superseded);
        if (command.kind == CommandKind::kStart && command.primitive != active) release_slot(command.primitive);
      } else {
        rejection = publishing ? apply(command) : refuse_while_waiting(command);
      }
      if (rejection == Rejection::kNone) {
        accepted_sequence = command.sequence;
        last_sequence.store(command.sequence, std::memory_order_relaxed);
        // A start or a resume the operator gave clears what the executive had latched.
        if ((command.kind == CommandKind::kStart || command.kind == CommandKind::kResume) &&
            latched != HoldReason::kWaitingForRobot) {
          latched = HoldReason::kNone;
        }
        if (command.kind == CommandKind::kStart) {
          stop_watch.cancel();
          supervisor.release();
          cap = std::numeric_limits<double>::infinity();
          recovery_declined = false;
        }
      }
      report(command, rejection, before);
    }
  }

  // Before the first robot state nothing moves: stop and pause are no-ops, the rest waits.
  Rejection refuse_while_waiting(const Command& command) noexcept {
    if (command.kind == CommandKind::kStop || command.kind == CommandKind::kPause) return Rejection::kNone;
    if (command.kind == CommandKind::kStart && command.primitive != active) release_slot(command.primitive);
    return Rejection::kWaitingForRobot;
  }

  // ---- The robot loop ----------------------------------------------------------------------
  bool robot_loop() const noexcept { return options.robot.enabled; }

  // What the robot loop refuses: starts and resumes on a stale state or with the robot far from
  // the setpoint (it would have to catch up first).
  Rejection robot_gate(const Command& command) const noexcept {
    if (!robot_loop()) return Rejection::kNone;
    if (command.kind != CommandKind::kStart && command.kind != CommandKind::kResume) return Rejection::kNone;
    if (stale || !robot_fresh) return Rejection::kRobotStateStale;
    if (raw_tracking_error() > options.robot.pause_beyond) return Rejection::kTrackingError;
    return Rejection::kNone;
  }

  double raw_tracking_error() const noexcept {
    if (!have_robot) return 0.0;
    double error = 0.0;
    for (int j = 0; j < dofs; ++j) {
      const std::size_t i = static_cast<std::size_t>(j);
      error = std::max(error, std::abs(robot.position[i] - published_position(j)));
    }
    return error;
  }

  void latch(HoldReason reason, double value, double limit) noexcept {
    latched = reason;
    latched_value = value;
    latched_limit = limit;
  }

  // A motion the robot should be following (not at rest holding a position).
  bool in_motion() const noexcept {
    if (approach.active || braking()) return true;
    const MotionState now = stepper().state();
    return now == MotionState::kRunning || now == MotionState::kPaused ||
           now == MotionState::kSettling || now == MotionState::kStopping;
  }
  // Moving on along the path (what a pause would stop).
  bool advancing() const noexcept {
    if (approach.active) return !approach.paused && !approach.stopping;
    const MotionState now = stepper().state();
    return now == MotionState::kRunning || now == MotionState::kSettling;
  }

  // Takes the newest robot state, then supervises the motion with it: once per wake-up, before
  // the periods are integrated.
  // A measured state is a sensor reading, not the truth: a sample that repeats or goes back in
  // the robot's time stamps, implies a speed the robot cannot have (twice the velocity limit
  // since the last accepted sample, beyond robot.tracking.slow_from) or jumps beyond
  // robot.tracking.stop_beyond from it is an outlier: counted and ignored. kOutliersToFault in
  // a row are a fault: the motion stops in place, and the newest sample becomes the reference.
  static constexpr int kOutliersToFault = 3;
  // Accepted samples in a row, each consistent with the one before, that confirm a position.
  static constexpr int kConfirming = 3;
  bool is_outlier(const RobotState& sample) const noexcept {
    if (!have_robot) return false;
    if (sample.utime > 0 && robot.utime > 0 && sample.utime <= robot.utime) return true;
    const double elapsed = std::max(dt, 1e-9 * static_cast<double>(sample.received_ns - robot.received_ns));
    for (int j = 0; j < dofs; ++j) {
      const std::size_t i = static_cast<std::size_t>(j);
      const double jump = std::abs(sample.position[i] - robot.position[i]);
      if (!(jump <= options.robot.stop_beyond)) return true;
      const double reach = has_guard ? 2.0 * guard_velocity[i] * elapsed : jump;
      if (jump > std::max(reach, options.robot.slow_from)) return true;
    }
    return false;
  }

  void take_robot_state() noexcept {
    RobotState newest;
    if (!robot_mailbox.read(newest)) return;
    if (!rebase && is_outlier(newest)) {
      bump(robot_outliers);
      if (++outliers_in_row < kOutliersToFault) return;
      // A fault: stop in place and hold. The next sample becomes the reference, trusted for
      // the tracking checks and a recovery only once further samples confirm it.
      if (publishing && in_motion()) {
        latch(HoldReason::kRobotOutliers, static_cast<double>(outliers_in_row), kOutliersToFault);
        retarget_pending = false;
        stop_for_fault(SupervisorFault::kRobotOutliers);
      }
      outliers_in_row = 0;
      confirmed = 0;
      rebase = true;
      recovery_declined = true;  // never a move towards where a doubtful sensor says
      return;
    }
    outliers_in_row = 0;
    confirmed = std::min(confirmed + 1, kConfirming);
    robot = newest;
    have_robot = true;
    ++robot_states_taken;
    if (rebase) tracking_error = raw_tracking_error();
    rebase = false;
  }

  // Brake at the limits (the supervisor) and hold: after a fault nothing of the motion goes on.
  void stop_for_fault(SupervisorFault fault) noexcept {
    supervisor.trip(fault);
    if (approach.active && approach.start.primitive != active) release_slot(approach.start.primitive);
    approach.active = false;
    shaper.active = false;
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
  enum class Room : std::uint8_t { kEnough, kStopThePhase, kBrake };
  Room room_left() noexcept {
    const RobotLoopOptions& o = options.robot;
    const Eigen::VectorXd& v = setpoint.velocity;  // the published state (supervise_output)
    const Eigen::VectorXd& a = setpoint.acceleration;
    const bool nominal = setpoint.path_velocity.size() == dofs && setpoint.path_acceleration.size() == dofs;
    const Eigen::VectorXd& path_v = nominal ? setpoint.path_velocity : v;
    const Eigen::VectorXd& path_a = nominal ? setpoint.path_acceleration : a;
    const double k = setpoint.speed_scale;
    const double k_rate = k > 0.0 ? setpoint.speed_scale_rate / k : 0.0;
    double ratio = 0.0;
    for (int j = 0; j < dofs; ++j) {
      const std::size_t i = static_cast<std::size_t>(j);
      const double full = options.limits.margin * guard_acceleration[i];
      const double own = path_a[j] - k_rate * path_v[j];  // the path's own (scales with k^2)
      urgent[i] = own * v[j] > 0.0 ? full : std::max(shape_acceleration[i], full - std::abs(own));
      // The stop shapes the next setpoint on at the earliest: from about v + a dt.
      const double next = std::max(std::abs(path_v[j] + path_a[j] * dt), std::abs(v[j] + a[j] * dt));
      ratio = std::max(ratio, next / urgent[i]);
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
      const double gap = published_position(j) - robot.position[i];
      const double next = std::abs(v[j] + a[j] * dt);
      const double along = speed * kReactionTicks * dt + next * (0.5 * T + overshoot) +
                           std::max(a[j] * direction, 0.0) * T * T / 4.0;
      if (std::abs(gap + direction * along) >= limit) room = Room::kStopThePhase;
      const double brake = speed * dt + supervisor.brake_distance(j);
      if (std::abs(gap + direction * brake) >= last) return Room::kBrake;
    }
    return room;
  }

  void supervise(std::int64_t steps) noexcept {
    const RobotLoopOptions& o = options.robot;
    take_robot_state();
    robot_fresh = have_robot && now_ns - robot.received_ns <= state_timeout_ns;
    if (!publishing) {
      if (!robot_fresh) return;
      // A robot outside the position limits is not commanded: keep waiting (the status says so).
      if (position_violation(options.limits, robot.position.data()) >= 0) {
        latch(HoldReason::kWaitingForRobot, 1.0, 0.0);
        return;
      }
      // The first valid state: hold exactly there, from rest.
      for (auto& each : steppers) each->hold(robot.position.data());
      supervisor.reset(robot.position.data());
      for (int j = 0; j < dofs; ++j) {
        const std::size_t i = static_cast<std::size_t>(j);
        goal_in_force[i] = robot.position[i];
        setpoint.position[j] = robot.position[i];
        setpoint.velocity[j] = 0.0;
        setpoint.acceleration[j] = 0.0;
      }
      publishing = true;
      latched = HoldReason::kNone;
    }
    // The tracking checks trust only a confirmed robot state (kConfirming consistent samples).
    const bool trusted = confirmed >= kConfirming;
    const double raw = raw_tracking_error();
    const double span = static_cast<double>(steps) * dt;
    if (trusted) tracking_error += (raw - tracking_error) * span / (o.error_filter_time + span);
    // The braking room, on the path while moving, with a confirmed robot position.
    const Room room = robot_fresh && trusted && !approach.active && !braking() && !supervisor.at_rest()
                          ? room_left()
                          : Room::kEnough;

    if (!robot_fresh) {
      if (!stale) {  // stop along the path within the limits, then hold; START again later
        stale = true;
        const double age = have_robot ? 1e-9 * static_cast<double>(now_ns - robot.received_ns) : -1.0;
        if (latched != HoldReason::kTrackingStop) {
          latch(HoldReason::kRobotStateStale, age, 1e-9 * static_cast<double>(state_timeout_ns));
        }
        halt(CommandKind::kStop);  // no move towards a robot that is not heard
      }
    } else {
      stale = false;
      const bool recovering = approach.active && approach.start.primitive < 0;
      if (recovering && raw_tracking_error() > recovery_error + o.pause_beyond) {
        // The robot disagrees with the recovery move (it does not come along): stop it there.
        latch(HoldReason::kTrackingStop, raw_tracking_error(), recovery_error + o.pause_beyond);
        stop_for_fault(SupervisorFault::kTrackingStop);
      } else if (!braking() && !recovering && trusted) {
        // A recovery cut short (by a stale robot state) is taken up again once the robot is
        // heard; one the operator halted, or one after outliers, waits for a START.
        const bool at_rest_away = latched == HoldReason::kTrackingStop && !in_motion() && !recovery_declined &&
                                  tracking_error > o.pause_beyond;
        const bool inside = position_violation(options.limits, robot.position.data()) < 0;
        const bool no_room = room == Room::kBrake;
        if ((tracking_error > o.stop_beyond || no_room || at_rest_away) && (inside || !at_rest_away)) {
          // Hard fault (moving or at rest): brake at the limits, then move to where the robot
          // was measured (only inside the position limits), hold there.
          // The recovery goes only to a position confirmed by several consistent samples.
          if (!at_rest_away) latch(HoldReason::kTrackingStop, std::max(tracking_error, raw), o.stop_beyond);
          retarget = robot.position;
          retarget_pending = inside && confirmed >= kConfirming && !recovery_declined;
          stop_for_fault(SupervisorFault::kTrackingStop);
        } else if (tracking_error > o.pause_beyond && advancing()) {
          latch(HoldReason::kTrackingPause, tracking_error, o.pause_beyond);
          halt(CommandKind::kPause);
        }
      }
    }

    // Phase stopping on the path (the approach keeps its own timing).
    double factor = 1.0;
    if (robot_fresh && !approach.active) {
      const double u = (o.halt_at - tracking_error) / (o.halt_at - o.slow_from);
      const double c = std::clamp(u, 0.0, 1.0);
      factor = c * c * (3.0 - 2.0 * c);
    }
    // Out of braking room: the phase stops at once, its ramps urgent (within the acceleration
    // limits) until the robot follows again (the factor rises) or the motion is at rest.
    if (phase_braking && stepper().state() == MotionState::kIdle) phase_braking = false;  // held
    if (room == Room::kStopThePhase && !braking()) {
      factor = 0.0;
      if (!phase_braking && stepper().set_urgent_ramps(urgent.data()) == CommandResult::kAccepted) {
        phase_braking = true;
        bump(phase_brakes);
      }
    } else if (phase_braking && (factor > 0.0 || supervisor.at_rest())) {
      stepper().set_urgent_ramps(nullptr);
      phase_braking = false;
    }
    const bool reached_end = (factor == 0.0) != (phase_factor_sent == 0.0) ||
                             (factor == 1.0 && phase_factor_sent != 1.0);
    if (std::abs(factor - phase_factor_sent) >= 0.02 || reached_end) {
      if (stepper().set_speed_scale(speed_scale * factor) == CommandResult::kAccepted) {
        phase_factor_sent = factor;
      }
    }

  }

  // A commander silent for longer than robot.commander_timeout pauses a moving motion, with or
  // without the robot loop.
  void watch_commander() noexcept {
    if (!publishing || !commander.trips(now_ns, advancing())) return;
    latch(HoldReason::kCommanderSilent, commander.age(now_ns), commander.timeout());
    halt(CommandKind::kPause);
  }

  // The report for the status (relaxed stores; the status reads each value whole).
  void store_report() noexcept {
    Report& r = report_out;
    r.waiting.store(!publishing, std::memory_order_relaxed);
    r.fresh.store(robot_fresh, std::memory_order_relaxed);
    r.received.store(robot_states_taken, std::memory_order_relaxed);
    r.age.store(have_robot ? 1e-9 * static_cast<double>(now_ns - robot.received_ns) : -1.0,
                std::memory_order_relaxed);
    r.error.store(tracking_error, std::memory_order_relaxed);
    r.factor.store(phase_factor_sent, std::memory_order_relaxed);
    r.commander_age.store(commander.age(now_ns), std::memory_order_relaxed);
    HoldReason reason = latched;
    double value = latched_value;
    double limit = latched_limit;
    if (!publishing) {
      reason = HoldReason::kWaitingForRobot;
    } else if (reason == HoldReason::kNone && phase_factor_sent < 1.0 && in_motion()) {
      reason = HoldReason::kPhaseStopping;
      value = tracking_error;
      limit = options.robot.slow_from;
    } else if (reason == HoldReason::kNone && cap < 0.99 * speed_scale && in_motion()) {
      reason = HoldReason::kSpeedCap;
      value = cap;
      limit = speed_scale;
    }
    r.reason.store(static_cast<std::uint8_t>(reason), std::memory_order_relaxed);
    r.value.store(value, std::memory_order_relaxed);
    r.limit.store(limit, std::memory_order_relaxed);
    for (int j = 0; j < dofs; ++j) {
      const std::size_t i = static_cast<std::size_t>(j);
      r.measured[i].store(robot.position[i], std::memory_order_relaxed);
      r.goal[i].store(goal_in_force[i], std::memory_order_relaxed);
    }
    const Primitive& p = stepper().primitive();
    const double end = p.end_phase();
    const double progress = (1.0 - setpoint.phase) / (1.0 - end);
    r.arc_length.store(setpoint.arc_length, std::memory_order_relaxed);
    r.progress.store(std::clamp(progress, 0.0, 1.0), std::memory_order_relaxed);
    r.speed_scale.store(speed_scale, std::memory_order_relaxed);
  }

  // One period of the approach move; at its end the start it was made for.
  void advance_approach() noexcept {
    Approach& m = approach;
    const double k_before = m.k;
    m.time += dt;
    double slope = 0.0;
    m.ramp.at(m.time, m.k, slope);
    m.u = std::min(1.0, m.u + 0.5 * (k_before + m.k) * dt / m.duration);
    double d1 = 0.0;
    double d2 = 0.0;
    const double s = Approach::sigma(m.u, d1, d2);
    const double rate = m.k / m.duration;
    for (int j = 0; j < dofs; ++j) {
      const std::size_t i = static_cast<std::size_t>(j);
      const double span = m.start.start_position[i] - m.from[i];
      setpoint.position[j] = m.from[i] + span * s;
      setpoint.velocity[j] = span * d1 * rate;
      setpoint.acceleration[j] = span * (d2 * rate * rate + d1 * slope / m.duration);
    }
    setpoint.phase = 1.0;
    setpoint.arc_length = 0.0;
    setpoint.arc_speed = setpoint.velocity.norm();
    setpoint.speed_scale = m.k;
    setpoint.state = current_state();
    // A stop is tested first: an approach that was told to stop never starts the primitive,
    // also when it reaches its end while braking; one paused there starts it paused.
    if (m.u >= 1.0 && !(m.stopping && m.k <= 0.0)) {
      m.active = false;
      for (int j = 0; j < dofs; ++j) {
        setpoint.position[j] = m.start.start_position[static_cast<std::size_t>(j)];
        setpoint.velocity[j] = 0.0;
        setpoint.acceleration[j] = 0.0;
      }
      const bool go = m.start.primitive >= 0 && !m.stopping;
      if (!go || start_now(m.start) != Rejection::kNone) {
        if (m.start.primitive >= 0 && m.start.primitive != active) release_slot(m.start.primitive);
        stepper().hold(setpoint.position.data());
        setpoint.state = MotionState::kIdle;
      } else if (m.paused) {
        stepper().pause();
      }
    } else if (m.stopping && m.k <= 0.0) {
      m.active = false;
      if (m.start.primitive != active) release_slot(m.start.primitive);
      stepper().hold(setpoint.position.data());
      for (int j = 0; j < dofs; ++j) {
        setpoint.velocity[j] = 0.0;
        setpoint.acceleration[j] = 0.0;
      }
      setpoint.state = MotionState::kIdle;
    }
  }

  // The last stage of the tick: the supervisor admits the setpoint or brakes. Whatever it
  // publishes is the published state; when its brake reaches rest the motion holds there.
  void supervise_output() noexcept {
    const bool was_braking = braking();
    const SupervisorFault fault = supervisor.admit(setpoint.position.data(), setpoint.velocity.data(),
                                                   setpoint.acceleration.data());
    if (supervisor.bounded()) bump(limit_interventions);
    if (fault == SupervisorFault::kNone) return;
    const bool tripped = supervisor.faults() != faults_seen;
    if (tripped) {
      faults_seen = supervisor.faults();
      hold_pending = true;
      bump(supervisor_faults);
      if (latched == HoldReason::kNone || latched == HoldReason::kPhaseStopping ||
          latched == HoldReason::kSpeedCap) {
        latch(HoldReason::kSupervisor, static_cast<double>(fault), 0.0);
      }
    }
    if (tripped || was_braking) bump(limit_interventions);
    setpoint.phase = std::isfinite(setpoint.phase) ? setpoint.phase : 1.0;
    setpoint.arc_length = std::isfinite(setpoint.arc_length) ? setpoint.arc_length : 0.0;
    setpoint.arc_speed = 0.0;
    setpoint.speed_scale = 0.0;
    setpoint.speed_scale_rate = 0.0;
    setpoint.state = supervisor.braking() ? MotionState::kStopping : MotionState::kIdle;
    if (hold_pending && !supervisor.braking()) {
      hold_pending = false;
      on_brake_done();
    }
  }

  // The supervisor's brake is at rest: hold there, then (a hard tracking fault) move on to the
  // confirmed measured position.
  void on_brake_done() noexcept {
    if (approach.active && approach.start.primitive >= 0 && approach.start.primitive != active) {
      release_slot(approach.start.primitive);
    }
    approach.active = false;
    shaper.active = false;
    cap = std::numeric_limits<double>::infinity();
    stepper().hold(setpoint.position.data());
    if (!retarget_pending) return;
    retarget_pending = false;
    // Where the robot is now, confirmed by several consistent samples, inside the limits.
    if (confirmed < kConfirming || position_violation(options.limits, robot.position.data()) >= 0) return;
    retarget = robot.position;
    const double duration = approach_duration(retarget.data());
    if (duration > 0.0 && has_guard && robot_fresh) {
      supervisor.release();
      Command hold_there;
      hold_there.kind = CommandKind::kStart;
      hold_there.primitive = -1;
      hold_there.has_start = true;
      hold_there.start_position = retarget;
      recovery_error = raw_tracking_error();
      begin_approach(hold_there, duration);
    }
  }

  void advance() noexcept {
    watch_stop();
    if (braking()) {
      // The supervisor brakes from the published state; nothing else moves.
    } else if (approach.active) {
      advance_approach();
    } else {
      if (shaper.active) {
        shaper.active = shaper.advance(dofs, shape_velocity.data(), shape_acceleration.data(), dt);
        goal_in_force = shaper.goal;
        if (stepper().set_goal(shaper.goal.data()) != CommandResult::kAccepted) shaper.active = false;
      }
      update_cap();
      if (stepper().step(setpoint) != StepResult::kOk) {
        bump(step_failures);
        supervisor.trip(SupervisorFault::kStepFailure);
      }
    }
    supervise_output();
    hold_a_stop_at_rest();
  }

  // A STOP along the path that has come to rest stays there: the Stepper holds its offsets
  // and goal filter, which run on in time (a blend from a restart), from then on.
  void hold_a_stop_at_rest() noexcept {
    if (braking() || approach.active || stepper().state() != MotionState::kStopping) return;
    for (int j = 0; j < dofs; ++j) {
      if (setpoint.velocity[j] != 0.0 || setpoint.acceleration[j] != 0.0) return;
    }
    stepper().hold(setpoint.position.data());
  }

  // The reactive speed cap (limits.hpp): released at rest, never kept from a motion that
  // carries no information about it.
  void update_cap() noexcept {
    if (!has_dynamic_limits) return;
    const MotionState now = stepper().state();
    if (now == MotionState::kIdle || now == MotionState::kFinished || now == MotionState::kPaused) {
      cap = std::numeric_limits<double>::infinity();
    } else {
      // With the robot in the loop the cap may lead the executed k by one (short) speed
      // ramp: the Stepper reaches a raised cap by such a ramp, within its acceleration bound,
      // so a cap one tick ahead would only creep back to speed after phase stopping.
      cap = speed_cap(options.limits, setpoint, robot_loop() ? kRobotLoopRampTime : options.stepper.period, cap);
    }
    stepper().set_speed_cap(cap);
  }
};

Executive::Executive(std::vector<Primitive> primitives, const ExecutiveOptions& options,
                     SetpointSink& sink) {
  if (primitives.empty()) throw Error("executive: no primitives loaded");
  if (!(options.rate > 0.0) || !std::isfinite(options.rate) || options.rate > 1e5) {
    throw Error("executive: rate must be in (0, 100000] Hz, got " + std::to_string(options.rate));
  }
  if (options.max_catch_up_ticks < 1) throw Error("executive: max_catch_up_ticks must be >= 1");
  const int dofs = primitives.front().dofs();
  if (dofs > kMaxCommandDofs) {
    throw Error("executive: primitive '" + primitives.front().name() + "' has " +
                std::to_string(dofs) + " degrees of freedom, at most " +
                std::to_string(kMaxCommandDofs) + " are supported");
  }
  std::unordered_set<std::string> names;
  for (const Primitive& p : primitives) {
    if (p.dofs() != dofs) {
      throw Error("executive: primitive '" + p.name() + "' has " + std::to_string(p.dofs()) +
                  " degrees of freedom, '" + primitives.front().name() + "' has " +
                  std::to_string(dofs) + " (one robot: all primitives alike)");
    }
    if (!names.insert(p.name()).second) {
      throw Error("executive: two primitives are named '" + p.name() + "'");
    }
  }
  validate(options.limits, dofs, "executive");
  impl_ = std::make_unique<Impl>(options, sink, inbox_);
  Impl& s = *impl_;
  if (options.derive_limits) {
    std::vector<MotionEnvelope> envelopes;
    for (const Primitive& p : primitives) {
      try {
        envelopes.push_back(motion_envelope(p));
      } catch (const Error& e) {
        throw Error("executive: " + std::string(e.what()));
      }
    }
    derive_missing_limits(s.options.limits, envelopes, options.initial_position);
  } else {
    derive_missing_limits(s.options.limits, {});
  }
  const Limits& limits = s.options.limits;
  s.has_guard = limits.velocity.size() == dofs && limits.acceleration.size() == dofs;
  for (int j = 0; j < dofs && s.has_guard; ++j) {
    const std::size_t i = static_cast<std::size_t>(j);
    s.guard_velocity[i] = limits.velocity[j];
    s.guard_acceleration[i] = limits.acceleration[j];
    s.shape_velocity[i] = options.shaping_velocity_fraction * limits.velocity[j];
    s.shape_acceleration[i] = options.shaping_acceleration_fraction * limits.acceleration[j];
  }
  if (!(options.shaping_velocity_fraction > 0.0 && options.shaping_velocity_fraction <= 1.0) ||
      !(options.shaping_acceleration_fraction > 0.0 && options.shaping_acceleration_fraction <= 1.0)) {
    throw Error("executive: the shaping fractions must be in (0, 1]");
  }
  if (options.max_commands_per_tick < 1) throw Error("executive: max_commands_per_tick must be >= 1");
  validate(options.robot, "executive");
  if (options.robot.enabled && !options.derive_limits &&
      (options.limits.velocity.size() == 0 || options.limits.acceleration.size() == 0)) {
    throw Error("executive: the robot loop needs velocity and acceleration limits (configured or derived)");
  }
  s.dofs = dofs;
  s.period_ns = std::llround(1e9 / options.rate);
  s.schedule.period_ns = s.period_ns;
  s.state_timeout_ns = options.robot.state_timeout > 0.0
                           ? std::llround(options.robot.state_timeout * 1e9)
                           : 5 * s.period_ns;
  s.publishing = !options.robot.enabled;
  if (options.robot.enabled) s.latched = HoldReason::kWaitingForRobot;
  s.options.stepper.period = static_cast<double>(s.period_ns) * 1e-9;
  s.dt = s.options.stepper.period;
  s.has_dynamic_limits = limits.has_dynamics();
  s.steppers.reserve(primitives.size());
  for (Primitive& p : primitives) {
    s.steppers.push_back(s.make_stepper(std::move(p)));
  }
  Eigen::VectorXd initial = options.initial_position.size() != 0
                                ? options.initial_position
                                : s.steppers.front()->primitive().data().start;
  if (initial.size() != dofs || !initial.allFinite()) {
    throw Error("executive: initial_position needs " + std::to_string(dofs) + " finite values");
  }
  const int outside = position_violation(limits, initial.data());
  if (outside >= 0) {
    std::ostringstream message;
    message << "executive: the initial position [" << outside << "] = " << initial[outside]
            << " is outside the position limits [" << limits.position_min[outside]
            << ", " << limits.position_max[outside] << "]";
    throw Error(message.str());
  }
  for (auto& stepper : s.steppers) stepper->hold(initial.data());
  s.setpoint = s.steppers.front()->make_setpoint();
  s.rest = Eigen::VectorXd::Zero(dofs);
  s.supervisor.set_period(s.dt);
  for (int j = 0; j < dofs; ++j) {
    const bool jerk = s.has_guard && limits.jerk.size() == dofs;
    s.supervisor.add_group(1, s.has_guard ? limits.velocity[j] : 0.0, s.has_guard ? limits.acceleration[j] : 0.0,
                           jerk ? limits.jerk[j] : 0.0, true);
    if (limits.position_min.size() == dofs) {
      s.supervisor.set_position_limits(j, limits.position_min[j], limits.position_max[j]);
    }
  }
  s.supervisor.reset(initial.data());
  for (int j = 0; j < dofs; ++j) {
    s.goal_in_force[static_cast<std::size_t>(j)] = initial[j];
  }
}

Executive::~Executive() = default;

int Executive::dofs() const noexcept { return impl_->dofs; }
const Limits& Executive::limits() const noexcept { return impl_->options.limits; }
int Executive::primitive_count() const noexcept { return static_cast<int>(impl_->steppers.size()); }
const Primitive& Executive::primitive(int index) const {
  const int loaded = static_cast<int>(impl_->steppers.size());
  if (index >= loaded && index < loaded + 2 && impl_->slots[static_cast<std::size_t>(index - loaded)]) {
    return impl_->slots[static_cast<std::size_t>(index - loaded)]->primitive();
  }
  return impl_->steppers.at(static_cast<std::size_t>(index))->primitive();
}

const std::string& Executive::primitive_name(int index) const { return primitive(index).name(); }
ExecutiveBase::Summary Executive::summary(int index) const {
  const Primitive& p = primitive(index);
  return {p.kind() == Kind::kAlDmp ? p.length() : (p.data().goal - p.data().start).norm(), p.duration()};
}

void Executive::abandon(int index) noexcept { impl_->release_slot(index); }

int Executive::install(Primitive primitive) {
  Impl& s = *impl_;
  if (primitive.dofs() != s.dofs) {
    throw Error("executive: primitive '" + primitive.name() + "' has " + std::to_string(primitive.dofs()) +
                " degrees of freedom, the loaded ones " + std::to_string(s.dofs));
  }
  const int loaded = static_cast<int>(s.steppers.size());
  for (int slot = 0; slot < 2; ++slot) {
    const int index = loaded + slot;
    if (s.slot_busy[static_cast<std::size_t>(slot)].load(std::memory_order_acquire)) continue;
    if (s.active_primitive.load(std::memory_order_acquire) == index) continue;
    s.slots[static_cast<std::size_t>(slot)] = s.make_stepper(std::move(primitive));
    s.slot_busy[static_cast<std::size_t>(slot)].store(true, std::memory_order_release);
    return index;
  }
  return -1;
}
int Executive::find_primitive(std::string_view name) const noexcept {
  for (std::size_t i = 0; i < impl_->steppers.size(); ++i) {
    if (impl_->steppers[i]->primitive().name() == name) return static_cast<int>(i);
  }
  return -1;
}
std::int64_t Executive::period_ns() const noexcept { return impl_->period_ns; }
const ExecutiveOptions& Executive::options() const noexcept { return impl_->options; }
Executive::OutcomeQueue& Executive::outcomes() noexcept { return impl_->outcomes; }

void Executive::submit_robot_state(const RobotState& state) noexcept {
  impl_->robot_mailbox.write(state);
}
void Executive::note_command(std::int64_t now_ns) noexcept {
  impl_->commander.note(now_ns);
}

RobotLoopReport Executive::robot_report() const noexcept {
  const Impl::Report& r = impl_->report_out;
  RobotLoopReport out;
  out.waiting = r.waiting.load(std::memory_order_relaxed);
  out.fresh = r.fresh.load(std::memory_order_relaxed);
  out.received = r.received.load(std::memory_order_relaxed);
  out.age = r.age.load(std::memory_order_relaxed);
  out.tracking_error = r.error.load(std::memory_order_relaxed);
  out.phase_stop_factor = r.factor.load(std::memory_order_relaxed);
  out.commander_age = r.commander_age.load(std::memory_order_relaxed);
  out.reason = static_cast<HoldReason>(r.reason.load(std::memory_order_relaxed));
  out.reason_value = r.value.load(std::memory_order_relaxed);
  out.reason_limit = r.limit.load(std::memory_order_relaxed);
  for (std::size_t i = 0; i < out.measured.size(); ++i) {
    out.measured[i] = r.measured[i].load(std::memory_order_relaxed);
    out.goal[i] = r.goal[i].load(std::memory_order_relaxed);
  }
  out.arc_length = r.arc_length.load(std::memory_order_relaxed);
  out.progress = r.progress.load(std::memory_order_relaxed);
  out.speed_scale = r.speed_scale.load(std::memory_order_relaxed);
  return out;
}

void Executive::begin(std::int64_t origin_ns, std::int64_t origin_utime) noexcept {
  Impl& s = *impl_;
  s.commander.note(origin_ns);
  s.schedule.begin(origin_ns, origin_utime);
}
std::int64_t Executive::first_deadline() const noexcept { return impl_->schedule.next_deadline; }

std::int64_t Executive::tick(std::int64_t now) noexcept {
  Impl& s = *impl_;
  TickSchedule::Due when;
  if (!s.schedule.due(now, s.options.max_catch_up_ticks, when)) {
    return s.schedule.deadline_of(s.schedule.last_tick + 1);  // early: nothing to do
  }
  const std::int64_t due = when.tick;
  const std::int64_t steps = when.steps;
  if (when.missed > 0) {
    bump(s.deadline_misses);
    bump(s.skipped_ticks, when.missed);
  }
  s.now_ns = now;
  if (s.robot_loop()) s.supervise(steps);
  s.watch_commander();
  if (!s.publishing) {  // no robot state yet: nothing is published, nothing moves
    s.drain_commands();
    s.schedule.last_tick = due;
    s.store_report();
    s.published_tick.store(due, std::memory_order_relaxed);
    return s.schedule.done(due);
  }
  s.drain_commands();
  for (std::int64_t k = 0; k < steps; ++k) s.advance();
  s.schedule.last_tick = due;
  s.store_report();

  SetpointInfo info;
  info.tick = due;
  info.utime = s.schedule.utime_of(due);
  info.primitive = s.active;
  info.sequence = s.accepted_sequence;
  s.sink.publish(s.setpoint, info);

  bump(s.ticks);
  s.published_tick.store(due, std::memory_order_relaxed);
  s.state.store(static_cast<std::uint8_t>(s.setpoint.state), std::memory_order_relaxed);
  s.active_primitive.store(s.active, std::memory_order_relaxed);
  s.published_cap.store(s.cap, std::memory_order_relaxed);
  s.at_rest.store(s.supervisor.at_rest(), std::memory_order_relaxed);
  s.stop_time.store(s.path_stop_time(), std::memory_order_relaxed);
  s.brake_time.store(s.supervisor.stop_time(), std::memory_order_relaxed);
  s.supervisor_fault.store(static_cast<std::uint8_t>(s.supervisor.fault()), std::memory_order_relaxed);
  return s.schedule.done(due);
}

void Executive::record_timing(std::int64_t latency_ns, std::int64_t compute_ns, std::int64_t end,
                              std::int64_t next_deadline) noexcept {
  Impl& s = *impl_;
  s.latency_window.record(latency_ns);
  s.compute_window.record(compute_ns);
  s.latency_histogram.record(latency_ns);
  s.compute_histogram.record(compute_ns);
  if (end > next_deadline) bump(s.deadline_misses);
}

void ExecutiveBase::run(Clock& clock, const std::atomic<bool>& stop) noexcept {
  std::int64_t deadline = first_deadline();
  while (!stop.load(std::memory_order_relaxed)) {
    clock.sleep_until(deadline);
    const std::int64_t woke = clock.now();
    const std::int64_t next = tick(woke);
    const std::int64_t done = clock.now();
    if (woke >= deadline) record_timing(woke - deadline, done - woke, done, next);
    deadline = next;
  }
}

ExecutiveCounters Executive::counters() const noexcept {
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
  c.at_rest = s.at_rest.load(std::memory_order_relaxed);
  c.stop_time = s.stop_time.load(std::memory_order_relaxed);
  c.brake_time = s.brake_time.load(std::memory_order_relaxed);
  c.supervisor_fault = s.supervisor_fault.load(std::memory_order_relaxed);
  c.supervisor_faults = s.supervisor_faults.load(std::memory_order_relaxed);
  c.robot_outliers = s.robot_outliers.load(std::memory_order_relaxed);
  c.superseded = s.superseded.load(std::memory_order_relaxed);
  c.phase_brakes = s.phase_brakes.load(std::memory_order_relaxed);
  return c;
}

const TimingWindow& Executive::compute_window() const noexcept { return impl_->compute_window; }
const TimingWindow& Executive::latency_window() const noexcept { return impl_->latency_window; }
const TimingHistogram& Executive::compute_histogram() const noexcept {
  return impl_->compute_histogram;
}
const TimingHistogram& Executive::latency_histogram() const noexcept {
  return impl_->latency_histogram;
}

}  // namespace aldmp
