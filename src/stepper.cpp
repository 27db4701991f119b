#include "aldmp/stepper.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "aldmp/error.hpp"
#include "aldmp/path.hpp"
#include "ode_solver.hpp"

namespace aldmp {

const char* to_string(MotionState state) noexcept {
  switch (state) {
    case MotionState::kIdle: return "idle";
    case MotionState::kRunning: return "running";
    case MotionState::kPaused: return "paused";
    case MotionState::kSettling: return "settling";
    case MotionState::kFinished: return "finished";
  }
  return "unknown";
}

const char* to_string(CommandResult result) noexcept {
  switch (result) {
    case CommandResult::kAccepted: return "accepted";
    case CommandResult::kNonFinite: return "non-finite value";
    case CommandResult::kOutOfRange: return "out of range";
    case CommandResult::kNotApplicable: return "not applicable in this state";
  }
  return "unknown";
}

namespace {

// Cubic Hermite ramp of the speed scale from (k0, k0') at t0 to (k1, 0) at t0 + duration:
// C1, so the acceleration of Eq. (38) stays continuous when the speed changes.
struct Ramp {
  double t0 = 0.0;
  double duration = 0.0;
  double k0 = 0.0;
  double slope0 = 0.0;
  double k1 = 0.0;

  bool done(double t) const noexcept { return duration <= 0.0 || t >= t0 + duration; }
  void evaluate(double t, double& k, double& slope) const noexcept {
    if (done(t)) {
      k = k1;
      slope = 0.0;
      return;
    }
    const double u = std::max(0.0, (t - t0) / duration);
    const double u2 = u * u;
    const double u3 = u2 * u;
    k = (2 * u3 - 3 * u2 + 1) * k0 + (u3 - 2 * u2 + u) * duration * slope0 + (3 * u2 - 2 * u3) * k1;
    slope = ((6 * u2 - 6 * u) * k0 + (6 * u2 - 6 * u) * -k1) / duration +
            (3 * u2 - 4 * u + 1) * slope0;
    if (k < 0.0) {  // only after a retarget while already decelerating fast
      k = 0.0;
      slope = 0.0;
    }
  }
};

enum class Mode : std::uint8_t { kIdle, kPath, kSettle };

}  // namespace

struct Stepper::Impl {
  Primitive primitive;
  StepperOptions options;
  int dofs;
  int basis_count;
  bool arc_length_model;
  // Constants of the model.
  double length, duration, alpha_z, beta_z, alpha_x, end_phase;
  double speed_reference, accel_reference, speed_floor, envelope_width, settle_tau;
  std::vector<double> weights;  // dofs x N, row-major
  const double* speed_weights;
  const double* accel_weights;
  // Path tangent y'(s) sampled uniformly in s (AL-DMP), for seeks from rest.
  std::vector<double> tangent_table;
  int tangent_samples = 0;

  // Commanded motion.
  Mode mode = Mode::kIdle;
  bool paused = false;
  bool stopping = false;
  bool finished = false;
  bool seek_pending = false;   // a seek waits for the speed ramp to reach 0
  bool resume_after_seek = false;
  double seek_target = 1.0;
  double speed_target = 1.0;   // the commanded speed scale (kept while paused)
  // A start from a moving state (AL-DMP): the executed arc speed blends from the measured one,
  // sdot = (1 - b) entry_speed + b k sdot(x), b ramping 0 -> 1, so |ydot| stays between the
  // entry speed and the primitive's own (a speed scale |v| / sdot(1) would multiply the much
  // larger sdot further along the path).
  Ramp blend{0.0, 0.0, 1.0, 0.0, 1.0};
  double entry_speed = 0.0;
  double speed_cap = std::numeric_limits<double>::infinity();
  Ramp ramp;
  std::vector<double> run_start;   // y0 of the running motion (Eq. 3 scaling)
  std::vector<double> goal_from;   // goal filter: g(t) = to + (from - to) exp(-(t - t0)/T_g)
  std::vector<double> goal_to;
  double goal_t0 = 0.0;
  std::vector<double> hold_position;

  // Integration.
  detail::OdeSolver solver;
  bool dirty = true;
  std::uint64_t tick = 0;
  double time = 0.0;
  double chord_length = 0.0;  // arc length of a standard DMP, accumulated per tick
  std::vector<double> phi, dphi, derivative, goal_now, last_position, last_velocity;

  Impl(Primitive p, const StepperOptions& o);

  double period() const noexcept { return options.period; }

  void speed_scale_at(double t, double& k, double& slope) const noexcept {
    ramp.evaluate(t, k, slope);
    if (k > speed_cap) {
      k = speed_cap;
      slope = 0.0;
    }
  }

  void goal_at(double t, double* g) const noexcept {
    const double tc = options.goal_time_constant;
    const double decay = tc > 0.0 ? std::exp(-std::max(0.0, t - goal_t0) / tc) : 0.0;
    for (int j = 0; j < dofs; ++j) g[j] = goal_to[j] + (goal_from[j] - goal_to[j]) * decay;
  }

  // Eq. (25) with the floor, its phase derivative, and the fitted Eq. (27).
  double executed_speed_at(const BasisSpan& span, double x, double* derivative_x) noexcept {
    const double fitted =
        speed_reference * (1.0 + Basis::dot(span, phi.data(), speed_weights));
    const double fitted_slope =
        derivative_x != nullptr ? speed_reference * Basis::dot(span, dphi.data(), speed_weights)
                                : 0.0;
    const ExecutedSpeed e = executed_speed(fitted, fitted_slope, x, alpha_x, length,
                                           envelope_width, speed_floor);
    if (derivative_x != nullptr) *derivative_x = e.slope_x;
    return e.speed;
  }

  // The right-hand side of Eqs. (35)-(37) (AL-DMP), (1)-(2),(5) (DMP) or (39)-(40) (settle).
  // Also returns the common time factor (sdot / L, 1 / tau) and its time derivative.
  void rhs(double t, const double* y, double* ydot, double* factor_out,
           double* factor_rate_out, bool with_rate) noexcept {
    const double* position = y;
    const double* z = y + dofs;
    const double x = y[2 * dofs];
    double* position_rate = ydot;
    double* z_rate = ydot + dofs;
    if (mode == Mode::kIdle) {
      for (int i = 0; i < 2 * dofs + 1; ++i) ydot[i] = 0.0;
      if (factor_out) *factor_out = 0.0;
      if (factor_rate_out) *factor_rate_out = 0.0;
      return;
    }
    double k = 0.0;
    double k_rate = 0.0;
    speed_scale_at(t, k, k_rate);
    double* g = goal_now.data();
    goal_at(t, g);
    double factor = 0.0;
    double factor_rate = 0.0;
    bool forcing = true;
    BasisSpan span{};
    if (mode == Mode::kSettle) {
      factor = k / settle_tau;
      factor_rate = k_rate / settle_tau;
      forcing = false;
      ydot[2 * dofs] = 0.0;
    } else if (arc_length_model) {
      span = primitive.basis().evaluate(x, phi.data(), with_rate ? dphi.data() : nullptr);
      double speed_slope = 0.0;
      const double speed = executed_speed_at(span, x, with_rate ? &speed_slope : nullptr);
      double b = 1.0;
      double b_rate = 0.0;
      blend.evaluate(t, b, b_rate);
      const double executed = (1.0 - b) * entry_speed + b * k * speed;
      factor = executed / length;                      // sdot / L in Eqs. (35)-(37)
      ydot[2 * dofs] = -factor * alpha_x * x;          // Eq. (37)
      if (with_rate) {
        double own_rate = 0.0;                         // d(k sdot(x))/dt
        if (options.acceleration == AccelerationSource::kChainRule) {
          own_rate = k_rate * speed + k * speed_slope * ydot[2 * dofs];
        } else {
          own_rate = k_rate * speed +
                     k * k * accel_reference * Basis::dot(span, phi.data(), accel_weights);
        }
        const double sddot = b_rate * (k * speed - entry_speed) + b * own_rate;
        factor_rate = sddot / length;
      }
    } else {
      span = primitive.basis().evaluate(x, phi.data());
      factor = k / duration;                           // 1 / tau in Eqs. (1), (2), (5)
      factor_rate = k_rate / duration;
      ydot[2 * dofs] = -factor * alpha_x * x;          // Eq. (5)
    }
    const bool offset_scaling = primitive.data().scaling == ForcingScaling::kGoalOffset;
    for (int j = 0; j < dofs; ++j) {
      double f = 0.0;
      if (forcing) {
        f = Basis::dot(span, phi.data(), weights.data() + j * basis_count);  // Eq. (3)
        if (offset_scaling) f *= g[j] - run_start[j];
      }
      // Eq. (35) / (1): L zdot = sdot (alpha_z (beta_z (g - y) - z) + F)
      z_rate[j] = factor * (alpha_z * (beta_z * (g[j] - position[j]) - z[j]) + f);
      position_rate[j] = factor * z[j];  // Eq. (36) / (2)
    }
    if (factor_out) *factor_out = factor;
    if (factor_rate_out) *factor_rate_out = factor_rate;
  }

  static void rhs_callback(double t, const double* y, double* ydot, void* self) noexcept {
    static_cast<Impl*>(self)->rhs(t, y, ydot, nullptr, nullptr, false);
  }

  // Arc length of the AL-DMP from the phase (Eq. 12).
  double arc_length_of(double x) const noexcept { return -length * std::log(x) / alpha_x; }

  // Path tangent y'(s) at the arc length s, scaled like Eq. (3) for the running motion.
  void tangent_at(double s, double* out) const noexcept {
    const double u = std::clamp(s / length, 0.0, 1.0) * (tangent_samples - 1);
    const int i = std::min(static_cast<int>(u), tangent_samples - 2);
    const double w = u - i;
    for (int j = 0; j < dofs; ++j) {
      out[j] = (1 - w) * tangent_table[i * dofs + j] + w * tangent_table[(i + 1) * dofs + j];
    }
    scale_like_forcing(out);
  }

  void scale_like_forcing(double* vector) const noexcept {
    if (primitive.data().scaling != ForcingScaling::kGoalOffset) return;
    const PrimitiveData& d = primitive.data();
    for (int j = 0; j < dofs; ++j) {
      vector[j] *= (goal_to[j] - run_start[j]) / (d.goal[j] - d.start[j]);
    }
  }

  // The executed sdot / L (AL-DMP path) or 1 / tau, at the current state, with k = 1.
  double unit_factor(double x) noexcept {
    if (mode == Mode::kSettle) return 1.0 / settle_tau;
    if (!arc_length_model) return 1.0 / duration;
    const BasisSpan span = primitive.basis().evaluate(x, phi.data());
    return executed_speed_at(span, x, nullptr) / length;
  }

  void start_ramp(double k1, double duration_s) noexcept {
    double k = 0.0;
    double slope = 0.0;
    ramp.evaluate(time, k, slope);
    ramp = Ramp{time, duration_s, k, slope, k1};
  }

  bool all_finite(const double* values, int count) const noexcept {
    for (int i = 0; i < count; ++i) {
      if (!std::isfinite(values[i])) return false;
    }
    return true;
  }

  void enter_hold(const double* position) noexcept {
    mode = Mode::kIdle;
    paused = stopping = finished = seek_pending = false;
    ramp = Ramp{time, 0.0, 0.0, 0.0, 0.0};
    for (int j = 0; j < dofs; ++j) {
      hold_position[j] = position[j];
      last_position[j] = position[j];
      last_velocity[j] = 0.0;
    }
  }

  // Performs a pending seek once the speed scale is 0 (nothing moves): the phase jumps, z takes
  // the path direction there (the velocity is 0 whatever z is), and the speed ramps back up.
  void apply_pending_seek() noexcept {
    if (!seek_pending || !ramp.done(time) || ramp.k1 != 0.0) return;
    double* y = solver.state();
    if (arc_length_model) {
      mode = Mode::kPath;
      tangent_at(arc_length_of(seek_target), y + dofs);  // z = L y'(s)
      for (int j = 0; j < dofs; ++j) y[dofs + j] *= length;
    }
    y[2 * dofs] = seek_target;
    seek_pending = false;
    finished = false;
    if (resume_after_seek) {
      paused = false;
      start_ramp(speed_target, options.speed_ramp_time);
    }
    dirty = true;
  }

  MotionState state() const noexcept {
    if (mode == Mode::kIdle) return MotionState::kIdle;
    if (paused && ramp.done(time)) return MotionState::kPaused;
    if (mode == Mode::kSettle) return finished ? MotionState::kFinished : MotionState::kSettling;
    if (!arc_length_model && solver.state()[2 * dofs] < end_phase) {
      return finished ? MotionState::kFinished : MotionState::kSettling;
    }
    return MotionState::kRunning;
  }
};

Stepper::Impl::Impl(Primitive p, const StepperOptions& o)
    : primitive(std::move(p)),
      options(o),
      dofs(primitive.dofs()),
      basis_count(primitive.basis_count()),
      arc_length_model(primitive.kind() == Kind::kAlDmp),
      solver(2 * primitive.dofs() + 1, &Impl::rhs_callback, this, o.integrator, o.period,
             o.erk_order, o.cvode_relative_tolerance, o.cvode_absolute_tolerance) {
  const PrimitiveData& d = primitive.data();
  length = d.length;
  duration = d.duration;
  alpha_z = d.gains.alpha_z;
  beta_z = d.gains.beta_z;
  alpha_x = d.gains.alpha_x;
  end_phase = primitive.end_phase();
  speed_reference = d.speed_reference;
  accel_reference = d.accel_reference;
  envelope_width = terminal_envelope_width(basis_count);
  speed_floor = kSpeedFloorFraction * (arc_length_model ? length / duration : 0.0);
  // Beyond the path: Eqs. (39)-(40) with tau = L / v_ref (= T by default, = L as in the
  // paper when v_ref = 1).
  settle_tau = arc_length_model ? length / speed_reference : duration;
  weights.resize(static_cast<std::size_t>(dofs) * basis_count);
  for (int j = 0; j < dofs; ++j) {
    for (int i = 0; i < basis_count; ++i) weights[j * basis_count + i] = d.weights(j, i);
  }
  speed_weights = d.speed_weights.data();
  accel_weights = d.accel_weights.data();
  if (arc_length_model) {
    // 257 samples: the tangent is smooth on the scale L / N; linear interpolation between them
    // is accurate to ~1e-5 for N <= 100, and a daemon with 100 primitives starts quickly.
    const PathSamples path = evaluate_path(primitive, 257);
    tangent_samples = static_cast<int>(path.arc_length.size());
    tangent_table.resize(static_cast<std::size_t>(tangent_samples) * dofs);
    for (int i = 0; i < tangent_samples; ++i) {
      for (int j = 0; j < dofs; ++j) tangent_table[i * dofs + j] = path.tangent(i, j);
    }
  }
  phi.assign(basis_count, 0.0);
  dphi.assign(basis_count, 0.0);
  derivative.assign(2 * dofs + 1, 0.0);
  goal_now.assign(dofs, 0.0);
  run_start.assign(d.start.data(), d.start.data() + dofs);
  goal_from.assign(d.goal.data(), d.goal.data() + dofs);
  goal_to = goal_from;
  hold_position = run_start;
  last_position = run_start;
  last_velocity.assign(dofs, 0.0);
}

Stepper::Stepper(Primitive primitive, StepperOptions options) {
  if (!(options.period > 0.0) || !std::isfinite(options.period)) {
    throw Error("stepper: period must be positive, got " + std::to_string(options.period));
  }
  for (double value : {options.start_ramp_time, options.speed_ramp_time,
                       options.goal_time_constant}) {
    if (!(value >= 0.0) || !std::isfinite(value)) {
      throw Error("stepper: ramp times and the goal time constant must be >= 0 and finite");
    }
  }
  if (options.erk_order < 2 || options.erk_order > 8) {
    throw Error("stepper: erk_order must be 2..8, got " + std::to_string(options.erk_order));
  }
  impl_ = std::make_unique<Impl>(std::move(primitive), options);
  // Warm up: the first evolve of ERKStep allocates, so run one step here, then go idle.
  Impl& s = *impl_;
  s.mode = Mode::kPath;
  double* y = s.solver.state();
  for (int j = 0; j < s.dofs; ++j) {
    y[j] = s.run_start[j];
    y[s.dofs + j] = 0.0;
  }
  y[2 * s.dofs] = 1.0;
  s.solver.reset(0.0);
  s.solver.advance(s.period());
  s.solver.reset(0.0);
  s.enter_hold(s.run_start.data());
  s.dirty = true;
}

Stepper::~Stepper() = default;

const Primitive& Stepper::primitive() const noexcept { return impl_->primitive; }
const StepperOptions& Stepper::options() const noexcept { return impl_->options; }
MotionState Stepper::state() const noexcept { return impl_->state(); }
double Stepper::time() const noexcept { return impl_->time; }

Setpoint Stepper::make_setpoint() const {
  Setpoint setpoint;
  setpoint.position = Eigen::Map<const Eigen::VectorXd>(impl_->last_position.data(), impl_->dofs);
  setpoint.velocity = Eigen::VectorXd::Zero(impl_->dofs);
  setpoint.acceleration = Eigen::VectorXd::Zero(impl_->dofs);
  return setpoint;
}

CommandResult Stepper::start(const double* position, const double* velocity,
                             const double* goal) noexcept {
  Impl& s = *impl_;
  const int d = s.dofs;
  if ((position && !s.all_finite(position, d)) || (velocity && !s.all_finite(velocity, d)) ||
      (goal && !s.all_finite(goal, d))) {
    return CommandResult::kNonFinite;
  }
  const PrimitiveData& data = s.primitive.data();
  double* y = s.solver.state();
  double speed = 0.0;  // |v| in the metric
  for (int j = 0; j < d; ++j) {
    const double p = position ? position[j] : s.last_position[j];
    const double v = velocity ? velocity[j] : s.last_velocity[j];
    s.run_start[j] = p;
    s.goal_to[j] = s.goal_from[j] = goal ? goal[j] : data.goal[j];
    y[j] = p;
    y[d + j] = v;  // temporarily the velocity
    speed += (s.arc_length_model ? data.metric[j] : 1.0) * v * v;
  }
  speed = std::sqrt(speed);
  y[2 * d] = 1.0;
  s.goal_t0 = s.time;
  s.mode = Mode::kPath;
  s.paused = s.stopping = s.finished = s.seek_pending = false;
  s.blend = Ramp{s.time, 0.0, 1.0, 0.0, 1.0};
  s.entry_speed = 0.0;
  s.chord_length = 0.0;
  const double target = s.speed_target;
  if (s.arc_length_model) {
    if (speed > 0.0) {
      // Keep the velocity: z along it with |z| = L (as on the path); the executed arc speed
      // starts at |v| and blends into the primitive's own over the speed ramp time.
      for (int j = 0; j < d; ++j) y[d + j] = s.length * y[d + j] / speed;
      s.ramp = Ramp{s.time, 0.0, target, 0.0, target};
      s.blend = Ramp{s.time, s.options.speed_ramp_time, 0.0, 0.0, 1.0};
      s.entry_speed = speed;
    } else {
      for (int j = 0; j < d; ++j) y[d + j] = s.length * data.start_tangent[j];  // Eq. (32)
      s.scale_like_forcing(y + d);
      s.ramp = Ramp{s.time, s.options.start_ramp_time, 0.0, 0.0, target};
    }
  } else {
    // z = tau ydot / k keeps the velocity exactly; from rest ydot(0) = 0 without a ramp.
    for (int j = 0; j < d; ++j) y[d + j] *= target > 0.0 ? s.duration / target : s.duration;
    s.ramp = Ramp{s.time, 0.0, target, 0.0, target};
  }
  s.dirty = true;
  return CommandResult::kAccepted;
}

CommandResult Stepper::set_goal(const double* goal) noexcept {
  Impl& s = *impl_;
  if (goal == nullptr || !s.all_finite(goal, s.dofs)) return CommandResult::kNonFinite;
  if (s.mode == Mode::kIdle) return CommandResult::kNotApplicable;
  s.goal_at(s.time, s.goal_now.data());
  for (int j = 0; j < s.dofs; ++j) {
    s.goal_from[j] = s.goal_now[j];
    s.goal_to[j] = goal[j];
  }
  s.goal_t0 = s.time;
  s.finished = false;
  s.dirty = true;
  return CommandResult::kAccepted;
}

CommandResult Stepper::set_speed_scale(double scale) noexcept {
  Impl& s = *impl_;
  if (!std::isfinite(scale)) return CommandResult::kNonFinite;
  if (scale < 0.0) return CommandResult::kOutOfRange;
  s.speed_target = scale;
  if (s.mode != Mode::kIdle && !s.paused && !s.stopping) {
    s.start_ramp(scale, s.options.speed_ramp_time);
    s.dirty = true;
  }
  return CommandResult::kAccepted;
}

CommandResult Stepper::pause() noexcept {
  Impl& s = *impl_;
  if (s.seek_pending && s.resume_after_seek) {  // a seek is ramping down: stay paused after it
    s.resume_after_seek = false;
    return CommandResult::kAccepted;
  }
  if (s.mode == Mode::kIdle || s.paused || s.stopping) return CommandResult::kNotApplicable;
  s.paused = true;
  s.start_ramp(0.0, s.options.speed_ramp_time);
  s.dirty = true;
  return CommandResult::kAccepted;
}

CommandResult Stepper::resume() noexcept {
  Impl& s = *impl_;
  if (s.seek_pending) {  // resume once the seek is done
    if (s.resume_after_seek) return CommandResult::kNotApplicable;
    s.resume_after_seek = true;
    return CommandResult::kAccepted;
  }
  if (s.mode == Mode::kIdle || !s.paused || s.stopping) return CommandResult::kNotApplicable;
  s.paused = false;
  s.start_ramp(s.speed_target, s.options.speed_ramp_time);
  s.dirty = true;
  return CommandResult::kAccepted;
}

CommandResult Stepper::stop() noexcept {
  Impl& s = *impl_;
  if (s.mode == Mode::kIdle || s.stopping) return CommandResult::kNotApplicable;
  s.stopping = true;
  s.paused = false;
  s.seek_pending = false;
  s.start_ramp(0.0, s.options.speed_ramp_time);
  s.dirty = true;
  return CommandResult::kAccepted;
}

CommandResult Stepper::seek_phase(double phase) noexcept {
  Impl& s = *impl_;
  if (!std::isfinite(phase)) return CommandResult::kNonFinite;
  const double lowest = s.arc_length_model ? s.end_phase : 0.0;
  if (!(phase > lowest * (1.0 - 1e-12) && phase <= 1.0)) return CommandResult::kOutOfRange;
  if (s.mode == Mode::kIdle || s.stopping) return CommandResult::kNotApplicable;
  // A phase jump under way would make the forcing term jump (an acceleration step of order
  // alpha_z beta_z sdot^2 / L^2 times the distance to the new part of the path). So: ramp the
  // speed scale to 0, jump while frozen, and ramp back up unless the motion was paused.
  s.seek_target = phase;
  if (!s.seek_pending) s.resume_after_seek = !s.paused;
  s.seek_pending = true;
  s.paused = true;
  s.start_ramp(0.0, s.options.speed_ramp_time);
  s.dirty = true;
  s.apply_pending_seek();
  return CommandResult::kAccepted;
}

CommandResult Stepper::seek_arc_length(double arc_length) noexcept {
  Impl& s = *impl_;
  if (!std::isfinite(arc_length)) return CommandResult::kNonFinite;
  if (!s.arc_length_model) return CommandResult::kNotApplicable;
  if (arc_length < 0.0 || arc_length > s.length) return CommandResult::kOutOfRange;
  return seek_phase(std::exp(-s.alpha_x * arc_length / s.length));  // Eq. (12)
}

CommandResult Stepper::reset_state(const double* position, const double* velocity) noexcept {
  Impl& s = *impl_;
  const int d = s.dofs;
  if (position == nullptr || velocity == nullptr || !s.all_finite(position, d) ||
      !s.all_finite(velocity, d)) {
    return CommandResult::kNonFinite;
  }
  if (s.mode == Mode::kIdle) return CommandResult::kNotApplicable;
  double* y = s.solver.state();
  double factor = 0.0;  // ydot = factor z, as executed now (speed ramps and blend included)
  s.rhs(s.time, y, s.derivative.data(), &factor, nullptr, false);
  const double target = s.speed_target * s.unit_factor(y[2 * d]);
  // Nearly stopped (a pause or a stop ramp): z = v / factor would amplify the measured
  // velocity, noise included, by 1 / k when the speed ramps back up. Keep z, drop v.
  const bool carries = factor > 0.05 * target;
  double norm = 0.0;
  for (int j = 0; j < d; ++j) {
    y[j] = position[j];
    s.last_position[j] = position[j];
    if (carries) {
      y[d + j] = velocity[j] / factor;
      norm += (s.arc_length_model ? s.primitive.data().metric[j] : 1.0) * y[d + j] * y[d + j];
    }
  }
  // On the path |z| = L (AL-DMP): more than twice that is a measurement, not a motion to follow.
  const double bound = 2.0 * s.length;
  const double shrink =
      (carries && s.arc_length_model && s.mode == Mode::kPath && std::sqrt(norm) > bound)
          ? bound / std::sqrt(norm)
          : 1.0;
  for (int j = 0; j < d; ++j) {
    if (carries) y[d + j] *= shrink;
    s.last_velocity[j] = carries ? factor * y[d + j] : 0.0;
  }
  s.finished = false;
  s.dirty = true;
  return CommandResult::kAccepted;
}

CommandResult Stepper::hold(const double* position) noexcept {
  Impl& s = *impl_;
  if (position == nullptr || !s.all_finite(position, s.dofs)) return CommandResult::kNonFinite;
  s.enter_hold(position);
  return CommandResult::kAccepted;
}

CommandResult Stepper::set_speed_cap(double cap) noexcept {
  Impl& s = *impl_;
  if (std::isnan(cap)) return CommandResult::kNonFinite;
  if (cap < 0.0) return CommandResult::kOutOfRange;
  if (cap != s.speed_cap) {
    s.speed_cap = cap;
    s.dirty = true;
  }
  return CommandResult::kAccepted;
}

StepResult Stepper::step(Setpoint& out) noexcept {
  Impl& s = *impl_;
  const int d = s.dofs;
  if (out.position.size() != d || out.velocity.size() != d || out.acceleration.size() != d) {
    return StepResult::kBadSetpoint;
  }
  const std::uint64_t next_tick = s.tick + 1;
  const double next_time = static_cast<double>(next_tick) * s.period();  // not by adding h
  StepResult result = StepResult::kOk;
  double factor = 0.0;
  double factor_rate = 0.0;
  double* y = s.solver.state();
  if (s.mode != Mode::kIdle) {
    if (s.dirty) {
      s.solver.reset(s.time);
      s.dirty = false;
    }
    const int flag = s.solver.advance(next_time);
    if (flag != 0 || !s.all_finite(y, 2 * d + 1)) {
      result = flag != 0 ? StepResult::kSolverFailure : StepResult::kNonFinite;
      s.time = next_time;
      s.tick = next_tick;
      s.enter_hold(s.last_position.data());
    }
  }
  s.tick = next_tick;
  s.time = next_time;

  if (s.mode == Mode::kIdle) {
    for (int j = 0; j < d; ++j) {
      out.position[j] = s.hold_position[j];
      out.velocity[j] = 0.0;
      out.acceleration[j] = 0.0;
    }
    out.phase = y[2 * d];
    out.arc_speed = 0.0;
    out.speed_scale = 0.0;
  } else {
    s.rhs(s.time, y, s.derivative.data(), &factor, &factor_rate, true);
    double speed = 0.0;
    double chord = 0.0;
    for (int j = 0; j < d; ++j) {
      const double velocity = s.derivative[j];
      // Eq. (38): yddot = (sdot zdot + sddot z) / L, i.e. factor zdot + factor' z.
      const double acceleration = factor * s.derivative[d + j] + factor_rate * y[d + j];
      const double step_length = y[j] - s.last_position[j];
      chord += step_length * step_length;
      const double m = s.arc_length_model ? s.primitive.data().metric[j] : 1.0;
      speed += m * velocity * velocity;
      out.position[j] = y[j];
      out.velocity[j] = velocity;
      out.acceleration[j] = acceleration;
      s.last_position[j] = y[j];
      s.last_velocity[j] = velocity;
    }
    s.chord_length += std::sqrt(chord);
    double k = 0.0;
    double slope = 0.0;
    s.speed_scale_at(s.time, k, slope);
    out.speed_scale = k;
    out.phase = y[2 * d];
    out.arc_speed =
        (s.arc_length_model && s.mode == Mode::kPath) ? factor * s.length : std::sqrt(speed);

    // Transitions at the end of the tick.
    if (s.stopping && s.ramp.done(s.time)) {
      s.enter_hold(y);
    } else if (s.arc_length_model && s.mode == Mode::kPath && y[2 * d] <= s.end_phase) {
      // End of the demonstrated path: continue with Eqs. (39)-(40), z = tau ydot (Section
      // IV-B), keeping the velocity continuous.
      s.mode = Mode::kSettle;
      for (int j = 0; j < d; ++j) y[d + j] = s.settle_tau * s.last_velocity[j];
      s.dirty = true;
    } else if (s.mode == Mode::kSettle || (!s.arc_length_model && y[2 * d] < s.end_phase)) {
      // |y - g| and tau |ydot| against a fraction of L (in the metric) for an AL-DMP; of the
      // larger of |g - y0| and the distance travelled for a standard DMP (a closed motion has
      // g = y0).
      double offset = 0.0;
      double motion = 0.0;
      double span = 0.0;
      for (int j = 0; j < d; ++j) {
        const double m = s.arc_length_model ? s.primitive.data().metric[j] : 1.0;
        offset += m * (y[j] - s.goal_to[j]) * (y[j] - s.goal_to[j]);
        motion += m * s.last_velocity[j] * s.last_velocity[j];
        span += (s.goal_to[j] - s.run_start[j]) * (s.goal_to[j] - s.run_start[j]);
      }
      const double reference =
          s.arc_length_model ? s.length : std::max({std::sqrt(span), s.chord_length, 1e-12});
      const double tau = s.arc_length_model ? s.settle_tau : s.duration;
      s.finished = std::sqrt(offset) <= s.options.finish_tolerance * reference &&
                   tau * std::sqrt(motion) <= s.options.finish_tolerance * reference;
    }
  }
  s.apply_pending_seek();
  out.time = s.time;
  out.tick = s.tick;
  out.state = s.state();
  out.arc_length = (s.arc_length_model && s.mode != Mode::kIdle) ? s.arc_length_of(y[2 * d])
                                                                  : s.chord_length;
  return result;
}

}  // namespace aldmp
