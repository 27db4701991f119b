#pragma once
// The one executive core of joint and pose mode (private to executive/src): the schedule, the
// command inbox and outcomes, the counters and timing windows, the commands both modes share
// (pause, resume, stop, speed, seek, and how STOP and PAUSE win), the tick, and the safety
// supervisor as the last stage of every period. What differs between the modes, how a start, a
// goal, a brake and the published message look, is an ExecutiveMode (joint_mode.cpp,
// pose_mode.cpp); a new mode adds one of those and copies nothing.
//
// Real-time contract: everything called from tick() is noexcept, allocation-free, lock-free
// and uses no strings.
#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>
#include <string>

#include "aldmp/executive/commander_watchdog.hpp"
#include "aldmp/executive/executive.hpp"
#include "aldmp/executive/stop_watch.hpp"
#include "aldmp/executive/supervisor.hpp"

namespace aldmp {

class RobotLoop;

// The supervisor's view of a setpoint: one entry per component.
using Components = std::array<double, Supervisor::kMaxComponents>;

Rejection rejection_of(CommandResult result) noexcept;

// Single-writer counter: the tick thread stores, others load.
inline void bump(std::atomic<std::int64_t>& counter, std::int64_t by = 1) noexcept {
  counter.store(counter.load(std::memory_order_relaxed) + by, std::memory_order_relaxed);
}

// A command of the motion along the path, for either kind of stepper (Stepper, PoseStepper):
// pause, resume, stop, speed (`value`: the speed scale) and the seeks.
template <typename AnyStepper>
CommandResult path_command(AnyStepper& stepper, CommandKind kind, double value) noexcept {
  switch (kind) {
    case CommandKind::kPause: return stepper.pause();
    case CommandKind::kResume: return stepper.resume();
    case CommandKind::kStop: return stepper.stop();
    case CommandKind::kSpeed: return stepper.set_speed_scale(value);
    case CommandKind::kSeekPhase: return stepper.seek_phase(value);
    case CommandKind::kSeekArcLength: return stepper.seek_arc_length(value);
    case CommandKind::kStart:
    case CommandKind::kSetGoal: break;
  }
  return CommandResult::kNotApplicable;
}

// A published setpoint (Setpoint or PoseSetpoint) while the supervisor brakes: it is off the
// path, at no speed scale.
template <typename AnySetpoint>
void mark_off_path(AnySetpoint& setpoint, bool braking) noexcept {
  setpoint.phase = std::isfinite(setpoint.phase) ? setpoint.phase : 1.0;
  setpoint.arc_length = std::isfinite(setpoint.arc_length) ? setpoint.arc_length : 0.0;
  setpoint.arc_speed = 0.0;
  setpoint.speed_scale = 0.0;
  setpoint.speed_scale_rate = 0.0;
  setpoint.state = braking ? MotionState::kStopping : MotionState::kIdle;
}

// The progress along a primitive's path from its phase (0 at the start, 1 at the end).
inline double progress_of(double phase, double end_phase) noexcept {
  return std::clamp((1.0 - phase) / (1.0 - end_phase), 0.0, 1.0);
}

// What a mode is: its primitives, its motion generator and its setpoint. The core calls these
// from the tick thread unless a comment says otherwise.
class ExecutiveMode {
 public:
  virtual ~ExecutiveMode() = default;

  // Fixed after construction; any thread. Indices as ExecutiveBase's.
  virtual int primitive_count() const noexcept = 0;
  virtual const std::string& primitive_name(int index) const = 0;
  virtual ExecutiveBase::Summary summary(int index) const = 0;

  // The state the published setpoint reports, and the active stepper's.
  virtual MotionState state() const noexcept = 0;
  virtual MotionState path_state() const noexcept = 0;
  // Moving on along the path (what a pause stops), and following a motion at all (not at rest
  // holding a position); the core adds the supervisor's brake to both.
  virtual bool advancing() const noexcept = 0;
  virtual bool in_motion() const noexcept = 0;

  // The queued commands the core does not apply itself (after its gates).
  virtual Rejection start(const Command& command) noexcept = 0;
  virtual Rejection set_goal(const Command& command) noexcept = 0;
  // Whether a start or a goal change could be taken, without taking it: a start made later
  // (Core::pending_start) is refused on receipt what start() or set_goal() would refuse for
  // its primitive and goal.
  virtual Rejection admit(const Command& /*command*/) const noexcept { return Rejection::kNone; }
  // Pause, resume, stop, speed (value: the commanded scale) and seeks of the motion in force
  // (mode.cpp's path_command() on its stepper).
  virtual Rejection path_command(CommandKind kind, double value) noexcept = 0;
  // STOP or PAUSE along the motion in force (after the core's checks).
  virtual void halt(CommandKind kind) noexcept = 0;
  // The motion's speed ramp to rest from the published state [s] (a STOP's time, before the
  // supervisor's brake time is added; joint mode: an approach move's too), and the shortest
  // speed ramp.
  virtual double stop_ramp_time() const noexcept = 0;
  virtual double speed_ramp_time() const noexcept = 0;

  // One period of the motion generator into the mode's setpoint; false when it failed.
  virtual bool advance() noexcept = 0;
  // The setpoint as the supervisor's components, and back (after it bounded or braked them).
  virtual void pack(Components& p, Components& v, Components& a) noexcept = 0;
  virtual void unpack(const Components& p, const Components& v, const Components& a) noexcept = 0;
  // The supervisor brakes: the setpoint it unpacked is the brake's, off the path.
  virtual void braked() noexcept = 0;
  // The end of every period, after the supervisor: what was published is the published state.
  virtual void after_period() noexcept = 0;
  // The supervisor tripped: nothing of the motion goes on. Modes with transitions of their
  // own beside the stepper (joint mode's approach moves and goal shaping) end them here.
  virtual void tripped() noexcept {}
  // The supervisor's brake is at rest: the motion holds there.
  virtual void brake_done() noexcept = 0;

  // For the status: the goal in force, the arc length and the progress.
  virtual void report(std::array<std::atomic<double>, kMaxCommandDofs>& goal, double& arc_length,
                      double& progress) const noexcept = 0;
  // The period's setpoint to the sink.
  virtual void publish(const SetpointInfo& info) noexcept = 0;
};

struct ExecutiveBase::Core {
  Core(const ExecutiveOptions& o, CommandInbox& inbox);
  ~Core();

  ExecutiveOptions options;  // options.stepper.period: the period
  std::int64_t period_ns = 0;
  double dt = 0.0;
  int values = 0;  // per command (joint: the DOFs; pose: kPoseValues)
  bool pose = false;
  std::unique_ptr<ExecutiveMode> mode;
  const Limits* limits = nullptr;    // in force (the mode's)
  PrimitiveSlots* slots = nullptr;   // generalized primitives (joint mode)
  std::unique_ptr<RobotLoop> robot;  // the robot in the loop (joint mode, robot.enabled)

  InboxReader reader;
  OutcomeQueue outcomes;

  // Tick-thread state.
  int active = 0;                                        // the primitive in force
  double speed_scale = 1.0;                              // commanded, kept across primitives
  double cap = std::numeric_limits<double>::infinity();  // the speed cap (limits.hpp)
  TickSchedule schedule;
  StopWatch stop_watch;  // an accepted STOP at rest in time
  std::int64_t accepted_sequence = 0;
  // A START accepted while the published setpoint moves: the motion pauses along its path (or
  // its STOP or approach ramp ends), and the start is made from rest, in advance(). A STOP, a
  // PAUSE, a fault or a later START ends it (docs/daemon.md, "Restarts").
  struct PendingStart {
    bool active = false;
    Command command;
  } pending_start;
  std::int64_t now_ns = 0;  // this wake-up
  bool publishing = true;   // false until the robot loop's first state
  // On the driver's clock: its status period as measured (0: unknown), and whether it is
  // shorter than kDriverPeriodTolerance periods (then nothing starts, and a motion stops).
  std::int64_t driver_period_ns = 0;
  bool driver_too_fast = false;
  // The last stage of every period (supervisor.hpp): what it admits is the published state.
  Supervisor supervisor;
  Components components_p{}, components_v{}, components_a{};  // the setpoint as admitted
  std::int64_t faults_seen = 0;                               // supervisor.faults() handled
  bool hold_pending = false;               // a fault whose brake has not reached rest yet
  CommanderWatchdog commander;             // fed by the LCM thread
  HoldReason latched = HoldReason::kNone;  // why the executive holds the motion back
  double latched_value = 0.0;
  double latched_limit = 0.0;

  // Shared with other threads.
  std::atomic<std::int64_t> ticks{0}, published_tick{0}, deadline_misses{0}, skipped_ticks{0},
      lost_outcomes{0}, step_failures{0}, limit_interventions{0}, last_sequence{0},
      supervisor_faults{0}, robot_outliers{0}, superseded{0}, phase_brakes{0};
  std::atomic<std::uint8_t> supervisor_fault{0};
  std::atomic<bool> at_rest{true};
  std::atomic<double> stop_time{0.0}, brake_time{0.0};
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

  bool braking() const noexcept { return supervisor.braking() || hold_pending; }
  // A start is made at once (else it is pending): the published setpoint at rest, or a motion
  // that is over (idle, or finished: a finished Stepper still integrates Eqs. (39)-(40), its
  // velocity at ~1e-14, never exactly 0).
  bool ready_to_start() const noexcept { return supervisor.at_rest() || !mode->in_motion(); }
  bool advancing() const noexcept { return !braking() && mode->advancing(); }
  bool in_motion() const noexcept { return braking() || mode->in_motion(); }
  void latch(HoldReason reason, double value, double limit) noexcept {
    latched = reason;
    latched_value = value;
    latched_limit = limit;
  }
  // Brake at the limits from the published state and hold: nothing of the motion goes on.
  void trip(SupervisorFault fault) noexcept;
  // A start that will not be made: an installed primitive's slot is freed.
  void discard(const Command& command) noexcept;

  std::int64_t tick(std::int64_t now) noexcept;
  // The wake-up `when` says, at `now` (tick(), and tick_cycles() on the driver's clock).
  std::int64_t tick_due(std::int64_t now, const TickSchedule::Due& when) noexcept;
  void drain_commands() noexcept;
  void take_halts() noexcept;
  Rejection apply(const Command& command) noexcept;
  Rejection start(const Command& command) noexcept;
  Rejection set_goal(const Command& command) noexcept;
  void start_pending() noexcept;
  void cancel_pending_start() noexcept;
  void started() noexcept;
  Rejection refuse_while_waiting(const Command& command) noexcept;
  void accepted(const Command& command) noexcept;
  void report(const Command& command, Rejection rejection, MotionState before) noexcept;
  void halt(CommandKind kind) noexcept;
  void watch_stop() noexcept;
  void watch_commander() noexcept;
  double path_stop_time() const noexcept;
  void advance() noexcept;
  void supervise_output() noexcept;
  void store_report() noexcept;
  void store_published() noexcept;
};

// Throws aldmp::Error "executive: ..." for options neither mode accepts (rate, catch-up,
// shaping fractions, commands per tick, the robot loop's tolerances).
void validate_common(const ExecutiveOptions& options);

}  // namespace aldmp
