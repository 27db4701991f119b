#pragma once
// The fixed-rate executive of aldmpd: one Stepper per loaded primitive, commands handed in
// wait-free from another thread, one setpoint per tick to a sink, deadline bookkeeping and
// timing statistics. No LCM and no threads in here: the daemon (daemon/aldmpd.cpp) adds those,
// and tests drive the tick with their own clock.
//
// Real-time contract: the constructor allocates everything. tick(), run() and everything the
// tick calls are noexcept, allocation-free and lock-free, and use no strings.
#include <array>
#include <atomic>
#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "aldmp/executive/command.hpp"
#include "aldmp/executive/command_inbox.hpp"
#include "aldmp/executive/latest_value.hpp"
#include "aldmp/executive/limits.hpp"
#include "aldmp/executive/spsc_queue.hpp"
#include "aldmp/executive/tick_schedule.hpp"
#include "aldmp/executive/tick_timing.hpp"
#include "aldmp/primitive.hpp"
#include "aldmp/stepper.hpp"

namespace aldmp {

// A measured robot state, validated on the LCM thread (degrees of freedom, finite, bounded).
struct RobotState {
  std::int64_t received_ns = 0;  // monotonic clock of the daemon, when it arrived
  std::int64_t utime = 0;        // the robot's time stamp [us since the epoch]; <= 0: none
  std::array<double, kMaxCommandDofs> position{};
  std::array<double, kMaxCommandDofs> velocity{};
  // The position the robot's own controller commands now, where the driver reports it (the
  // iiwa's joint_position_commanded): the first setpoint holds there, so that the arm does not
  // jump to the measured position through the driver's filter.
  bool has_commanded = false;
  std::array<double, kMaxCommandDofs> commanded{};
  // The driver's estimate of the external torque per joint [N m] (joint_torque_external), for
  // phase stopping on a push (RobotLoopOptions::torque_halt_at).
  bool has_torque = false;
  std::array<double, kMaxCommandDofs> external_torque{};
};

// The robot in the loop (docs/daemon.md "Robot in the loop"). Distances are tracking errors
// max_j |measured_j - setpoint_j| in the units of the DOFs (m or rad).
struct RobotLoopOptions {
  bool enabled = false;
  // A state older than this (by when it arrived) is stale: the motion stops within the limits
  // and holds, and a start waits for fresh states; 0 = 5 periods.
  double state_timeout = 0.0;  // [s]
  // Phase stopping (after Ijspeert et al. 2013): the speed scale is multiplied by a factor that
  // falls smoothly (a smoothstep of the low-passed error) from 1 at slow_from to 0 at halt_at,
  // so that the setpoints wait for a robot that lags or is held and go on along the same path
  // when it follows again.
  double slow_from = 0.02;
  double halt_at = 0.05;
  double pause_beyond = 0.1;        // the motion pauses (RESUME continues once the error is below)
  double stop_beyond = 0.2;         // brake, move to the measured position, hold (START again)
  double error_filter_time = 0.01;  // [s] first-order low-pass of the tracking error
  // A commander silent for longer than this (no command message, HEARTBEAT included) pauses a
  // moving motion; 0 = not watched.
  double commander_timeout = 0.0;  // [s]
  // Nothing is published until the first robot state is this old (a driver's start-up guard:
  // drake-iiwa-driver aborts on a command within 0.25 s of its first status).
  double start_guard = 0.0;  // [s]
  // Phase stopping on the driver's external torque (robot.torque; off unless torque_halt_at >
  // 0): the same smoothstep of the low-passed max_j |tau_ext_j| [N m], from 1 at
  // torque_slow_from to 0 at torque_halt_at, the lower of the two factors in force: a push on
  // the arm slows the motion, a firm one holds it until it is let go.
  double torque_slow_from = 0.0;
  double torque_halt_at = 0.0;
};

// Throws aldmp::Error "<where>: robot.<key>: ..." unless 0 <= slow_from < halt_at <=
// pause_beyond <= stop_beyond (finite), state_timeout in [0, 10] s, error_filter_time in
// [0, 1] s, commander_timeout in [0, 3600] s, start_guard in [0, 10] s and, with torque_halt_at
// > 0, 0 <= torque_slow_from < torque_halt_at <= 1e4.
void validate(const RobotLoopOptions& options, const std::string& where);

// Why the executive itself holds the motion back (lcmt_status.reason).
enum class HoldReason : std::uint8_t {
  kNone,
  kWaitingForRobot,  // no valid robot state yet: nothing is published
  kRobotStateStale,  // stopped: robot state older than state_timeout
  kPhaseStopping,    // slowed by phase stopping (not latched)
  kTrackingPause,    // paused: tracking error beyond pause_beyond
  kTrackingStop,     // stopped and moved to the measured position: beyond stop_beyond
  kCommanderSilent,  // paused: no command message within commander_timeout
  kSupervisor,       // braked and holding: the safety supervisor found a fault (value: the
                     // SupervisorFault, counters().supervisor_fault)
  kRobotOutliers,    // stopped: several of the last measured states were outliers
  kSpeedCap,         // slowed by the speed cap that keeps the limits (value: the cap, limit:
                     // the commanded speed scale)
  kExternalTorque,   // slowed by phase stopping on the external torque (value: the low-passed
                     // torque [N m], limit: torque_slow_from)
  kDriverPeriod,     // stopped: the driver's status period (value [s]) is shorter than the
                     // configured period (limit [s]) allows
  kStartFromRest,    // pausing along the path: an accepted START is made once at rest (not
                     // latched)
};
const char* to_string(HoldReason reason) noexcept;

// The robot loop and the motion as the tick saw them last, for the status (any thread; each
// value whole, the arrays element by element).
struct RobotLoopReport {
  bool waiting = false;  // no setpoint published yet: waiting for a robot state
  bool fresh = false;
  std::int64_t received = 0;    // states the tick took (the newest of each burst)
  double age = -1.0;            // [s]
  double tracking_error = 0.0;  // low-passed
  double phase_stop_factor = 1.0;
  double commander_age = -1.0;  // [s]
  HoldReason reason = HoldReason::kNone;
  double reason_value = 0.0;  // the error or the age that tripped it
  double reason_limit = 0.0;  // the tolerance or timeout it exceeded
  std::array<double, kMaxCommandDofs> measured{};
  std::array<double, kMaxCommandDofs> goal{};  // the goal in force
  double arc_length = 0.0;
  double progress = 0.0;
  double speed_scale = 1.0;  // commanded
};

// Called once per tick with the setpoint for the current time.
struct SetpointInfo {
  std::int64_t tick = 0;      // executive tick: time = origin + tick * period
  std::int64_t utime = 0;     // [us since the epoch] of that time
  int primitive = 0;          // active primitive
  std::int64_t sequence = 0;  // last command accepted before this setpoint
};
class SetpointSink {
 public:
  virtual ~SetpointSink() = default;
  virtual void publish(const Setpoint& setpoint, const SetpointInfo& info) noexcept = 0;
};

class DriverClock;  // driver_clock.hpp

// Time for the tick loop: a monotonic clock [ns] and absolute-deadline sleeps. Tests inject
// one that never sleeps.
class Clock {
 public:
  virtual ~Clock() = default;
  virtual std::int64_t now() noexcept = 0;
  virtual void sleep_until(std::int64_t deadline) noexcept = 0;
};

struct ExecutiveOptions {
  double rate = 1000.0;    // ticks per second
  StepperOptions stepper;  // stepper.period is set to 1 / rate
  // Limits in force. The kinds not configured are derived from the loaded primitives' own
  // rollouts when derive_limits is set (derive_missing_limits in limits.hpp).
  Limits limits;
  bool derive_limits = true;
  // Transitions the executive shapes itself (goal changes, approach moves to an explicit start
  // position) use these fractions of the velocity and acceleration limits, leaving the rest
  // for the motion they are added to.
  double shaping_velocity_fraction = 0.5;
  double shaping_acceleration_fraction = 0.25;
  // At most this many queued commands are applied per tick (bounded tick time).
  int max_commands_per_tick = 8;
  Eigen::VectorXd
      initial_position;  // held until the first start; empty: the first primitive's start
  // A wake-up more than this many ticks late integrates only this many periods (the motion
  // loses the rest, as if paused) instead of catching up at the cost of more lateness.
  int max_catch_up_ticks = 50;
  int timing_window = 1000;  // ticks over which the status reports percentiles
  RobotLoopOptions robot;
};

// Counters since the start, readable from any thread.
struct ExecutiveCounters {
  std::int64_t ticks = 0;  // setpoints published
  std::int64_t last_tick = 0;
  std::int64_t deadline_misses = 0;  // late wake-ups (>= 1 period) and overruns
  std::int64_t skipped_ticks = 0;
  std::int64_t lost_outcomes = 0;        // outcomes dropped because nobody drained them
  std::int64_t step_failures = 0;        // integrator failures (the motion then brakes and holds)
  std::int64_t limit_interventions = 0;  // ticks on which the output guard bounded a setpoint
  std::int64_t last_sequence = 0;        // last command accepted by the tick
  MotionState state = MotionState::kIdle;
  int primitive = 0;
  double speed_cap = 0.0;
  // The published setpoint is at rest (zero velocity); the time a STOP along the path takes
  // from it (the Stepper's stop ramp within its acceleration bound, plus the brake's time at
  // the limits) [s]; the supervisor's brake at the limits takes brake_time at most.
  bool at_rest = true;
  double stop_time = 0.0;
  double brake_time = 0.0;
  // Why the supervisor holds the robot (a fault it corrected), 0 = none (Supervisor::Fault).
  std::uint8_t supervisor_fault = 0;
  std::int64_t supervisor_faults = 0;  // faults since the start
  std::int64_t robot_outliers = 0;     // measured states refused as outliers
  std::int64_t superseded = 0;         // queued moving commands superseded by a halt
  // Phase stops at the acceleration limits: the braking room to a robot that might be held
  // ran out (docs/daemon.md, "Phase stopping").
  std::int64_t phase_brakes = 0;
};

// Generalized primitives installed at run time (joint mode, a library in the configuration):
// made on the command thread, started by the tick.
class PrimitiveSlots {
 public:
  // One running, one whose start waits for the motion to pause (ExecutiveBase's pending
  // start), one queued.
  static constexpr int kSlots = 3;
  // Command thread: a primitive made outside the tick (by generalization), its Stepper built
  // here (this allocates, the tick never does) in one of kSlots slots that the tick neither
  // uses nor has a start for. Returns the index to start it with, -1 if all are busy (one
  // running, one pending, one queued). The tick frees a slot when a start for it is refused or when
  // it switches to another primitive. Throws aldmp::Error for a primitive of another dof count.
  virtual int install(Primitive primitive) = 0;
  // Command thread (and the tick): frees a slot from install() whose start will not be made.
  virtual void abandon(int index) noexcept = 0;

 protected:
  ~PrimitiveSlots() = default;
};

// The one executive of aldmpd (executive/src/executive_core.hpp): the schedule, the command
// inbox and outcomes, the counters, the timing windows, the commands joint and pose mode share,
// the tick and the safety supervisor. What the command intake, the status and the tick thread
// of aldmpd need (executive_node.hpp, daemon/aldmpd.cpp). A mode makes one: the Executive of
// joint-space primitives below, the PoseExecutive of pose primitives (pose_executive.hpp).
class ExecutiveBase {
 public:
  using OutcomeQueue = SpscQueue<CommandOutcome, 128>;
  // The motion a primitive makes, for the status.
  struct Summary {
    double path_length = 0.0;  // L (AL-DMP); a standard DMP: the start-goal distance
    double duration = 0.0;     // T [s] at speed scale 1
  };
  struct Core;  // executive/src/executive_core.hpp

  ExecutiveBase(const ExecutiveBase&) = delete;
  ExecutiveBase& operator=(const ExecutiveBase&) = delete;

  // Fixed after construction; any thread. Values per command: the DOFs (pose: 7).
  int dofs() const noexcept;
  // The limits in force (configured, with the derived ones filled in).
  const Limits& limits() const noexcept;
  int primitive_count() const noexcept;  // the loaded primitives, indices 0 .. count - 1
  int find_primitive(std::string_view name) const noexcept;  // -1 if none
  // Names and summaries of loaded (and installed) primitives.
  const std::string& primitive_name(int index) const;
  Summary summary(int index) const;
  std::int64_t period_ns() const noexcept;
  const ExecutiveOptions& options() const noexcept;
  // Pose primitives: commands carry 7 values (x, y, z, qw, qx, qy, qz), lcmt_pose_target.
  bool pose_mode() const noexcept;
  // Generalized primitives (joint mode); nullptr when the mode has none (pose mode).
  PrimitiveSlots* slots() noexcept;

  // The command thread's side of the commands (one producer): STOP and PAUSE out of band,
  // the rest queued (command_inbox.hpp). submit() routes a command: false only when a queued
  // kind finds the queue full; a halt is never refused.
  CommandInbox& inbox() noexcept { return inbox_; }
  bool submit(const Command& command) noexcept {
    if (command.kind == CommandKind::kStop || command.kind == CommandKind::kPause) {
      inbox_.halt(command);
      return true;
    }
    return inbox_.push(command);
  }
  // Any one thread: the supervisor's brake at the limits to rest, then a hold until a START
  // (when a STOP along the path is not at rest within counters().stop_time).
  void request_brake() noexcept { inbox_.request_brake(); }
  // The consumer side of outcomes belongs to one command thread.
  OutcomeQueue& outcomes() noexcept;

  // Tick thread. begin() puts tick 0 at origin (monotonic ns, and its utime); the first
  // deadline is origin + period.
  void begin(std::int64_t origin_ns, std::int64_t origin_utime) noexcept;
  // One wake-up at `now`: applies the queued commands at the last tick's time, integrates up
  // to the tick whose time has come (skipping the setpoints of missed ticks, so there is no
  // burst), publishes that tick's setpoint and returns the next deadline. A wake-up before the
  // next deadline does nothing.
  std::int64_t tick(std::int64_t now) noexcept;
  // Records wake-up latency and compute time, counts an overrun past `next_deadline`.
  void record_timing(std::int64_t latency_ns, std::int64_t compute_ns, std::int64_t end,
                     std::int64_t next_deadline) noexcept;
  // Sleeps to each deadline and ticks until `stop` is set (after begin()).
  void run(Clock& clock, const std::atomic<bool>& stop) noexcept;
  // On the driver's clock (docs/daemon.md, "With a KUKA iiwa / Franka Panda driver"): one wake-up
  // for `cycles` of the driver's periods (its statuses since the last one, >= 1), each one period
  // of the motion, that tick's setpoint published; the tick number counts periods, not wall time.
  // `driver_period_ns` (DriverClock::measured_period, 0: unknown) shorter than
  // kDriverPeriodTolerance periods: the motion would run faster than the driver's time allows
  // for the period it was configured for (a 1 kHz FRI with rate 200): nothing starts, a motion
  // stops along the path, and the status says "the driver's status period".
  void tick_cycles(std::int64_t now, std::int64_t cycles,
                   std::int64_t driver_period_ns = 0) noexcept;
  static constexpr double kDriverPeriodTolerance = 0.8;
  // Waits for the driver's statuses and ticks once per wake-up until `stop` is set (after
  // begin()). One tick per status while the driver's measured period (DriverClock) is not
  // shorter than kDriverPeriodTolerance periods; until it is measured, and when it is shorter,
  // the motion never runs ahead of the wall clock: a status that comes earlier than 0.9 periods
  // after the last tick's time waits for it, and a wake-up integrates at most the periods that
  // have passed. A driver that pauses
  // pauses the motion; while no status comes within the robot loop's state_timeout and a
  // period, it ticks on its own clock every period, so that the stale state stops the motion
  // as it does on the daemon's own clock.
  void run_on_driver(Clock& clock, DriverClock& driver, const std::atomic<bool>& stop) noexcept;

  // LCM thread (one producer): the newest validated robot state (taken by the robot loop;
  // without one, nothing reads it), and "a command message arrived" (for commander_timeout),
  // both at monotonic `now_ns`. Wait-free.
  void submit_robot_state(const RobotState& state) noexcept;
  void note_command(std::int64_t now_ns) noexcept;

  // Any thread.
  ExecutiveCounters counters() const noexcept;
  RobotLoopReport robot_report() const noexcept;
  const TimingWindow& compute_window() const noexcept;
  const TimingWindow& latency_window() const noexcept;
  const TimingHistogram& compute_histogram() const noexcept;
  const TimingHistogram& latency_histogram() const noexcept;

 protected:
  // Made and destroyed as an Executive or a PoseExecutive (never deleted through this type).
  ExecutiveBase();
  ~ExecutiveBase();
  void attach(std::unique_ptr<Core> core) noexcept;
  Core& core() noexcept { return *core_; }
  const Core& core() const noexcept { return *core_; }
  CommandInbox inbox_;

 private:
  std::unique_ptr<Core> core_;
};

// Joint mode: one Stepper per primitive, per-DOF limits, the robot loop, approach moves to an
// explicit start position, goal shaping and generalized primitives (executive/src/joint_mode.cpp).
class Executive final : public ExecutiveBase, public PrimitiveSlots {
 public:
  // Builds one Stepper per primitive. Throws aldmp::Error for no primitives, primitives with
  // different numbers of degrees of freedom or duplicate names, more than kMaxCommandDofs
  // degrees of freedom, bad options or limits, or an initial position outside the limits.
  Executive(std::vector<Primitive> primitives, const ExecutiveOptions& options, SetpointSink& sink);
  ~Executive();

  // Loaded primitives, and (command thread only) installed ones, indices count, count + 1.
  const Primitive& primitive(int index) const;
  int install(Primitive primitive) override;
  void abandon(int index) noexcept override;
};

}  // namespace aldmp
