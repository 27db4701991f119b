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

namespace aldmp {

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
  Integrator integrator = Integrator::kErk;
  int erk_order = 4;                 // 2..8 (ARKODE's default table of that order)
  double cvode_relative_tolerance = 1e-8;
  double cvode_absolute_tolerance = 1e-10;
  AccelerationSource acceleration = AccelerationSource::kChainRule;
  // AL-DMP: ramp of the speed scale from 0 when a motion starts from rest, so that ydot
  // starts at exactly 0 (z0 = L y'(0) is not 0, Eq. 32). The motion lags by half of it.
  double start_ramp_time = 0.01;  // [s]
  // Ramp for pause, resume, stop and speed-scale changes (cubic, C1 in the speed scale).
  double speed_ramp_time = 0.2;  // [s]
  // First-order filter of goal changes, so that the acceleration stays continuous; 0 = step.
  double goal_time_constant = 0.05;  // [s]
  // The motion counts as finished when |y - g| and T |ydot| are below this fraction of L
  // (of |g - y0| + 1e-9 for a standard DMP).
  double finish_tolerance = 1e-6;
};

enum class MotionState : std::uint8_t {
  kIdle,      // holding a position, zero velocity
  kRunning,   // following the primitive
  kPaused,    // speed scale ramped to zero; resume continues on the same path
  kSettling,  // past the end of the path, converging to g (Section IV-B)
  kFinished,  // at the goal within finish_tolerance (still integrating, goal changes work)
};

enum class CommandResult : std::uint8_t {
  kAccepted,
  kNonFinite,       // NaN or Inf in the arguments
  kOutOfRange,      // a phase outside (0, 1], arc length outside [0, L], speed scale < 0
  kNotApplicable,   // e.g. resume when not paused, goal when idle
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
  double time = 0.0;        // [s] since the stepper was made (tick * period)
  std::uint64_t tick = 0;
  MotionState state = MotionState::kIdle;
  double phase = 1.0;       // x
  double arc_length = 0.0;  // s
  double arc_speed = 0.0;   // sdot as executed (speed scale included)
  double speed_scale = 0.0; // k as executed (ramps included)
  Eigen::VectorXd position;
  Eigen::VectorXd velocity;
  Eigen::VectorXd acceleration;
};

class Stepper {
 public:
  // Allocates and warms up the integrator. Starts idle, holding the primitive's start.
  Stepper(Primitive primitive, StepperOptions options = {});
  ~Stepper();
  Stepper(const Stepper&) = delete;
  Stepper& operator=(const Stepper&) = delete;

  const Primitive& primitive() const noexcept;
  const StepperOptions& options() const noexcept;
  // A setpoint sized for this primitive (allocates; call outside the tick).
  Setpoint make_setpoint() const;

  // Commands. Each takes effect at the current time (the last tick) and keeps position and
  // velocity continuous. Arrays hold dofs() values; nullptr means "keep".
  // start: begin at phase 1 from `position` (nullptr: the current setpoint) moving with
  // `velocity` (nullptr: the current setpoint velocity), towards `goal` (nullptr: the
  // primitive's goal), ramping up to the commanded speed scale (1 unless set_speed_scale()).
  // From rest the speed scale ramps from 0 (ydot starts at exactly 0); from a moving state it
  // starts at the value that keeps |ydot| and ramps to the commanded one.
  CommandResult start(const double* position, const double* velocity,
                      const double* goal) noexcept;
  CommandResult set_goal(const double* goal) noexcept;
  // Multiplies sdot; the path stays. Persists across motions (like a speed override).
  CommandResult set_speed_scale(double scale) noexcept;
  CommandResult pause() noexcept;
  CommandResult resume() noexcept;
  CommandResult stop() noexcept;  // decelerate along the path, then idle
  // Seek: the speed scale ramps to 0 (like pause), the phase jumps while nothing moves, and the
  // speed ramps back up (unless paused): position, velocity and acceleration stay continuous.
  // The attractor then joins the path at the new phase from wherever the robot is.
  CommandResult seek_phase(double phase) noexcept;
  CommandResult seek_arc_length(double arc_length) noexcept;
  // Re-synchronize with a measured state (after a push or a collision) keeping the phase: the
  // attractor of Eqs. (35)-(36) then brings the motion back to the path. Not while idle. While
  // (nearly) stopped, below 5 % of the commanded speed, the measured velocity is dropped (it
  // would be amplified when the speed ramps back up); an AL-DMP's z is bounded by 2 L.
  CommandResult reset_state(const double* position, const double* velocity) noexcept;
  // Hold `position` at rest (idle), e.g. at start-up from the robot's measured position.
  CommandResult hold(const double* position) noexcept;
  // Cap the speed scale (>= 0, Inf = none) from outside, e.g. for velocity limits. The cap
  // bounds k from the next tick on: lowering it below the current k steps the velocity (the
  // executive lowers it at once where a velocity limit demands, and raises it only within the
  // acceleration budget).
  CommandResult set_speed_cap(double cap) noexcept;

  // Advances exactly one period and writes the setpoint at the new time.
  StepResult step(Setpoint& out) noexcept;

  MotionState state() const noexcept;
  double time() const noexcept;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace aldmp
