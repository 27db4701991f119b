#include "aldmp/stepper.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "aldmp/error.hpp"
#include "ode_solver.hpp"

namespace aldmp {

const char* to_string(MotionState state) noexcept {
  switch (state) {
    case MotionState::kIdle: return "idle";
    case MotionState::kRunning: return "running";
    case MotionState::kPaused: return "paused";
    case MotionState::kSettling: return "settling";
    case MotionState::kFinished: return "finished";
    case MotionState::kStopping: return "stopping";
    case MotionState::kApproaching: return "approaching";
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

// Cubic Hermite ramp from (k0, k0') at t0 to (k1, 0) at t0 + duration: C1, so the acceleration
// of Eq. (38) stays continuous when the speed scale changes.
struct Ramp {
  double t0 = 0.0;
  double duration = 0.0;
  double k0 = 0.0;
  double slope0 = 0.0;
  double k1 = 0.0;

  bool done(double t) const noexcept { return duration <= 0.0 || t >= t0 + duration - 1e-12; }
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

// Quintic Hermite blend of an offset to a zero end state: o(u) = p0 H0 + v0 T H1 + a0 T^2 H2
// with u = (t - t0) / T; the peak |H0''| = 10 / sqrt(3), the peak |H1''| = 3.94, |H2''| <= 1.
constexpr double kPeakH0Acceleration = 5.7736;
constexpr double kPeakH1Acceleration = 3.95;
constexpr double kPeakH0Velocity = 1.875;

void quintic_position(double u, double& h, double& dh, double& ddh) noexcept {
  const double u2 = u * u;
  const double u3 = u2 * u;
  h = 1.0 - 10.0 * u3 + 15.0 * u3 * u - 6.0 * u3 * u2;
  dh = -30.0 * u2 + 60.0 * u3 - 30.0 * u2 * u2;
  ddh = -60.0 * u + 180.0 * u2 - 120.0 * u3;
}
void quintic_velocity(double u, double& h, double& dh, double& ddh) noexcept {
  const double u2 = u * u;
  const double u3 = u2 * u;
  h = u - 6.0 * u3 + 8.0 * u3 * u - 3.0 * u3 * u2;
  dh = 1.0 - 18.0 * u2 + 32.0 * u3 - 15.0 * u2 * u2;
  ddh = -36.0 * u + 96.0 * u2 - 60.0 * u3;
}
void quintic_acceleration(double u, double& h, double& dh, double& ddh) noexcept {
  const double u2 = u * u;
  const double u3 = u2 * u;
  h = 0.5 * (u2 - 3.0 * u3 + 3.0 * u3 * u - u3 * u2);
  dh = 0.5 * (2.0 * u - 9.0 * u2 + 12.0 * u3 - 5.0 * u2 * u2);
  ddh = 0.5 * (2.0 - 18.0 * u + 36.0 * u2 - 20.0 * u3);
}

// exp(A u) for the transformation system in u (u = s / L or t / tau) without forcing:
// d(y - g)/du = z, dz/du = -alpha beta (y - g) - alpha z, i.e. A = [[0, 1], [-ab, -a]].
struct Flow {
  double m00, m01, m10, m11;
};
Flow attractor_flow(double alpha, double beta, double u) noexcept {
  const double mu = -0.5 * alpha;
  const double discriminant = 0.25 * alpha * alpha - alpha * beta;
  double c = 1.0;
  double s = u;
  const double q = std::sqrt(std::abs(discriminant));
  if (q * u > 1e-6) {
    if (discriminant > 0.0) {
      c = std::cosh(q * u);
      s = std::sinh(q * u) / q;
    } else {
      c = std::cos(q * u);
      s = std::sin(q * u) / q;
    }
  } else {
    c = 1.0 + 0.5 * discriminant * u * u;
    s = u * (1.0 + discriminant * u * u / 6.0);
  }
  const double e = std::exp(mu * u);
  // exp(A u) = e^(mu u) (c I + s (A - mu I)), since (A - mu I)^2 = discriminant I.
  return Flow{e * (c + 0.5 * alpha * s), e * s, e * (-alpha * beta * s), e * (c - 0.5 * alpha * s)};
}

double round_up(double duration, double period) noexcept {
  if (duration <= 0.0) return 0.0;
  return std::ceil(duration / period - 1e-9) * period;
}

// The explicit motion state (see the table in stepper.hpp).
enum class Motion : std::uint8_t {
  kIdle,
  kStarting,
  kRunning,
  kPausing,
  kPaused,
  kResuming,
  kStopping,
  kSettling,
  kFinished,
};

// Which equations the integrator runs: the primitive (Eqs. 35-37 or 1-2, 5) or, for an AL-DMP
// beyond its path, Eqs. (39)-(40). Not a command state: it follows the phase.
enum class Dynamics : std::uint8_t { kPath, kSettle };

// Time-phase timing: a fitted end speed above this fraction of v_ref is a demonstration that
// ends moving (its path is completed at that speed beyond the demonstrated time).
constexpr double kEndsMovingFraction = 0.02;
// A seek re-synchronizes the timing clock at the earliest time the fitted arc length is within
// this fraction of L of the target (0.1 ms early at the mean speed, the fit's own error).
constexpr double kSeekArcTolerance = 1e-4;
// A seek whose velocity mismatch (now vs. the motion at the target) exceeds this many velocity
// bounds in some DOF goes through rest (seek_pending): blended at speed, an offset of twice the
// bound plus a pause or a slower nominal would leave the published velocity above it.
constexpr double kSeekThroughRest = 2.0;
// Below this executed speed scale a measured velocity is noise (reset_state).
constexpr double kResetSpeedFloor = 0.02;
// A standard DMP's phase is flushed to 0 below this (no denormals; F(x) ~ x is 0 to 1e-12).
constexpr double kPhaseFlush = 1e-12;

}  // namespace

struct Stepper::Impl {
  Primitive primitive;
  StepperOptions options;
  int dofs;
  int basis_count;
  bool arc_length_model;
  bool time_phase;  // an AL-DMP with time-phase timing (Timing::kTimePhase)
  bool offset_scaling;
  // The integrated state: y (d), z (d), the arc-length phase x, and the timing clock u_t (time
  // phase x_t = exp(-alpha_x u_t), du_t/dt = k v_ref / L = k / T; constant 0 unless
  // time_phase).
  int state_size;
  // Constants of the model.
  double length, duration, alpha_z, beta_z, alpha_x, end_phase;
  double speed_reference, accel_reference, speed_floor, envelope_width, settle_tau;
  std::vector<double> weights;  // dofs x N, row-major
  const double* speed_weights;
  const double* accel_weights;
  std::vector<double> metric;

  // Reference table: the primitive's own motion (its start, goal, z0) in u = s / L (AL-DMP,
  // Eqs. 9-11) or u = t / tau (DMP, Eqs. 1-2, 5): y, z and dz/du at uniform u, for seeks.
  int table_samples = 0;
  double table_step = 0.0;
  double table_end = 0.0;
  std::vector<double> table_y, table_z, table_dz;
  // Time-phase timing table over the clock u_t in [0, 1] (uniform): the fitted speed
  // v_ref sum v^s phi(x_t) and its d/du_t, exact at the nodes, cubic Hermite between (so the
  // tick evaluates no second basis), and s / L of the executed (clamped) speed, for seeks.
  int timing_samples = 0;
  double timing_step = 0.0;
  double speed_knee = 0.0;  // of the clamp (kSpeedClampFraction v_ref)
  std::vector<double> timing_fitted, timing_fitted_rate, timing_arc;
  Eigen::VectorXd peak_velocity, peak_acceleration, velocity_bound, acceleration_bound;
  double speed_shaping = 0.0;  // max_j peak_v_j / A_j: time per unit of speed-scale change
  // Urgent speed ramps (set_urgent_ramps): their per-DOF bound instead of acceleration_bound,
  // and no floor of speed_ramp_time.
  bool urgent = false;
  std::vector<double> urgent_bound;
  // The primitive's own velocity and acceleration at speed scale 1 along its profile: the
  // timing table's clock u_t for time-phase timing, the reference table's u otherwise (nodes x
  // dofs), and the largest du/dt at speed scale 1. With planning limits (set_planning_limits)
  // `allowed` holds, per node, the largest speed scale within them, as a sparse table of
  // range minima (level l: the minimum over 2^l nodes from each node).
  int profile_samples = 0;
  double profile_step = 0.0;
  double profile_rate = 0.0;
  std::vector<double> profile_v, profile_a;
  std::vector<double> allowed;
  int allowed_levels = 0;
  double planned_limit = std::numeric_limits<double>::infinity();  // lookahead() in force
  // A seek from a moving state whose velocity would differ from the motion's at the target by
  // more than the velocity bound (a seek back against the direction of motion at speed) is
  // made at rest: the stepper pauses, seeks once paused and resumes unless paused meanwhile.
  bool seek_pending = false;
  bool resume_after_seek = false;
  double pending_phase = 1.0;

  // The state machine.
  Motion motion = Motion::kIdle;
  Dynamics dynamics = Dynamics::kPath;
  double speed_target = 1.0;  // the commanded speed scale (kept while paused or idle)
  double speed_cap = std::numeric_limits<double>::infinity();
  Ramp ramp;  // the planned speed scale; executed k = min(ramp, cap)
  // A start from a moving state (AL-DMP): executed sdot = k ((1 - b) entry_unit + b sdot(x)),
  // b ramping 0 -> 1, so |ydot| starts at the entry speed along the start tangent.
  Ramp blend{0.0, 0.0, 1.0, 0.0, 1.0};
  double entry_unit = 0.0;
  std::vector<double> run_start;  // y0 of the running motion (Eq. 3 scaling)
  // Goal filter, critically damped (C1: the goal's rate is continuous, so a goal change steps
  // neither the acceleration nor the jerk): with e0 = from - to and r0 the rate at t0,
  // g(t) = to + (e0 + (e0 / T_g + r0) t) exp(-t / T_g), t from t0.
  std::vector<double> goal_from;
  std::vector<double> goal_to;
  std::vector<double> goal_rate0;
  double goal_t0 = 0.0;
  double goal_tau = 0.0;
  bool goal_changed = false;  // since start(): a seek then runs the path towards the new goal
  std::vector<double> hold_position;
  // Eqs. (39)-(40) run with tau_s = max(settle_tau, sqrt(alpha_z beta_z |g_j - y_j| / A_j)),
  // chosen at the switch: a motion that reaches the end of its path away from g (a late goal
  // change) converges within the acceleration bound instead of at the model's stiffness.
  double settle_tau_run = 0.0;

  // The published offset (published - nominal), blended to zero by quintics: position and
  // velocity over offset_duration, the acceleration mismatch over offset_accel_duration.
  bool offset_active = false;
  bool offset_frozen = false;  // held at (p0, 0, 0) while paused
  double offset_t0 = 0.0;
  double offset_duration = 0.0;
  double offset_accel_duration = 0.0;
  std::vector<double> offset_p0, offset_v0, offset_a0;

  // Integration.
  detail::OdeSolver solver;
  bool dirty = true;
  std::uint64_t tick = 0;
  double time = 0.0;
  double chord_length = 0.0;  // arc length of a standard DMP, accumulated per tick
  std::vector<double> phi, dphi, derivative, goal_now, last_position, last_good;
  // Scratch of the commands (published and nominal state at the command's time).
  std::vector<double> pub_p, pub_v, pub_a, nom_p, nom_v, nom_a, off_v;

  Impl(Primitive p, const StepperOptions& o);

  double period() const noexcept { return options.period; }

  void speed_scale_at(double t, double& k, double& slope) const noexcept {
    ramp.evaluate(t, k, slope);
    if (k > speed_cap) {
      k = speed_cap;
      slope = 0.0;
    }
  }

  void goal_at(double t, double* g, double* rate = nullptr) const noexcept {
    const double elapsed = std::max(0.0, t - goal_t0);
    const double T = goal_tau;
    const double decay = T > 0.0 ? std::exp(-elapsed / T) : 0.0;
    for (int j = 0; j < dofs; ++j) {
      const double e0 = goal_from[j] - goal_to[j];
      const double slope = T > 0.0 ? e0 / T + goal_rate0[j] : 0.0;
      g[j] = goal_to[j] + (e0 + slope * elapsed) * decay;
      if (rate != nullptr) {
        rate[j] = T > 0.0 ? (goal_rate0[j] - slope * elapsed / T) * decay : 0.0;
      }
    }
  }

  // Eq. (25) with the floor, its phase derivative, and the fitted Eq. (27).
  double executed_speed_at(const BasisSpan& span, double x, double* derivative_x) noexcept {
    const double fitted = speed_reference * (1.0 + Basis::dot(span, phi.data(), speed_weights));
    const double fitted_slope =
        derivative_x != nullptr ? speed_reference * Basis::dot(span, dphi.data(), speed_weights)
                                : 0.0;
    const ExecutedSpeed e = executed_speed(fitted, fitted_slope, x, alpha_x, length,
                                           envelope_width, speed_floor);
    if (derivative_x != nullptr) *derivative_x = e.slope_x;
    return e.speed;
  }

  // The fitted time-phase speed at clock u (held beyond [0, 1]) and its d/du.
  void timing_at(double u, double& fitted, double& rate_u) const noexcept {
    const double clamped = std::clamp(u, 0.0, 1.0);
    const double position = clamped / timing_step;
    const int i = std::min(static_cast<int>(position), timing_samples - 2);
    const double w = position - i;
    const double h = timing_step;
    const double f0 = timing_fitted[i];
    const double f1 = timing_fitted[i + 1];
    const double d0 = timing_fitted_rate[i] * h;
    const double d1 = timing_fitted_rate[i + 1] * h;
    const double w2 = w * w;
    const double w3 = w2 * w;
    fitted = (2 * w3 - 3 * w2 + 1) * f0 + (w3 - 2 * w2 + w) * d0 + (3 * w2 - 2 * w3) * f1 +
             (w3 - w2) * d1;
    rate_u = (u < 0.0 || u > 1.0)
                 ? 0.0
                 : ((6 * w2 - 6 * w) * (f0 - f1) + (3 * w2 - 4 * w + 1) * d0 + (3 * w2 - 2 * w) * d1) / h;
  }

  // Time-phase timing: the demonstrated time is over. A demonstration that ends at rest has s
  // within the fit's error of L then; one that ends moving goes on at its end speed (the
  // speed is held beyond u_t = 1) until s = L, at most one more T.
  bool timing_done(double clock) const noexcept {
    if (!time_phase) return false;
    if (clock >= 2.0) return true;
    return clock >= 1.0 - 1e-12 && timing_fitted[timing_samples - 1] < kEndsMovingFraction * speed_reference;
  }

  // The earliest clock at which the executed time-phase motion reaches s = sigma L: the
  // re-synchronization of a seek.
  double timing_of_arc(double sigma) const noexcept {
    if (!(sigma > 0.0)) return 0.0;
    if (timing_arc[timing_samples - 1] < sigma) return 1.0;
    int lo = 1;
    int hi = timing_samples - 1;
    while (lo < hi) {  // smallest i with timing_arc[i] >= sigma
      const int mid = (lo + hi) / 2;
      if (timing_arc[mid] >= sigma) {
        hi = mid;
      } else {
        lo = mid + 1;
      }
    }
    const double below = timing_arc[lo - 1];
    const double w = (sigma - below) / (timing_arc[lo] - below);
    return (lo - 1 + std::clamp(w, 0.0, 1.0)) * timing_step;
  }

  double forcing_scale(int j, const double* g) const noexcept {
    return offset_scaling ? g[j] - run_start[j] : 1.0;
  }

  // The right-hand side of Eqs. (35)-(37) (AL-DMP), (1)-(2),(5) (DMP) or (39)-(40) (settle).
  // Also returns the common time factor (sdot / L, k / tau) and its time derivative.
  void rhs(double t, const double* y, double* ydot, double* factor_out,
           double* factor_rate_out, bool with_rate) noexcept {
    const double* position = y;
    const double* z = y + dofs;
    const double x = y[2 * dofs];
    double* position_rate = ydot;
    double* z_rate = ydot + dofs;
    if (motion == Motion::kIdle) {
      for (int i = 0; i < state_size; ++i) ydot[i] = 0.0;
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
    ydot[2 * dofs + 1] = 0.0;  // the timing clock (set below for time-phase timing)
    if (dynamics == Dynamics::kSettle) {
      factor = k / settle_tau_run;
      factor_rate = k_rate / settle_tau_run;
      forcing = false;
      ydot[2 * dofs] = 0.0;
    } else if (time_phase) {
      // sdot = k v_ref clamp(sum v^s phi(x_t)) over the timing phase; Eqs. (35)-(37) with it.
      span = primitive.basis().evaluate(x, phi.data());
      // T xdot_t = -k alpha_x x_t with T = L / v_ref (the duration when fitted; a v_ref
      // scaled by hand scales the whole motion's speed, as it does for arc-phase timing).
      const double clock_rate = k * speed_reference / length;
      ydot[2 * dofs + 1] = clock_rate;
      double fitted = 0.0;
      double fitted_rate = 0.0;
      timing_at(y[2 * dofs + 1], fitted, fitted_rate);
      double clamp_slope = 0.0;
      const double speed = speed_clamp(fitted, speed_knee, &clamp_slope);
      double b = 1.0;
      double b_rate = 0.0;
      blend.evaluate(t, b, b_rate);
      const double unit = (1.0 - b) * entry_unit + b * speed;
      factor = k * unit / length;
      ydot[2 * dofs] = -factor * alpha_x * x;  // Eq. (37)
      if (with_rate) {
        double speed_rate = 0.0;
        if (options.acceleration == AccelerationSource::kChainRule) {
          speed_rate = clamp_slope * fitted_rate * clock_rate;
        } else {  // Eq. (27) over the timing phase (a second basis evaluation; not the default)
          const double x_t = std::exp(-alpha_x * y[2 * dofs + 1]);
          const BasisSpan timing_span = primitive.timing_basis().evaluate(x_t, dphi.data());
          speed_rate = k * accel_reference * Basis::dot(timing_span, dphi.data(), accel_weights);
        }
        factor_rate = (k_rate * unit + k * (b_rate * (speed - entry_unit) + b * speed_rate)) / length;
      }
    } else if (arc_length_model) {
      span = primitive.basis().evaluate(x, phi.data(), with_rate ? dphi.data() : nullptr);
      double speed_slope = 0.0;
      const double speed = executed_speed_at(span, x, with_rate ? &speed_slope : nullptr);
      double b = 1.0;
      double b_rate = 0.0;
      blend.evaluate(t, b, b_rate);
      const double unit = (1.0 - b) * entry_unit + b * speed;  // executed sdot at k = 1
      factor = k * unit / length;                              // sdot / L in Eqs. (35)-(37)
      ydot[2 * dofs] = -factor * alpha_x * x;                  // Eq. (37)
      if (with_rate) {
        double speed_rate = 0.0;  // d sdot(x) / dt
        if (options.acceleration == AccelerationSource::kChainRule) {
          speed_rate = speed_slope * ydot[2 * dofs];
        } else {
          speed_rate = k * accel_reference * Basis::dot(span, phi.data(), accel_weights);
        }
        const double sddot = k_rate * unit + k * (b_rate * (speed - entry_unit) + b * speed_rate);
        factor_rate = sddot / length;
      }
    } else {
      span = primitive.basis().evaluate(x, phi.data());
      factor = k / duration;  // 1 / tau in Eqs. (1), (2), (5)
      factor_rate = k_rate / duration;
      ydot[2 * dofs] = -factor * alpha_x * x;  // Eq. (5)
    }
    for (int j = 0; j < dofs; ++j) {
      double f = 0.0;
      if (forcing) {
        f = Basis::dot(span, phi.data(), weights.data() + j * basis_count) * forcing_scale(j, g);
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

  // Nominal position, velocity and acceleration (Eq. 38) at the current time and state.
  double nominal_now(double* p, double* v, double* a) noexcept {
    if (motion == Motion::kIdle) {
      for (int j = 0; j < dofs; ++j) {
        p[j] = hold_position[j];
        v[j] = 0.0;
        a[j] = 0.0;
      }
      return 0.0;
    }
    const double* y = solver.state();
    double factor = 0.0;
    double factor_rate = 0.0;
    rhs(time, y, derivative.data(), &factor, &factor_rate, true);
    for (int j = 0; j < dofs; ++j) {
      p[j] = y[j];
      v[j] = derivative[j];
      // Eq. (38): yddot = (sdot zdot + sddot z) / L, i.e. factor zdot + factor' z.
      a[j] = factor * derivative[dofs + j] + factor_rate * y[dofs + j];
    }
    return factor;
  }

  bool offset_moving(double t) const noexcept {
    return offset_active && !offset_frozen &&
           t < offset_t0 + std::max(offset_duration, offset_accel_duration) - 1e-12;
  }

  void offset_at(double t, int j, double& p, double& v, double& a) const noexcept {
    p = v = a = 0.0;
    if (!offset_active) return;
    if (offset_frozen) {
      p = offset_p0[j];
      return;
    }
    const double elapsed = t - offset_t0;
    if (offset_duration > 0.0 && elapsed < offset_duration) {
      const double T = offset_duration;
      const double u = std::max(0.0, elapsed / T);
      double h0, dh0, ddh0, h1, dh1, ddh1;
      quintic_position(u, h0, dh0, ddh0);
      quintic_velocity(u, h1, dh1, ddh1);
      p += offset_p0[j] * h0 + offset_v0[j] * T * h1;
      v += offset_p0[j] * dh0 / T + offset_v0[j] * dh1;
      a += offset_p0[j] * ddh0 / (T * T) + offset_v0[j] * ddh1 / T;
    }
    if (offset_accel_duration > 0.0 && elapsed < offset_accel_duration) {
      const double T = offset_accel_duration;
      const double u = std::max(0.0, elapsed / T);
      double h2, dh2, ddh2;
      quintic_acceleration(u, h2, dh2, ddh2);
      p += offset_a0[j] * T * T * h2;
      v += offset_a0[j] * T * dh2;
      a += offset_a0[j] * ddh2;
    }
  }

  // Published = nominal + offset, at the current time.
  void published_now(double* p, double* v, double* a) noexcept {
    nominal_now(p, v, a);
    for (int j = 0; j < dofs; ++j) {
      double op, ov, oa;
      offset_at(time, j, op, ov, oa);
      p[j] += op;
      v[j] += ov;
      a[j] += oa;
    }
  }

  // Starts a new offset so that the published state at the current time is (p, v, a): the
  // offset is (p, v, a) - nominal. Its blend time keeps the added acceleration within the
  // bound A_j (5.77 |dp| / T^2 + 3.95 |dv| / T <= A_j) and the added velocity of the position
  // part within V_j (1.875 |dp| / T <= V_j); the acceleration mismatch decays over
  // min(acceleration_blend_time, T). Frozen: (p0, 0, 0), held until unfreeze_offset().
  void set_offset(const double* p, const double* v, const double* a, bool frozen) noexcept {
    nominal_now(nom_p.data(), nom_v.data(), nom_a.data());
    double blend_time = options.blend_min_time;
    bool any = false;
    for (int j = 0; j < dofs; ++j) {
      offset_p0[j] = p[j] - nom_p[j];
      offset_v0[j] = frozen ? 0.0 : v[j] - nom_v[j];
      offset_a0[j] = frozen ? 0.0 : a[j] - nom_a[j];
      const double dp = std::abs(offset_p0[j]);
      const double dv = std::abs(offset_v0[j]);
      const double bound = acceleration_bound[j];
      const double by_acceleration =
          (kPeakH1Acceleration * dv +
           std::sqrt(kPeakH1Acceleration * kPeakH1Acceleration * dv * dv +
                     4.0 * bound * kPeakH0Acceleration * dp)) /
          (2.0 * bound);
      const double by_velocity = kPeakH0Velocity * dp / velocity_bound[j];
      blend_time = std::max({blend_time, by_acceleration, by_velocity});
      any = any || dp > 0.0 || dv > 0.0 || offset_a0[j] != 0.0;
    }
    offset_active = any;
    offset_frozen = frozen && any;
    offset_t0 = time;
    offset_duration = round_up(blend_time, period());
    offset_accel_duration =
        round_up(std::min(options.acceleration_blend_time, offset_duration), period());
  }

  void unfreeze_offset() noexcept {
    if (!offset_active || !offset_frozen) return;
    published_now(pub_p.data(), pub_v.data(), pub_a.data());
    set_offset(pub_p.data(), pub_v.data(), pub_a.data(), false);
  }

  // Velocity of the nominal motion at speed scale 1 at the current state (for shaping ramps).
  double unit_speed_ratio() noexcept {
    const double* y = solver.state();
    double unit = 0.0;
    if (dynamics == Dynamics::kSettle) {
      unit = 1.0 / settle_tau_run;
    } else if (time_phase) {
      double fitted = 0.0;
      double rate_u = 0.0;
      timing_at(y[2 * dofs + 1], fitted, rate_u);
      unit = speed_clamp(fitted, speed_knee, nullptr) / length;
    } else if (arc_length_model) {
      const double x = y[2 * dofs];
      const BasisSpan span = primitive.basis().evaluate(x, phi.data());
      unit = executed_speed_at(span, x, nullptr) / length;
    } else {
      unit = 1.0 / duration;
    }
    double ratio = 0.0;
    for (int j = 0; j < dofs; ++j) {
      const double bound = urgent ? urgent_bound[static_cast<std::size_t>(j)] : acceleration_bound[j];
      ratio = std::max(ratio, std::abs(unit * y[dofs + j]) / bound);
    }
    return ratio;
  }

  // The smallest allowed speed scale (set_planning_limits) over the stretch of the profile that
  // the motion covers within one full speed ramp from now; Inf when off or not on the path.
  double lookahead() const noexcept {
    const Impl& s = *this;
    constexpr double kNone = std::numeric_limits<double>::infinity();
    if (s.allowed_levels == 0 || s.dynamics != Dynamics::kPath) return kNone;
    if (s.motion == Motion::kIdle || s.motion == Motion::kPaused || s.motion == Motion::kSettling ||
        s.motion == Motion::kFinished) {
      return kNone;
    }
    const double* y = s.solver.state();
    double u = 0.0;
    if (s.time_phase) {
      u = y[2 * s.dofs + 1];
    } else {
      u = -std::log(std::max(y[2 * s.dofs], 1e-300)) / s.alpha_x;
    }
    double k = 0.0;
    double slope = 0.0;
    s.speed_scale_at(s.time, k, slope);
    k = std::max(k, std::min(s.speed_target, s.speed_cap));
    if (!std::isfinite(k)) return kNone;
    // A ramp from k to 0 takes at most this (replan_speed), plus two ticks of reaction.
    const double horizon = std::max(s.options.speed_ramp_time, 1.5 * 1.25 * k * s.speed_shaping) +
                           2.0 * s.period();
    const int n = s.profile_samples;
    const double first = std::floor(u / s.profile_step);
    const double last = std::ceil((u + k * horizon * s.profile_rate) / s.profile_step);
    if (!(first < n)) return kNone;  // beyond the profile (a standard DMP's long tail)
    const int i0 = static_cast<int>(std::clamp(first, 0.0, n - 1.0));
    const int i1 = static_cast<int>(std::clamp(last, static_cast<double>(i0), n - 1.0));
    int level = 0;
    while ((2 << level) <= i1 - i0 + 1) ++level;
    const std::size_t row = static_cast<std::size_t>(level) * n;
    return std::min(s.allowed[row + i0], s.allowed[row + i1 + 1 - (1 << level)]);
  }

  // Follows the look-ahead: a lower limit ahead lowers the ramp's target (C1, never a step: the
  // limit is a ramp's time ahead), a higher one raises it.
  void update_planned_limit() noexcept {
    const double limit = lookahead();
    if (limit == planned_limit) return;
    const double before = std::min({state_speed_target(), speed_cap, planned_limit});
    planned_limit = limit;
    const double after = std::min({state_speed_target(), speed_cap, planned_limit});
    if (after != before) replan_speed(options.speed_ramp_time);
  }

  // max_j |ydot_j now - ydot_j of the motion at `phase`| / V_j, the motion at the target taken at
  // the executed speed scale from the profile (the primitive's own start and goal).
  double seek_velocity_mismatch(double phase) const noexcept {
    if (profile_samples == 0) return 0.0;
    double k = 0.0;
    double slope = 0.0;
    speed_scale_at(time, k, slope);
    const double u = u_of(phase);
    const double position = time_phase ? timing_of_arc(u - kSeekArcTolerance) / profile_step : u / profile_step;
    const int node = static_cast<int>(std::clamp(std::round(position), 0.0, profile_samples - 1.0));
    double worst = 0.0;
    bool at_rest = true;
    const PrimitiveData& data = primitive.data();
    for (int j = 0; j < dofs; ++j) {
      // Goal-offset scaling moves the path with c_j = (g - y0) / (g_ref - y0_ref) (reference_at).
      const double c = offset_scaling ? (goal_to[j] - run_start[j]) / (data.goal[j] - data.start[j]) : 1.0;
      const double target = k * c * profile_v[static_cast<std::size_t>(node) * dofs + j];
      worst = std::max(worst, std::abs(pub_v[j] - target) / velocity_bound[j]);
      at_rest = at_rest && std::abs(pub_v[j]) <= 1e-3 * velocity_bound[j];  // (finished: ~1e-6 L / T)
    }
    // From rest the offset only brings the motion up to the path's speed (published between 0
    // and the nominal); nothing is carried that a pause could leave behind.
    return at_rest ? 0.0 : worst;
  }

  bool moving_state() const noexcept {
    return motion == Motion::kStarting || motion == Motion::kRunning ||
           motion == Motion::kResuming || motion == Motion::kSettling ||
           motion == Motion::kFinished;
  }

  double state_speed_target() const noexcept { return moving_state() ? speed_target : 0.0; }

  // Re-plans the speed scale from its current value and slope to min(state target, cap, planned
  // limit): C1,
  // over max(base, 1.5 |dk| max_j |v_unit_j| / A_j) so that the k' ydot / k term of the
  // acceleration stays within A; shortened (never below two periods) where the cubic would
  // overshoot its target. Never steps k except below a lowered cap (set_speed_cap).
  void replan_speed(double base) noexcept {
    if (urgent) base = 2.0 * period();
    double k = 0.0;
    double slope = 0.0;
    speed_scale_at(time, k, slope);
    const double target = std::min({state_speed_target(), speed_cap, planned_limit});
    const double change = std::abs(target - k);
    if (change == 0.0 && slope == 0.0) {
      ramp = Ramp{time, 0.0, target, 0.0, target};
      return;
    }
    // 1.25: the unit velocity changes along the ramp.
    const double shaping = 1.5 * change * 1.25 * std::max(unit_speed_ratio(), 0.0);
    double T = round_up(std::max(base, shaping), period());
    if (slope * (target - k) > 0.0 && slope * T > 3.0 * change) {
      T = std::max(2.0 * period(), std::floor(3.0 * change / std::abs(slope) / period()) * period());
    }
    if (T <= 0.0) T = period();
    // Rising while re-targeted below (slope away from the target), the cubic first overshoots
    // by up to ~slope T / 4; it should not run into the cap (k would kink there: an
    // acceleration step). Shorter ramps overshoot less; never shorter than the acceleration
    // bound allows (the shaping time above), at most 12 halvings.
    const double shortest = std::max(2.0 * period(), round_up(shaping, period()));
    if (slope > 0.0 && target < k && std::isfinite(speed_cap)) {
      for (int shorten = 0; shorten < 12 && T > shortest; ++shorten) {
        const Ramp trial{time, T, k, slope, target};
        double highest = k;
        for (int i = 1; i < 16; ++i) {
          double value = 0.0;
          double rate = 0.0;
          trial.evaluate(time + T * i / 48.0, value, rate);  // the overshoot is in the first third
          highest = std::max(highest, value);
        }
        if (highest <= speed_cap) break;
        T = std::max(shortest, round_up(0.5 * T, period()));
      }
    }
    ramp = Ramp{time, T, k, slope, target};
  }

  bool all_finite(const double* values, int count) const noexcept {
    for (int i = 0; i < count; ++i) {
      if (!std::isfinite(values[i])) return false;
    }
    return true;
  }

  void enter_hold(const double* position) noexcept {
    seek_pending = false;
    urgent = false;
    planned_limit = std::numeric_limits<double>::infinity();
    motion = Motion::kIdle;
    dynamics = Dynamics::kPath;
    offset_active = offset_frozen = false;
    ramp = Ramp{time, 0.0, 0.0, 0.0, 0.0};
    blend = Ramp{time, 0.0, 1.0, 0.0, 1.0};
    entry_unit = 0.0;
    for (int j = 0; j < dofs; ++j) {
      hold_position[j] = position[j];
      last_position[j] = position[j];
    }
  }

  // Arc length of the AL-DMP from the phase (Eq. 12).
  double arc_length_of(double x) const noexcept { return -length * std::log(x) / alpha_x; }
  double u_of(double x) const noexcept { return -std::log(x) / alpha_x; }

  // The path of the running motion at u (its start, its target goal): the reference table
  // (cubic Hermite in u) moved by the linearity of Eqs. (9)-(10) in y0 and g:
  //   y - g = c (y_ref - g_ref) + [exp(A u) (D, 0)]_0,  z = c z_ref + [exp(A u) (D, 0)]_1,
  // D = (y0 - g) - c (y0_ref - g_ref), c = (g - y0) / (g_ref - y0_ref) for goal-offset scaling
  // (also the scale of z0, as in start()) and 1 for fixed scaling.
  void reference_at(double u, double* y_out, double* z_out) const noexcept {
    const PrimitiveData& d = primitive.data();
    const double u_table = std::min(u, table_end);
    const double rest = u - u_table;
    const double position = u_table / table_step;
    const int i = std::clamp(static_cast<int>(position), 0, table_samples - 2);
    const double w = std::clamp(position - i, 0.0, 1.0);
    const double h = table_step;
    const double w2 = w * w;
    const double w3 = w2 * w;
    const double h00 = 2 * w3 - 3 * w2 + 1;
    const double h10 = w3 - 2 * w2 + w;
    const double h01 = 3 * w2 - 2 * w3;
    const double h11 = w3 - w2;
    const Flow tail = attractor_flow(alpha_z, beta_z, rest);
    const Flow flow = attractor_flow(alpha_z, beta_z, u);
    for (int j = 0; j < dofs; ++j) {
      const std::size_t a = static_cast<std::size_t>(i) * dofs + j;
      const std::size_t b = a + dofs;
      double y = h00 * table_y[a] + h10 * h * table_z[a] + h01 * table_y[b] + h11 * h * table_z[b];
      double z = h00 * table_z[a] + h10 * h * table_dz[a] + h01 * table_z[b] + h11 * h * table_dz[b];
      if (rest > 0.0) {  // beyond the table (a standard DMP's late phase): F ~ 0 there
        const double e = y - d.goal[j];
        y = d.goal[j] + tail.m00 * e + tail.m01 * z;
        z = tail.m10 * e + tail.m11 * z;
      }
      const double c =
          offset_scaling ? (goal_to[j] - run_start[j]) / (d.goal[j] - d.start[j]) : 1.0;
      const double D = (run_start[j] - goal_to[j]) - c * (d.start[j] - d.goal[j]);
      y_out[j] = goal_to[j] + c * (y - d.goal[j]) + flow.m00 * D;
      z_out[j] = c * z + flow.m10 * D;
    }
  }

  bool beyond_path() const noexcept {
    if (arc_length_model) return dynamics == Dynamics::kSettle;
    return solver.state()[2 * dofs] < end_phase;
  }

  MotionState public_state() const noexcept {
    switch (motion) {
      case Motion::kIdle: return MotionState::kIdle;
      case Motion::kStarting:
      case Motion::kRunning: return MotionState::kRunning;
      case Motion::kPausing:
      case Motion::kResuming:
        return beyond_path() ? MotionState::kSettling : MotionState::kRunning;
      case Motion::kPaused: return MotionState::kPaused;
      case Motion::kStopping: return MotionState::kStopping;
      case Motion::kSettling: return MotionState::kSettling;
      case Motion::kFinished: return MotionState::kFinished;
    }
    return MotionState::kIdle;
  }

  void build_reference_table();
  void build_timing_table();
};

void Stepper::Impl::build_timing_table() {
  timing_samples = std::max(1025, 20 * primitive.timing_basis_count() + 1);
  timing_step = 1.0 / (timing_samples - 1);
  timing_fitted.assign(timing_samples, 0.0);
  timing_fitted_rate.assign(timing_samples, 0.0);
  timing_arc.assign(timing_samples, 0.0);
  for (int i = 0; i < timing_samples; ++i) {
    const double x_t = std::exp(-alpha_x * i * timing_step);
    const BasisSpan span = primitive.timing_basis().evaluate(x_t, phi.data(), dphi.data());
    timing_fitted[i] = speed_reference * Basis::dot(span, phi.data(), speed_weights);
    timing_fitted_rate[i] =
        speed_reference * Basis::dot(span, dphi.data(), speed_weights) * (-alpha_x * x_t);
  }
  // s / L = int sdot / v_ref du, Simpson's rule per cell with the Hermite midpoint.
  for (int i = 1; i < timing_samples; ++i) {
    const double h = timing_step;
    const double f0 = timing_fitted[i - 1];
    const double f1 = timing_fitted[i];
    const double middle = 0.5 * (f0 + f1) + 0.125 * h * (timing_fitted_rate[i - 1] - timing_fitted_rate[i]);
    const double cell = h / 6.0 *
                        (speed_clamp(f0, speed_knee, nullptr) + 4.0 * speed_clamp(middle, speed_knee, nullptr) +
                         speed_clamp(f1, speed_knee, nullptr));
    timing_arc[i] = timing_arc[i - 1] + cell / speed_reference;
  }
}

void Stepper::Impl::build_reference_table() {
  const PrimitiveData& d = primitive.data();
  // u in [0, 1] on the path of an AL-DMP; a standard DMP's phase goes on: to x = 1e-3.
  table_end = arc_length_model ? 1.0 : std::max(1.0, std::log(1e3) / alpha_x);
  table_samples = arc_length_model ? 1025 : 2049;
  table_step = table_end / (table_samples - 1);
  const std::size_t size = static_cast<std::size_t>(table_samples) * dofs;
  table_y.assign(size, 0.0);
  table_z.assign(size, 0.0);
  table_dz.assign(size, 0.0);
  std::vector<double> state(2 * dofs + 1), k1(2 * dofs + 1), k2(2 * dofs + 1), k3(2 * dofs + 1),
      k4(2 * dofs + 1), trial(2 * dofs + 1);
  // d/du of (y, z, x) for the primitive's own start and goal (Eqs. 9-11 / 1-2, 5 over u).
  const auto rate = [&](const std::vector<double>& s, std::vector<double>& out) {
    const double x = s[2 * dofs];
    const BasisSpan span = primitive.basis().evaluate(x, phi.data());
    for (int j = 0; j < dofs; ++j) {
      double f = Basis::dot(span, phi.data(), weights.data() + j * basis_count);
      if (offset_scaling) f *= d.goal[j] - d.start[j];
      out[dofs + j] = alpha_z * (beta_z * (d.goal[j] - s[j]) - s[dofs + j]) + f;
      out[j] = s[dofs + j];
    }
    out[2 * dofs] = -alpha_x * x;
  };
  for (int j = 0; j < dofs; ++j) {
    state[j] = d.start[j];
    state[dofs + j] = arc_length_model ? length * d.start_tangent[j] : 0.0;  // Eq. (32)
  }
  state[2 * dofs] = 1.0;
  const int substeps = 4;
  const double h = table_step / substeps;
  const int n = 2 * dofs + 1;  // the table integrates in u = s / L: no timing clock
  for (int i = 0; i < table_samples; ++i) {
    rate(state, k1);
    for (int j = 0; j < dofs; ++j) {
      table_y[static_cast<std::size_t>(i) * dofs + j] = state[j];
      table_z[static_cast<std::size_t>(i) * dofs + j] = state[dofs + j];
      table_dz[static_cast<std::size_t>(i) * dofs + j] = k1[dofs + j];
    }
    if (i + 1 == table_samples) break;
    for (int step = 0; step < substeps; ++step) {  // classical Runge-Kutta
      rate(state, k1);
      for (int m = 0; m < n; ++m) trial[m] = state[m] + 0.5 * h * k1[m];
      rate(trial, k2);
      for (int m = 0; m < n; ++m) trial[m] = state[m] + 0.5 * h * k2[m];
      rate(trial, k3);
      for (int m = 0; m < n; ++m) trial[m] = state[m] + h * k3[m];
      rate(trial, k4);
      for (int m = 0; m < n; ++m) state[m] += h / 6.0 * (k1[m] + 2 * k2[m] + 2 * k3[m] + k4[m]);
    }
  }
  // Own peaks at speed scale 1: AL-DMP ydot = y' sdot, yddot = y'' sdot^2 + y' sddot
  // (Eqs. 28-29) with the executed speed and sddot = dsdot/dx xdot; DMP ydot = z / tau,
  // yddot = (dz/du) / tau^2.
  peak_velocity = Eigen::VectorXd::Zero(dofs);
  peak_acceleration = Eigen::VectorXd::Zero(dofs);
  if (time_phase) {
    build_timing_table();
    profile_samples = timing_samples;
    profile_step = timing_step;
    profile_rate = speed_reference / length;  // du_t/dt = k v_ref / L (= k / T when fitted)
    profile_v.assign(static_cast<std::size_t>(timing_samples) * dofs, 0.0);
    profile_a.assign(static_cast<std::size_t>(timing_samples) * dofs, 0.0);
    // Along the executed timing: at clock u, s = timing_arc L; y', y'' from the path table.
    for (int i = 0; i < timing_samples; ++i) {
      double slope = 0.0;
      const double sdot = speed_clamp(timing_fitted[i], speed_knee, &slope);
      const double sddot = slope * timing_fitted_rate[i] * speed_reference / length;
      const double position = std::clamp(timing_arc[i], 0.0, 1.0) / table_step;
      const int cell = std::clamp(static_cast<int>(position), 0, table_samples - 2);
      const double w = std::clamp(position - cell, 0.0, 1.0);
      for (int j = 0; j < dofs; ++j) {
        const std::size_t a = static_cast<std::size_t>(cell) * dofs + j;
        const double z = (1 - w) * table_z[a] + w * table_z[a + dofs];
        const double dz = (1 - w) * table_dz[a] + w * table_dz[a + dofs];
        const std::size_t node = static_cast<std::size_t>(i) * dofs + j;
        profile_v[node] = sdot / length * z;  // signed (seeks compare velocities)
        profile_a[node] = std::abs(sdot * sdot / (length * length) * dz + sddot / length * z);
        peak_velocity[j] = std::max(peak_velocity[j], std::abs(profile_v[node]));
        peak_acceleration[j] = std::max(peak_acceleration[j], profile_a[node]);
      }
    }
    return;
  }
  profile_samples = table_samples;
  profile_step = table_step;
  profile_rate = arc_length_model ? 0.0 : 1.0 / duration;  // AL-DMP: the largest sdot / L below
  profile_v.assign(static_cast<std::size_t>(table_samples) * dofs, 0.0);
  profile_a.assign(static_cast<std::size_t>(table_samples) * dofs, 0.0);
  for (int i = 0; i < table_samples; ++i) {
    const double u = i * table_step;
    const double x = std::exp(-alpha_x * u);
    double velocity_factor = 1.0 / duration;
    double acceleration_factor = 1.0 / (duration * duration);
    double tangent_rate = 0.0;
    if (arc_length_model) {
      const BasisSpan span = primitive.basis().evaluate(x, phi.data(), dphi.data());
      double slope_x = 0.0;
      const double sdot = executed_speed_at(span, x, &slope_x);
      const double sddot = slope_x * (-sdot * alpha_x * x / length);
      velocity_factor = sdot / length;
      acceleration_factor = sdot * sdot / (length * length);
      tangent_rate = sddot / length;
      profile_rate = std::max(profile_rate, sdot / length);
    }
    for (int j = 0; j < dofs; ++j) {
      const std::size_t a = static_cast<std::size_t>(i) * dofs + j;
      profile_v[a] = velocity_factor * table_z[a];  // signed (seeks compare velocities)
      profile_a[a] = std::abs(acceleration_factor * table_dz[a] + tangent_rate * table_z[a]);
      peak_velocity[j] = std::max(peak_velocity[j], std::abs(profile_v[a]));
      peak_acceleration[j] = std::max(peak_acceleration[j], profile_a[a]);
    }
  }
}

Stepper::Impl::Impl(Primitive p, const StepperOptions& o)
    : primitive(std::move(p)),
      options(o),
      dofs(primitive.dofs()),
      basis_count(primitive.basis_count()),
      arc_length_model(primitive.kind() == Kind::kAlDmp),
      time_phase(arc_length_model && primitive.data().timing == Timing::kTimePhase),
      offset_scaling(primitive.data().scaling == ForcingScaling::kGoalOffset),
      state_size(2 * primitive.dofs() + 2),
      solver(2 * primitive.dofs() + 2, &Impl::rhs_callback, this, o.integrator, o.period,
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
  speed_knee = kSpeedClampFraction * speed_reference;
  // Beyond the path: Eqs. (39)-(40) with tau = L / v_ref (= T by default, = L as in the
  // paper when v_ref = 1).
  settle_tau = arc_length_model ? length / speed_reference : duration;
  settle_tau_run = settle_tau;
  weights.resize(static_cast<std::size_t>(dofs) * basis_count);
  for (int j = 0; j < dofs; ++j) {
    for (int i = 0; i < basis_count; ++i) weights[j * basis_count + i] = d.weights(j, i);
  }
  speed_weights = d.speed_weights.data();
  accel_weights = d.accel_weights.data();
  metric.assign(dofs, 1.0);
  if (arc_length_model) metric.assign(d.metric.data(), d.metric.data() + dofs);
  // Room for either basis (the timing basis may have more functions than the path's).
  const int largest_basis = std::max(basis_count, primitive.timing_basis_count());
  phi.assign(largest_basis, 0.0);
  dphi.assign(largest_basis, 0.0);
  derivative.assign(state_size, 0.0);
  last_good.assign(state_size, 0.0);
  goal_now.assign(dofs, 0.0);
  run_start.assign(d.start.data(), d.start.data() + dofs);
  goal_from.assign(d.goal.data(), d.goal.data() + dofs);
  goal_to = goal_from;
  goal_rate0.assign(dofs, 0.0);
  hold_position = run_start;
  last_position = run_start;
  for (auto* v : {&offset_p0, &offset_v0, &offset_a0, &pub_p, &pub_v, &pub_a, &nom_p, &nom_v,
                  &nom_a, &off_v}) {
    v->assign(dofs, 0.0);
  }
  build_reference_table();
  const auto bound_of = [&](const Eigen::VectorXd& given, const Eigen::VectorXd& peak,
                            const char* name) {
    Eigen::VectorXd bound = given.size() == 0 ? peak : given;
    if (bound.size() != dofs) {
      throw Error(std::string("stepper: ") + name + " needs " + std::to_string(dofs) +
                  " values, got " + std::to_string(given.size()));
    }
    for (int j = 0; j < dofs; ++j) {
      if (!(bound[j] > 0.0) || !std::isfinite(bound[j])) {
        if (given.size() != 0) {
          throw Error(std::string("stepper: ") + name + "[" + std::to_string(j) +
                      "] must be positive and finite, got " + std::to_string(bound[j]));
        }
      }
    }
    const double largest = std::isfinite(bound.maxCoeff()) && bound.maxCoeff() > 0.0
                               ? bound.maxCoeff()
                               : 1.0;
    for (int j = 0; j < dofs; ++j) {
      if (!(bound[j] >= 1e-3 * largest) || !std::isfinite(bound[j])) bound[j] = 1e-3 * largest;
    }
    return bound;
  };
  velocity_bound = bound_of(o.velocity_bound, peak_velocity, "velocity_bound");
  acceleration_bound = bound_of(o.acceleration_bound, peak_acceleration, "acceleration_bound");
  for (int j = 0; j < dofs; ++j) {
    speed_shaping = std::max(speed_shaping, peak_velocity[j] / acceleration_bound[j]);
  }
  urgent_bound.assign(static_cast<std::size_t>(dofs), 0.0);
}

Stepper::Stepper(Primitive primitive, StepperOptions options) {
  if (!(options.period > 0.0) || !std::isfinite(options.period)) {
    throw Error("stepper: period must be positive, got " + std::to_string(options.period));
  }
  for (double value : {options.start_ramp_time, options.speed_ramp_time,
                       options.goal_time_constant, options.blend_min_time,
                       options.acceleration_blend_time}) {
    if (!(value >= 0.0) || !std::isfinite(value)) {
      throw Error("stepper: ramp, blend and goal times must be >= 0 and finite");
    }
  }
  if (options.erk_order < 2 || options.erk_order > 8) {
    throw Error("stepper: erk_order must be 2..8, got " + std::to_string(options.erk_order));
  }
  impl_ = std::make_unique<Impl>(std::move(primitive), options);
  // Warm up: the first evolve of ERKStep allocates, so run one step here, then go idle.
  Impl& s = *impl_;
  s.motion = Motion::kRunning;
  double* y = s.solver.state();
  for (int j = 0; j < s.dofs; ++j) {
    y[j] = s.run_start[j];
    y[s.dofs + j] = 0.0;
  }
  y[2 * s.dofs] = 1.0;
  y[2 * s.dofs + 1] = 0.0;
  s.solver.reset(0.0);
  s.solver.advance(s.period());
  y[2 * s.dofs] = 1.0;
  y[2 * s.dofs + 1] = 0.0;
  for (int j = 0; j < s.dofs; ++j) y[j] = s.run_start[j];
  s.solver.reset(0.0);
  s.enter_hold(s.run_start.data());
  s.dirty = true;
}

Stepper::~Stepper() = default;

const Primitive& Stepper::primitive() const noexcept { return impl_->primitive; }
const StepperOptions& Stepper::options() const noexcept { return impl_->options; }
MotionState Stepper::state() const noexcept { return impl_->public_state(); }
double Stepper::time() const noexcept { return impl_->time; }
const Eigen::VectorXd& Stepper::peak_velocity() const noexcept { return impl_->peak_velocity; }
const Eigen::VectorXd& Stepper::peak_acceleration() const noexcept {
  return impl_->peak_acceleration;
}
const Eigen::VectorXd& Stepper::velocity_bound() const noexcept { return impl_->velocity_bound; }
const Eigen::VectorXd& Stepper::acceleration_bound() const noexcept {
  return impl_->acceleration_bound;
}
long Stepper::solver_errors() const noexcept { return impl_->solver.error_count(); }

Setpoint Stepper::make_setpoint() const {
  Setpoint setpoint;
  setpoint.position = Eigen::Map<const Eigen::VectorXd>(impl_->last_position.data(), impl_->dofs);
  setpoint.velocity = Eigen::VectorXd::Zero(impl_->dofs);
  setpoint.acceleration = Eigen::VectorXd::Zero(impl_->dofs);
  setpoint.path_velocity = Eigen::VectorXd::Zero(impl_->dofs);
  setpoint.path_acceleration = Eigen::VectorXd::Zero(impl_->dofs);
  return setpoint;
}

CommandResult Stepper::start(const double* position, const double* velocity, const double* goal,
                             const double* acceleration) noexcept {
  Impl& s = *impl_;
  const int d = s.dofs;
  if ((position && !s.all_finite(position, d)) || (velocity && !s.all_finite(velocity, d)) ||
      (goal && !s.all_finite(goal, d)) || (acceleration && !s.all_finite(acceleration, d))) {
    return CommandResult::kNonFinite;
  }
  const PrimitiveData& data = s.primitive.data();
  s.published_now(s.pub_p.data(), s.pub_v.data(), s.pub_a.data());
  if (position) std::copy(position, position + d, s.pub_p.begin());
  if (velocity) std::copy(velocity, velocity + d, s.pub_v.begin());
  if (acceleration) std::copy(acceleration, acceleration + d, s.pub_a.begin());
  double* y = s.solver.state();
  for (int j = 0; j < d; ++j) {
    s.run_start[j] = s.pub_p[j];
    s.goal_to[j] = s.goal_from[j] = goal ? goal[j] : data.goal[j];
    y[j] = s.pub_p[j];
    y[d + j] = 0.0;
  }
  y[2 * d] = 1.0;
  y[2 * d + 1] = 0.0;  // the timing clock starts with the motion
  s.goal_t0 = s.time;
  s.goal_tau = 0.0;
  s.goal_changed = false;
  std::fill(s.goal_rate0.begin(), s.goal_rate0.end(), 0.0);
  s.motion = Motion::kStarting;
  s.seek_pending = false;
  s.urgent = false;
  s.dynamics = Dynamics::kPath;
  s.offset_active = s.offset_frozen = false;
  s.blend = Ramp{s.time, 0.0, 1.0, 0.0, 1.0};
  s.entry_unit = 0.0;
  s.chord_length = 0.0;
  s.planned_limit = std::numeric_limits<double>::infinity();
  const double target = std::min(s.speed_target, s.speed_cap);
  s.ramp = Ramp{s.time, 0.0, target, 0.0, target};
  if (s.arc_length_model) {
    // z = L y'(0) (Eq. 32), scaled like Eq. (3) for goal-offset scaling.
    double along = 0.0;
    double norm = 0.0;
    for (int j = 0; j < d; ++j) {
      const double c = s.offset_scaling
                           ? (s.goal_to[j] - s.run_start[j]) / (data.goal[j] - data.start[j])
                           : 1.0;
      y[d + j] = s.length * data.start_tangent[j] * c;
      const double tangent = y[d + j] / s.length;
      along += s.metric[j] * s.pub_v[j] * tangent;
      norm += s.metric[j] * tangent * tangent;
    }
    // The entry arc speed: the velocity's component along the start tangent (>= 0), at most
    // the speed at which the attractor's correction of a start away from the demonstrated
    // one, |d2y/du2| <= alpha_z beta_z |D_j| (D as in reference_at), stays within A_j.
    double entry = norm > 0.0 ? std::max(0.0, along / norm) : 0.0;
    for (int j = 0; j < d; ++j) {
      const double c = s.offset_scaling
                           ? (s.goal_to[j] - s.run_start[j]) / (data.goal[j] - data.start[j])
                           : 1.0;
      const double D = std::abs((s.run_start[j] - s.goal_to[j]) - c * (data.start[j] - data.goal[j]));
      if (D > 0.0) {
        entry = std::min(entry, s.length * std::sqrt(s.acceleration_bound[j] / (s.alpha_z * s.beta_z * D)));
      }
    }
    if (entry > 0.0 && target > 1e-6) {
      s.entry_unit = entry / target;
      double shaping = 0.0;
      for (int j = 0; j < d; ++j) {
        shaping = std::max(shaping, entry * std::abs(y[d + j] / s.length) / s.acceleration_bound[j]);
      }
      s.blend = Ramp{s.time,
                     round_up(std::max(s.options.speed_ramp_time, 1.5 * shaping), s.period()), 0.0,
                     0.0, 1.0};
    } else {
      // From rest over start_ramp_time, longer where k' ydot / k would exceed A (fast speed
      // scales, or a path that does not start at rest). Both timings' fits account for the
      // default ramp's lag (FitOptions::start_ramp_time); it also lets a speed cap learn from
      // the first ticks before the speed scale reaches it.
      // Within the limit ahead from the start (else the first tick would re-plan the ramp).
      s.planned_limit = s.lookahead();
      const double first = std::min(target, s.planned_limit);
      const double shaping = 1.5 * first * s.unit_speed_ratio();
      s.ramp = Ramp{s.time, round_up(std::max(s.options.start_ramp_time, shaping), s.period()),
                    0.0, 0.0, first};
      if (s.time_phase) {
        // The clock runs with k, so a ramp R lags it by k1 R / 2 of real time; the fit models
        // the default ramp's lag only. A longer ramp (a path that starts moving) would delay the
        // whole motion by the difference: the clock starts that much ahead instead (the speed
        // still ramps from 0), and from the ramp's end on it is where the fit put it.
        const double extra = 0.5 * (s.ramp.duration - s.options.start_ramp_time);
        if (extra > 0.0) y[2 * d + 1] = std::min(1.0, first * extra * s.speed_reference / s.length);
      }
    }
  }
  s.dirty = true;
  // From a moving state, the rest of the published state (velocity across the tangent, a
  // standard DMP's whole velocity, the acceleration) is an offset blended out. From rest the
  // primitive starts as the model says (a standard DMP with its own initial acceleration,
  // Eq. 1 at t = 0; rollouts and envelopes depend on it).
  bool at_rest = true;
  for (int j = 0; j < d; ++j) at_rest = at_rest && s.pub_v[j] == 0.0 && s.pub_a[j] == 0.0;
  if (!at_rest) s.set_offset(s.pub_p.data(), s.pub_v.data(), s.pub_a.data(), false);
  return CommandResult::kAccepted;
}

CommandResult Stepper::set_goal(const double* goal) noexcept {
  Impl& s = *impl_;
  if (goal == nullptr || !s.all_finite(goal, s.dofs)) return CommandResult::kNonFinite;
  if (s.motion == Motion::kIdle) return CommandResult::kNotApplicable;
  s.goal_at(s.time, s.goal_now.data(), s.off_v.data());
  double shaping = 0.0;
  for (int j = 0; j < s.dofs; ++j) {
    shaping = std::max(shaping, std::abs(goal[j] - s.goal_now[j]) / s.acceleration_bound[j]);
    s.goal_from[j] = s.goal_now[j];
    s.goal_to[j] = goal[j];
    s.goal_rate0[j] = s.goal_tau > 0.0 ? s.off_v[j] : 0.0;
  }
  s.goal_t0 = s.time;
  s.goal_changed = true;
  // The filtered goal has |g''| = |dg| / T_g^2 at the change (from rest): T_g >= sqrt(|dg| / A).
  s.goal_tau = s.options.goal_time_constant > 0.0
                   ? std::max(s.options.goal_time_constant, std::sqrt(shaping))
                   : 0.0;
  if (s.motion == Motion::kFinished) s.motion = Motion::kSettling;
  s.dirty = true;
  return CommandResult::kAccepted;
}

CommandResult Stepper::set_speed_scale(double scale) noexcept {
  Impl& s = *impl_;
  if (!std::isfinite(scale)) return CommandResult::kNonFinite;
  if (scale < 0.0) return CommandResult::kOutOfRange;
  s.speed_target = scale;
  if (s.moving_state()) s.replan_speed(s.options.speed_ramp_time);
  return CommandResult::kAccepted;
}

CommandResult Stepper::pause() noexcept {
  Impl& s = *impl_;
  switch (s.motion) {
    case Motion::kIdle:
    case Motion::kStopping: return CommandResult::kNotApplicable;
    case Motion::kPausing:
    case Motion::kPaused:
      s.resume_after_seek = false;  // a seek through rest stays paused
      return CommandResult::kAccepted;  // idempotent
    default: break;
  }
  s.motion = Motion::kPausing;
  s.replan_speed(s.options.speed_ramp_time);
  return CommandResult::kAccepted;
}

CommandResult Stepper::resume() noexcept {
  Impl& s = *impl_;
  if (s.motion != Motion::kPausing && s.motion != Motion::kPaused) {
    return CommandResult::kNotApplicable;
  }
  if (s.seek_pending) {  // the seek happens at rest first; then this resume
    s.resume_after_seek = true;
    return CommandResult::kAccepted;
  }
  s.motion = Motion::kResuming;
  s.unfreeze_offset();
  s.replan_speed(s.options.speed_ramp_time);
  return CommandResult::kAccepted;
}

CommandResult Stepper::stop() noexcept {
  Impl& s = *impl_;
  if (s.motion == Motion::kIdle || s.motion == Motion::kStopping) {
    return CommandResult::kAccepted;  // idempotent
  }
  s.motion = Motion::kStopping;
  s.seek_pending = false;
  s.replan_speed(s.options.speed_ramp_time);
  return CommandResult::kAccepted;
}

CommandResult Stepper::seek_phase(double phase) noexcept {
  Impl& s = *impl_;
  if (!std::isfinite(phase)) return CommandResult::kNonFinite;
  const double lowest = s.arc_length_model ? s.end_phase : 0.0;
  if (!(phase > lowest * (1.0 - 1e-12) && phase <= 1.0)) return CommandResult::kOutOfRange;
  if (s.motion == Motion::kIdle || s.motion == Motion::kStopping) {
    return CommandResult::kNotApplicable;
  }
  const int d = s.dofs;
  s.published_now(s.pub_p.data(), s.pub_v.data(), s.pub_a.data());
  if (s.seek_pending) {  // still pausing for an earlier seek: this one replaces it
    s.pending_phase = phase;
    return CommandResult::kAccepted;
  }
  if (s.motion != Motion::kPaused && s.seek_velocity_mismatch(phase) > kSeekThroughRest) {
    // Through rest (see seek_pending): pause now, seek when paused.
    if (!s.seek_pending) s.resume_after_seek = s.motion != Motion::kPausing;
    s.seek_pending = true;
    s.pending_phase = phase;
    if (s.motion != Motion::kPausing) {
      s.motion = Motion::kPausing;
      s.replan_speed(s.options.speed_ramp_time);
    }
    return CommandResult::kAccepted;
  }
  s.seek_pending = false;
  // The nominal joins the path towards the target goal: the goal filter is complete from now
  // on (what it had left is part of the offset), else the attractor would pull towards g(t).
  s.goal_from = s.goal_to;
  std::fill(s.goal_rate0.begin(), s.goal_rate0.end(), 0.0);
  if (s.goal_changed && !s.offset_scaling) {
    // After a goal change the path is the demonstrated one towards the new goal (translated
    // so that it ends there): the path from the old start would carry the attractor's
    // correction of the start-goal difference, |d2y/du2| ~ alpha_z beta_z |D|, at the path's
    // beginning (goal-offset scaling has D = 0 by construction).
    const PrimitiveData& data = s.primitive.data();
    for (int j = 0; j < d; ++j) s.run_start[j] = s.goal_to[j] - (data.goal[j] - data.start[j]);
    s.goal_changed = false;
  }
  double* y = s.solver.state();
  s.reference_at(s.u_of(phase), y, y + d);
  y[2 * d] = phase;
  // Time-phase timing: the clock moves to the earliest time the fitted timing is at this arc
  // length (within kSeekArcTolerance: in a dwell the fitted arc length creeps by ~1e-5 L, and
  // the clock must land at the dwell's beginning), so that the rest of the motion keeps the
  // demonstration's timing from there.
  if (s.time_phase) y[2 * d + 1] = s.timing_of_arc(s.u_of(phase) - kSeekArcTolerance);
  s.dynamics = Dynamics::kPath;
  s.dirty = true;
  if (s.motion == Motion::kSettling || s.motion == Motion::kFinished) {
    s.motion = (s.arc_length_model || phase >= s.end_phase) ? Motion::kRunning : Motion::kSettling;
  }
  // A speed ramp under way (e.g. the 10 ms start ramp, made for the slow start of the path)
  // is re-planned for the speed at the new phase, from k' = 0: its k' ydot / k term at the new
  // phase would be another speed's (the acceleration this changes is in the offset below).
  if (s.motion != Motion::kPaused && !s.ramp.done(s.time)) {
    double k = 0.0;
    double slope = 0.0;
    s.speed_scale_at(s.time, k, slope);
    s.ramp = Ramp{s.time, 0.0, k, 0.0, k};
    s.replan_speed(s.options.speed_ramp_time);
  }
  s.set_offset(s.pub_p.data(), s.pub_v.data(), s.pub_a.data(), s.motion == Motion::kPaused);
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
  if (s.motion == Motion::kIdle) return CommandResult::kNotApplicable;
  s.published_now(s.pub_p.data(), s.pub_v.data(), s.pub_a.data());
  double k = 0.0;
  double slope = 0.0;
  s.speed_scale_at(s.time, k, slope);
  // Nearly stopped: the measured velocity is noise. Compared with the executed speed scale
  // (and a floor), never with the commanded one (0 after a speed 0).
  const double planned = std::max(k, std::min(s.ramp.k1, s.speed_cap));
  const bool carries = k > std::max(kResetSpeedFloor, 0.05 * planned);
  for (int j = 0; j < d; ++j) {
    s.pub_p[j] = position[j];
    if (carries) {
      const double bound = s.peak_velocity[j] * std::max(1.0, k) + s.velocity_bound[j];
      s.pub_v[j] = std::clamp(velocity[j], -bound, bound);
    }
  }
  if (s.motion == Motion::kFinished) s.motion = Motion::kSettling;
  s.set_offset(s.pub_p.data(), s.pub_v.data(), s.pub_a.data(), s.motion == Motion::kPaused);
  return CommandResult::kAccepted;
}

CommandResult Stepper::hold(const double* position) noexcept {
  Impl& s = *impl_;
  if (position == nullptr || !s.all_finite(position, s.dofs)) return CommandResult::kNonFinite;
  s.enter_hold(position);
  return CommandResult::kAccepted;
}

void Stepper::set_planning_limits(const Eigen::VectorXd& velocity, const Eigen::VectorXd& acceleration) {
  Impl& s = *impl_;
  const int d = s.dofs;
  if (velocity.size() == 0 && acceleration.size() == 0) {
    s.allowed.clear();
    s.allowed_levels = 0;
    if (s.motion != Motion::kIdle) s.update_planned_limit();  // lifted (re-planned if it bound)
    return;
  }
  for (const Eigen::VectorXd* limit : {&velocity, &acceleration}) {
    if (limit->size() != d) {
      throw Error("stepper: planning limits need " + std::to_string(d) + " values, got " +
                  std::to_string(limit->size()));
    }
    for (int j = 0; j < d; ++j) {
      if (!((*limit)[j] > 0.0)) {
        throw Error("stepper: planning limit [" + std::to_string(j) + "] must be positive, got " +
                    std::to_string((*limit)[j]));
      }
    }
  }
  const int n = s.profile_samples;
  int levels = 1;
  while ((1 << levels) <= n) ++levels;
  s.allowed.assign(static_cast<std::size_t>(levels) * n, std::numeric_limits<double>::infinity());
  for (int i = 0; i < n; ++i) {
    double k = std::numeric_limits<double>::infinity();
    for (int j = 0; j < d; ++j) {
      const std::size_t a = static_cast<std::size_t>(i) * d + j;
      if (s.profile_v[a] != 0.0) k = std::min(k, velocity[j] / std::abs(s.profile_v[a]));
      if (s.profile_a[a] > 0.0) k = std::min(k, std::sqrt(acceleration[j] / s.profile_a[a]));
    }
    s.allowed[static_cast<std::size_t>(i)] = k;
  }
  for (int l = 1; l < levels; ++l) {
    const std::size_t row = static_cast<std::size_t>(l) * n;
    const std::size_t below = static_cast<std::size_t>(l - 1) * n;
    const int half = 1 << (l - 1);
    for (int i = 0; i + (1 << l) <= n; ++i) {
      s.allowed[row + i] = std::min(s.allowed[below + i], s.allowed[below + i + half]);
    }
  }
  s.allowed_levels = levels;
  if (s.motion != Motion::kIdle) s.update_planned_limit();
}

double Stepper::speed_limit_ahead() const noexcept { return impl_->planned_limit; }

CommandResult Stepper::set_urgent_ramps(const double* acceleration) noexcept {
  Impl& s = *impl_;
  if (acceleration == nullptr) {
    s.urgent = false;
    return CommandResult::kAccepted;
  }
  for (int j = 0; j < s.dofs; ++j) {
    if (!std::isfinite(acceleration[j])) return CommandResult::kNonFinite;
    if (!(acceleration[j] > 0.0)) return CommandResult::kOutOfRange;
  }
  std::copy(acceleration, acceleration + s.dofs, s.urgent_bound.begin());
  s.urgent = true;
  if (s.motion != Motion::kIdle && s.motion != Motion::kPaused) s.replan_speed(s.options.speed_ramp_time);
  return CommandResult::kAccepted;
}

CommandResult Stepper::set_speed_cap(double cap) noexcept {
  Impl& s = *impl_;
  if (std::isnan(cap)) return CommandResult::kNonFinite;
  if (cap < 0.0) return CommandResult::kOutOfRange;
  if (cap == s.speed_cap) return CommandResult::kAccepted;
  if (s.motion == Motion::kIdle || s.motion == Motion::kPaused) {
    s.speed_cap = cap;
    return CommandResult::kAccepted;
  }
  double k = 0.0;
  double slope = 0.0;
  s.speed_scale_at(s.time, k, slope);
  if (cap < k) {
    // A limit demands it at once: k steps to the cap (the velocity steps by that ratio), and
    // the acceleration step this causes is blended out (position, offset velocity kept).
    s.published_now(s.pub_p.data(), s.pub_v.data(), s.pub_a.data());
    for (int j = 0; j < s.dofs; ++j) {
      double op, ov, oa;
      s.offset_at(s.time, j, op, ov, oa);
      s.off_v[j] = ov;
    }
    const bool frozen = s.offset_frozen;
    s.speed_cap = cap;
    s.ramp = Ramp{s.time, 0.0, cap, 0.0, cap};
    s.replan_speed(s.options.speed_ramp_time);
    s.nominal_now(s.nom_p.data(), s.nom_v.data(), s.nom_a.data());
    for (int j = 0; j < s.dofs; ++j) s.pub_v[j] = s.nom_v[j] + s.off_v[j];
    s.set_offset(s.pub_p.data(), s.pub_v.data(), s.pub_a.data(), frozen);
    return CommandResult::kAccepted;
  }
  const double before = std::min({s.state_speed_target(), s.speed_cap, s.planned_limit});
  s.speed_cap = cap;
  const double after = std::min({s.state_speed_target(), s.speed_cap, s.planned_limit});
  // Only a change of the executed target re-plans (no integrator re-initialization either).
  if (after != before || s.ramp.k1 > cap) s.replan_speed(s.options.speed_ramp_time);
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
  double* y = s.solver.state();
  if (s.motion != Motion::kIdle) {
    s.update_planned_limit();  // Inf without planning limits: a limit switched off is lifted
    std::copy(y, y + s.state_size, s.last_good.begin());
    if (s.dirty) {
      s.solver.reset(s.time);
      s.dirty = false;
    }
    const int flag = s.solver.advance(next_time);
    if (flag != 0 || !s.all_finite(y, s.state_size)) {
      // Hold the last good state (finite phase) and the last published position.
      result = flag != 0 ? StepResult::kSolverFailure : StepResult::kNonFinite;
      std::copy(s.last_good.begin(), s.last_good.end(), y);
      s.tick = next_tick;
      s.time = next_time;
      s.enter_hold(s.last_position.data());
      s.dirty = true;
    }
  }
  s.tick = next_tick;
  s.time = next_time;

  double factor = 0.0;
  if (s.motion == Motion::kIdle) {
    for (int j = 0; j < d; ++j) {
      out.position[j] = s.hold_position[j];
      out.velocity[j] = 0.0;
      out.acceleration[j] = 0.0;
    }
    out.phase = y[2 * d];
    out.path_velocity.setZero();
    out.path_acceleration.setZero();
    out.arc_speed = 0.0;
    out.speed_scale = 0.0;
    out.speed_scale_rate = 0.0;
  } else {
    std::copy(s.last_position.begin(), s.last_position.end(), s.pub_p.begin());  // last published
    factor = s.nominal_now(s.nom_p.data(), s.nom_v.data(), s.nom_a.data());
    if (s.offset_active && !s.offset_frozen && !s.offset_moving(s.time)) s.offset_active = false;
    double speed = 0.0;
    double chord = 0.0;
    for (int j = 0; j < d; ++j) {
      double op, ov, oa;
      s.offset_at(s.time, j, op, ov, oa);
      const double position = s.nom_p[j] + op;
      const double velocity = s.nom_v[j] + ov;
      const double step_length = position - s.last_position[j];
      chord += step_length * step_length;
      speed += s.metric[j] * velocity * velocity;
      out.position[j] = position;
      out.velocity[j] = velocity;
      out.acceleration[j] = s.nom_a[j] + oa;
      s.last_position[j] = position;
    }
    if (out.path_velocity.size() == d && out.path_acceleration.size() == d) {
      for (int j = 0; j < d; ++j) {
        out.path_velocity[j] = s.nom_v[j];
        out.path_acceleration[j] = s.nom_a[j];
      }
    }
    if (!s.all_finite(out.position.data(), d) || !s.all_finite(out.velocity.data(), d) ||
        !s.all_finite(out.acceleration.data(), d) || !std::isfinite(speed) ||
        !std::isfinite(chord)) {
      // Finite state, non-finite setpoint (overflow in Eq. 38): hold as for a solver failure.
      result = StepResult::kNonFinite;
      std::copy(s.last_good.begin(), s.last_good.end(), y);
      s.enter_hold(s.pub_p.data());
      s.dirty = true;
      for (int j = 0; j < d; ++j) {
        out.position[j] = s.hold_position[j];
        out.velocity[j] = 0.0;
        out.acceleration[j] = 0.0;
      }
      out.phase = y[2 * d];
      out.path_velocity.setZero();
      out.path_acceleration.setZero();
      out.arc_speed = 0.0;
      out.speed_scale = 0.0;
      out.speed_scale_rate = 0.0;
      out.time = s.time;
      out.tick = s.tick;
      out.state = s.public_state();
      out.arc_length = s.arc_length_model ? s.arc_length_of(y[2 * d]) : s.chord_length;
      return result;
    }
    s.chord_length += std::sqrt(chord);
    double k = 0.0;
    double slope = 0.0;
    s.speed_scale_at(s.time, k, slope);
    out.speed_scale = k;
    out.speed_scale_rate = slope;
    out.phase = y[2 * d];
    out.arc_speed = (s.arc_length_model && s.dynamics == Dynamics::kPath && !s.offset_active)
                        ? factor * s.length
                        : std::sqrt(speed);

    // Automatic transitions at the end of the tick.
    if (s.arc_length_model && s.dynamics == Dynamics::kPath &&
        (y[2 * d] <= s.end_phase || s.timing_done(y[2 * d + 1]))) {
      // End of the demonstrated path (or, with time-phase timing, of the demonstrated time):
      // Eqs. (39)-(40), z = tau ydot / k so that the velocity
      // (k / tau) z is kept; the acceleration mismatch of the switch is blended out.
      double stiffness = 0.0;
      for (int j = 0; j < d; ++j) {
        stiffness = std::max(stiffness, std::abs(s.goal_to[j] - y[j]) / s.acceleration_bound[j]);
      }
      s.settle_tau_run = std::max(s.settle_tau, std::sqrt(s.alpha_z * s.beta_z * stiffness));
      for (int j = 0; j < d; ++j) {
        s.pub_p[j] = out.position[j];
        s.pub_v[j] = out.velocity[j];
        s.pub_a[j] = out.acceleration[j];
        y[d + j] = k > 1e-9 ? s.settle_tau_run * s.nom_v[j] / k : 0.0;
      }
      s.dynamics = Dynamics::kSettle;
      s.dirty = true;
      // The path is complete (its phase says so to the setpoint and to seeks).
      y[2 * d] = std::min(y[2 * d], s.end_phase);
      if (s.motion == Motion::kRunning) s.motion = Motion::kSettling;
      s.set_offset(s.pub_p.data(), s.pub_v.data(), s.pub_a.data(), s.offset_frozen);
    }
    if (!s.arc_length_model && y[2 * d] < kPhaseFlush && y[2 * d] != 0.0) {
      y[2 * d] = 0.0;  // no denormals: F(x) ~ x is 0 here
      s.dirty = true;
    }
    const bool ramp_done = s.ramp.done(s.time);
    switch (s.motion) {
      case Motion::kStarting:
        if (ramp_done && s.blend.done(s.time)) {
          s.motion = s.beyond_path() ? Motion::kSettling : Motion::kRunning;
        }
        break;
      case Motion::kResuming:
        if (ramp_done) s.motion = s.beyond_path() ? Motion::kSettling : Motion::kRunning;
        break;
      case Motion::kRunning:
        if (s.beyond_path()) s.motion = Motion::kSettling;
        break;
      case Motion::kPausing:
        if (ramp_done && k == 0.0 && !s.offset_moving(s.time)) {
          s.motion = Motion::kPaused;
          if (s.seek_pending) {  // at rest now: the seek, then the resume it stood for
            s.seek_pending = false;
            seek_phase(s.pending_phase);
            if (s.resume_after_seek) resume();
          }
        }
        break;
      case Motion::kStopping:
        if (ramp_done && k == 0.0 && !s.offset_moving(s.time)) {
          s.enter_hold(s.last_position.data());
        }
        break;
      default: break;
    }
    if (s.motion == Motion::kSettling && !s.offset_active) {
      // |y - g| and tau |ydot| against a fraction of L (in the metric) for an AL-DMP; of the
      // larger of |g - y0| and the distance travelled for a standard DMP (a closed motion has
      // g = y0).
      double offset = 0.0;
      double motion = 0.0;
      double span = 0.0;
      for (int j = 0; j < d; ++j) {
        const double m = s.metric[j];
        offset += m * (y[j] - s.goal_to[j]) * (y[j] - s.goal_to[j]);
        motion += m * out.velocity[j] * out.velocity[j];
        span += (s.goal_to[j] - s.run_start[j]) * (s.goal_to[j] - s.run_start[j]);
      }
      const double reference =
          s.arc_length_model ? s.length : std::max({std::sqrt(span), s.chord_length, 1e-12});
      const double tau = s.arc_length_model ? s.settle_tau : s.duration;
      if (std::sqrt(offset) <= s.options.finish_tolerance * reference &&
          tau * std::sqrt(motion) <= s.options.finish_tolerance * reference) {
        s.motion = Motion::kFinished;
      }
    }
  }
  out.time = s.time;
  out.tick = s.tick;
  out.state = s.public_state();
  // AL-DMP: from the phase (Eq. 12) also at rest, so that a finished stop keeps the arc length
  // where it stopped (the distance travelled, chord_length, is another quantity).
  out.arc_length = s.arc_length_model ? s.arc_length_of(y[2 * d]) : s.chord_length;
  return result;
}

}  // namespace aldmp
