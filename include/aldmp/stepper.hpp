#pragma once
// Time-domain execution of a primitive, one control period per call (Eqs. 35-38 for the
// AL-DMP, Eqs. 1-5 for the standard DMP), integrated with SUNDIALS.
//
// Real-time contract: the constructor allocates everything; every other member is noexcept and
// allocation-free, takes no lock, and reports through return codes.
#include <cstdint>
#include <memory>

#include <Eigen/Core>

#include "aldmp/primitive.hpp"
#include "aldmp/spatial_scaling.hpp"

namespace aldmp {

namespace detail {
struct StepperAccess;  // the tests' view of the internal state (src/stepper/motion.hpp)
}  // namespace detail

enum class Integrator : std::uint8_t {
  kErk,    // ARKODE ERKStep, fixed step = one period (default: deterministic cost per tick)
  kCvode,  // CVODE Adams with a fixed-point solver, adaptive inside the period
};

// Where the arc-length acceleration sddot of Eq. (38) comes from.
enum class AccelerationSource : std::uint8_t {
  kChainRule,      // d/dt of the executed speed (Eq. 25 through Eq. 37): exactly d(ydot)/dt
  kFittedProfile,  // the fitted profile of Eq. (27), as in the paper
};

struct StepperOptions {
  double period = 1e-3;  // control period [s]
  // Similarity scaling: turn and scale only the first spatial_dofs DOFs (0: all); the
  // PoseStepper's chart sets 3, the position.
  int spatial_dofs = 0;
  Integrator integrator = Integrator::kErk;
  int erk_order = 4;  // 2..8 (ARKODE's default table of that order)
  double cvode_relative_tolerance = 1e-8;
  double cvode_absolute_tolerance = 1e-10;
  AccelerationSource acceleration = AccelerationSource::kChainRule;
  // AL-DMP: ramp of the speed scale from 0 when a motion starts from rest, so that ydot
  // starts at exactly 0 (z0 = L y'(0) is not 0, Eq. 32). The motion lags by half of it, which
  // the fit accounts for (FitOptions::start_ramp_time, both timings).
  double start_ramp_time = 0.01;  // [s]
  // Ramp for pause, resume, stop, cap and speed-scale changes (cubic, C1 in the speed scale);
  // the shortest one: longer where the ramp's k' ydot / k would exceed acceleration_bound.
  double speed_ramp_time = 0.2;  // [s]
  // Critically damped (C1) filter of goal changes, so that acceleration and jerk stay
  // continuous; the shortest time constant (longer for far goals, see set_goal()); 0 = step.
  double goal_time_constant = 0.05;  // [s]
  // The motion counts as finished when |y - g| and T |ydot| are below this fraction of L
  // (of |g - y0| + 1e-9 for a standard DMP).
  double finish_tolerance = 1e-6;
  // Per-DOF bounds that shape transitions (units of the DOF per s and per s^2). Empty: the
  // primitive's own peaks |v_j|, |a_j| at speed scale 1 (Stepper::peak_velocity(),
  // peak_acceleration()). A transition (seek, restart, re-sync, the switch at the end of the
  // path, a speed change, a goal change) adds at most acceleration_bound_j to |a_j| on top of
  // the decaying acceleration mismatch at the moment of the command; see "Motion state
  // machine" in docs/design.md for the exact statement. The executive fills them from its
  // limits. Sizes: 0 or dofs, entries > 0 and finite.
  Eigen::VectorXd velocity_bound;
  Eigen::VectorXd acceleration_bound;
  // Shortest blend of a position/velocity offset (seek, restart, re-sync) [s]; longer when the
  // offset is large: T = max(blend_min_time, T_a, T_v) with T_a, T_v from the bounds above.
  double blend_min_time = 0.05;
  // Blend of an acceleration mismatch alone (a quintic over this time, at most that of the
  // position/velocity blend): the mismatch decays from its value to 0 [s].
  double acceleration_blend_time = 0.1;
};

// The state reported with every setpoint (on the wire: keep the numbers).
enum class MotionState : std::uint8_t {
  kIdle = 0,      // holding a position, zero velocity
  kRunning = 1,   // following the primitive (also while starting, resuming or pausing)
  kPaused = 2,    // speed scale at zero and at rest; resume continues on the same path
  kSettling = 3,  // past the end of the path, converging to g (Section IV-B)
  kFinished = 4,  // at the goal within finish_tolerance (still integrating, goal changes work)
  kStopping = 5,  // decelerating along the path; idle once at rest
  kApproaching =
      6,  // reserved for the executive (moving to a primitive's start); never a Stepper's
};

enum class CommandResult : std::uint8_t {
  kAccepted,
  kNonFinite,      // NaN or Inf in the arguments
  kOutOfRange,     // a phase outside (0, 1], arc length outside [0, L], speed scale < 0
  kNotApplicable,  // e.g. resume when not paused, goal when idle
};

enum class StepResult : std::uint8_t {
  kOk,
  kSolverFailure,  // the integrator reported an error: the setpoint holds the last position
  kNonFinite,      // the state became non-finite: the setpoint holds the last position
  kBadSetpoint,    // the setpoint was not made by make_setpoint() (wrong sizes); nothing done
};

const char* to_string(MotionState state) noexcept;
const char* to_string(CommandResult result) noexcept;

struct Setpoint {
  double time = 0.0;  // [s] since the stepper was made (tick * period)
  std::uint64_t tick = 0;
  MotionState state = MotionState::kIdle;
  double phase = 1.0;             // x
  double arc_length = 0.0;        // s
  double arc_speed = 0.0;         // sdot as executed (speed scale included)
  double speed_scale = 0.0;       // k as executed (ramps included)
  double speed_scale_rate = 0.0;  // dk/dt as executed [1/s] (the executive's cap needs it)
  Eigen::VectorXd position;
  Eigen::VectorXd velocity;
  Eigen::VectorXd acceleration;
  // The nominal motion along the path, without the blended offsets of seeks and restarts
  // (zero at rest): what the executive's speed cap reads (empty: not provided).
  Eigen::VectorXd path_velocity;
  Eigen::VectorXd path_acceleration;
};

class Stepper {
 public:
  // Allocates and warms up the integrator. Starts idle, holding the primitive's start.
  Stepper(Primitive primitive, StepperOptions options = {});
  ~Stepper();
  Stepper(const Stepper&) = delete;
  Stepper& operator=(const Stepper&) = delete;

  const Primitive& primitive() const noexcept;
  // How the shape follows a new start and goal (its S, its guards; spatial_scaling.hpp).
  const SpatialScaling& spatial_scaling() const noexcept;
  const StepperOptions& options() const noexcept;
  // A setpoint sized for this primitive (allocates; call outside the tick).
  Setpoint make_setpoint() const;

  // The primitive's own peaks |v_j| and |a_j| over a run at speed scale 1 (start at rest,
  // path, the first part of the settling), computed in the constructor from the reference
  // table (Eqs. 9-11 integrated in u = s / L, or Eqs. 1-2 in u = t / tau), with the executed
  // speed of Eq. (25) and its chain-rule derivative for the AL-DMP (Eqs. 28-29).
  const Eigen::VectorXd& peak_velocity() const noexcept;
  const Eigen::VectorXd& peak_acceleration() const noexcept;
  // The bounds in use (the options' or, where empty, the peaks above; floored at 1e-3 of the
  // largest entry so that a DOF that does not move still gets finite blend times).
  const Eigen::VectorXd& velocity_bound() const noexcept;
  const Eigen::VectorXd& acceleration_bound() const noexcept;
  // How long the offsets of seeks, restarts and re-syncs still blend (0 when none does): a stop
  // or pause comes to rest no earlier (the move to the path of a seek made at rest ends first).
  double blend_time_left() const noexcept;
  // SUNDIALS errors seen since construction (counted by a silent handler, never printed).
  long solver_errors() const noexcept;

  // Commands. Each takes effect at the current time (the last tick) and keeps position,
  // velocity and acceleration continuous, except where noted (reset_state and hold re-sync to
  // a measurement; a speed cap below the executed speed steps the velocity, as a limit
  // demands). Arrays hold dofs() values; nullptr means "keep". The outcome of every command in
  // every state: see "Motion state machine" at the end of this header.
  // start: begin at phase 1 from `position` (nullptr: the current setpoint) moving with
  // `velocity` (nullptr: the current setpoint velocity), towards `goal` (nullptr: the
  // primitive's goal), ramping up to the commanded speed scale (1 unless set_speed_scale()).
  // From rest the AL-DMP's speed scale ramps from 0 (ydot starts at exactly 0). From a moving
  // state the part of the velocity along the path's start tangent becomes the entry arc speed
  // (blended into the primitive's own), and what remains (the velocity across the tangent; all
  // of it for a standard DMP, whose nominal starts from rest) is an offset that a quintic blends
  // out within the bounds; the acceleration at the command is blended out the same way.
  // `acceleration` (nullptr: this stepper's current one) is the acceleration the robot has at
  // the command: give it when another stepper made the last setpoint (a primitive switch).
  CommandResult start(const double* position, const double* velocity, const double* goal,
                      const double* acceleration = nullptr) noexcept;
  // A first-order goal filter, time constant max(goal_time_constant, sqrt(|dg_j| / A_j)) so that
  // far goals stay within the acceleration bound A. Not while idle.
  CommandResult set_goal(const double* goal) noexcept;
  // Multiplies sdot; the path stays. Persists across motions (like a speed override). Changes
  // ramp (cubic, C1) over max(speed_ramp_time, 1.5 |dk| max_j peak_v_j / A_j).
  CommandResult set_speed_scale(double scale) noexcept;
  // Pause: ramp to 0; idempotent while pausing or paused. Resume: from pausing or paused, ramp
  // back to the speed scale; paused off the path (a seek while paused), first the move to the
  // path at rest, the ramp from where it ends. Both ramps are planned along the profile: |a_j|
  // within 1.02 of the larger of acceleration_bound_j and the motion's own peak at the ramp's
  // top speed scale (docs/design.md, "Pauses and resumes along the profile").
  CommandResult pause() noexcept;
  CommandResult resume() noexcept;
  CommandResult stop() noexcept;  // decelerate along the path, then idle; idempotent
  // Seek: the nominal state jumps to the path at the new phase (position and z of the
  // reference table, transformed to this motion's start and goal), and the difference to what
  // was published (position, velocity, acceleration) is an offset blended out by a quintic
  // within the bounds: nothing jumps and the stiff attractor does not pull. From a moving state
  // (but a tiny seek, whose offset blends out within blend_min_time adding at most 5 % of the
  // bounds) the seek goes through rest: a pause along the path, the jump at rest, the move to
  // the path at rest, the resume. While paused the offset is held (the robot stays at rest)
  // until resume; the state stays paused. With
  // time-phase timing the timing clock moves to the earliest time at which the fitted timing
  // is within 1e-4 L of that arc length (a seek into a dwell repeats the dwell), so the rest
  // of the motion keeps the demonstration's timing; reset_state keeps both phases.
  CommandResult seek_phase(double phase) noexcept;
  CommandResult seek_arc_length(double arc_length) noexcept;
  // Re-synchronize with a measured state (after a push or a collision) keeping the phase: the
  // published state becomes the measurement and the difference to the nominal motion is
  // blended out (as for a seek). Not while idle. While (nearly) stopped, i.e. an executed speed
  // scale below max(0.02, 5 % of the planned one), the measured velocity is dropped (noise);
  // otherwise it is clamped to peak_v_j max(1, k) + V_j. Never amplified.
  CommandResult reset_state(const double* position, const double* velocity) noexcept;
  // Hold `position` at rest (idle), e.g. at start-up from the robot's measured position. A hard
  // re-sync: from a moving state the velocity steps to 0.
  CommandResult hold(const double* position) noexcept;
  // Cap the speed scale (>= 0, Inf = none) from outside, e.g. for velocity limits. A cap below
  // the executed k takes effect at once (the velocity steps by what the limit demands; the
  // acceleration step is blended out); otherwise the executed k is re-planned C1 towards
  // min(speed scale, cap), so raising the cap (even to Inf) ramps like a speed change and a
  // ramp never runs into the cap. Changing only the cap never re-initializes the integrator.
  CommandResult set_speed_cap(double cap) noexcept;
  // Urgent speed ramps (the executive's phase stopping for a held robot): while set, every
  // speed ramp (speed scale, pause, stop, cap) may add up to acceleration[j] to |a_j| instead of
  // acceleration_bound_j and lasts as long as that needs (two periods at least) instead of at
  // least speed_ramp_time; a ramp under way is re-planned at once from its k and k' (C1).
  // nullptr: back to the bounds (a ramp under way is kept). start and hold clear it. Entries
  // > 0 and finite (kNonFinite, kOutOfRange otherwise, nothing changed).
  CommandResult set_urgent_ramps(const double* acceleration) noexcept;

  // Look-ahead of limits (docs/design.md, "Timing", limits ahead). set_planning_limits (allocates;
  // call outside the tick; empty vectors switch it off) gives per-DOF |v_j| <= V_j and
  // |a_j| <= A_j; the stepper tabulates, along the primitive's own profile at speed scale 1
  // (v_1, a_1), the largest speed scale within them, min_j(V_j / |v_1j|, sqrt(A_j / |a_1j|)).
  // speed_limit_ahead() is the smallest of those over the stretch of the path that the motion
  // covers at its speed scale within one full speed ramp from now (the time a ramp to rest takes,
  // plus two ticks) is, every tick, a target of the speed ramp (never a cap): k is lowered by
  // C1 ramps before the motion gets where it must be slower, instead of stepped there, and
  // raised again after. Inf when off, at rest, paused or beyond the path. O(1), allocation-free.
  // For the primitive's own start and goal; a moved goal changes the motion's accelerations, which
  // a reactive cap has to cover.
  void set_planning_limits(const Eigen::VectorXd& velocity, const Eigen::VectorXd& acceleration);
  double speed_limit_ahead() const noexcept;

  // Advances exactly one period and writes the setpoint at the new time.
  StepResult step(Setpoint& out) noexcept;

  MotionState state() const noexcept;
  double time() const noexcept;

 private:
  friend struct detail::StepperAccess;
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Motion state machine: the outcome of every command in every state is the table
// detail::kTransitions in src/stepper/motion.hpp, shown with the internal states, what each
// reports and the automatic transitions in docs/design.md ("Motion state machine"), which a test
// checks against the code. Bad arguments are refused first in every state.
//
// Bounds (per DOF j; peak_* the own peaks, A, V the bounds in use, k the largest speed scale
// commanded): every command sequence keeps position, velocity and acceleration continuous,
// except the documented re-syncs (reset_state, hold, a cap below the executed speed, a
// solver failure) and a standard DMP started from rest (Eq. 1 at t = 0). Each transition adds
// at most A_j to |a_j| (blends: 5.77 |dp| / T^2 + 3.95 |dv| / T <= A_j; speed ramps:
// 1.5 |dk| |v_unit| / T <= A_j; goal filter: |dg| / T_g^2 <= A_j; settle switch:
// alpha_z beta_z |g - y| / tau_s^2 <= A_j; entry speed of a restart: alpha_z beta_z |D| sdot^2 /
// L^2 <= A_j) plus the acceleration it had at the command, which decays within
// acceleration_blend_time. tests/core/test_stepper_properties.cpp checks, over random command
// sequences through both kinds, |a_j| <= 2 peak_a_j max(1, k)^2 + 3 A_j and
// |v_j| <= 2 peak_v_j max(1, k) + 2 V_j on every tick, and the trapezoid agreement of
// position, velocity and acceleration within h^2 / 12 of the motion's jerk and snap.

}  // namespace aldmp
