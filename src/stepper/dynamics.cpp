#include "stepper/dynamics.hpp"

#include <algorithm>
#include <cmath>

namespace aldmp::detail {

Dynamics::Dynamics(const Model& m, const TimingTable& t, AccelerationSource a)
    : model(m),
      timing(t),
      slots(m.dofs),
      acceleration(a),
      settle_tau_run(m.settle_tau),
      start(m.primitive.data().start.data(), m.primitive.data().start.data() + m.dofs),
      phi(static_cast<std::size_t>(std::max(m.basis_count, m.primitive.timing_basis_count())), 0.0),
      dphi(phi.size(), 0.0) {}

double Dynamics::executed_speed_at(const BasisSpan& span, double x, double* derivative_x) noexcept {
  const Model& m = model;
  const double fitted = m.speed_reference * (1.0 + Basis::dot(span, phi.data(), m.speed_weights));
  const double fitted_slope =
      derivative_x != nullptr ? m.speed_reference * Basis::dot(span, dphi.data(), m.speed_weights)
                              : 0.0;
  const ExecutedSpeed e = executed_speed(fitted, fitted_slope, x, m.alpha_x, m.length,
                                         m.envelope_width, m.speed_floor);
  if (derivative_x != nullptr) *derivative_x = e.slope_x;
  return e.speed;
}

double Dynamics::time_phase_factor(double t, const double* y, double* ydot, double k,
                                   double k_rate, double& factor_rate, bool with_rate) noexcept {
  const Model& m = model;
  // T xdot_t = -k alpha_x x_t with T = L / v_ref (the duration when fitted; a v_ref scaled by
  // hand scales the whole motion's speed, as it does for arc-phase timing).
  const double clock_rate = k * m.speed_reference / m.length;
  ydot[slots.clock] = clock_rate;
  double fitted = 0.0;
  double fitted_rate = 0.0;
  timing.at(y[slots.clock], fitted, fitted_rate);
  double clamp_slope = 0.0;
  const double speed = speed_clamp(fitted, m.speed_knee, &clamp_slope);
  double b = 1.0;
  double b_rate = 0.0;
  entry_blend.evaluate(t, b, b_rate);
  const double unit = (1.0 - b) * entry_unit + b * speed;
  const double factor = k * unit / m.length;
  ydot[slots.phase] = -factor * m.alpha_x * y[slots.phase];  // Eq. (37)
  if (with_rate) {
    double speed_rate = 0.0;
    if (acceleration == AccelerationSource::kChainRule) {
      speed_rate = clamp_slope * fitted_rate * clock_rate;
    } else {  // Eq. (27) over the timing phase (a second basis evaluation; not the default)
      const double x_t = std::exp(-m.alpha_x * y[slots.clock]);
      const BasisSpan timing_span = m.primitive.timing_basis().evaluate(x_t, dphi.data());
      speed_rate = k * m.accel_reference * Basis::dot(timing_span, dphi.data(), m.accel_weights);
    }
    factor_rate = (k_rate * unit + k * (b_rate * (speed - entry_unit) + b * speed_rate)) / m.length;
  }
  return factor;
}

double Dynamics::arc_phase_factor(double t, const double* y, double* ydot, double k,
                                  double k_rate, double& factor_rate, bool with_rate,
                                  BasisSpan& span) noexcept {
  const Model& m = model;
  const double x = y[slots.phase];
  span = m.primitive.basis().evaluate(x, phi.data(), with_rate ? dphi.data() : nullptr);
  double speed_slope = 0.0;
  const double speed = executed_speed_at(span, x, with_rate ? &speed_slope : nullptr);
  double b = 1.0;
  double b_rate = 0.0;
  entry_blend.evaluate(t, b, b_rate);
  const double unit = (1.0 - b) * entry_unit + b * speed;  // executed sdot at k = 1
  const double factor = k * unit / m.length;               // sdot / L in Eqs. (35)-(37)
  ydot[slots.phase] = -factor * m.alpha_x * x;             // Eq. (37)
  if (with_rate) {
    double speed_rate = 0.0;  // d sdot(x) / dt
    if (acceleration == AccelerationSource::kChainRule) {
      speed_rate = speed_slope * ydot[slots.phase];
    } else {
      speed_rate = k * m.accel_reference * Basis::dot(span, phi.data(), m.accel_weights);
    }
    const double sddot = k_rate * unit + k * (b_rate * (speed - entry_unit) + b * speed_rate);
    factor_rate = sddot / m.length;
  }
  return factor;
}

void Dynamics::rhs(double t, const double* y, double* ydot, double k, double k_rate,
                   const double* g, double* factor_out, double* factor_rate_out,
                   bool with_rate) noexcept {
  const Model& m = model;
  const double* position = y;
  const double* z = y + slots.z;
  double* position_rate = ydot;
  double* z_rate = ydot + slots.z;
  double factor = 0.0;
  double factor_rate = 0.0;
  bool forcing = true;
  BasisSpan span{};
  ydot[slots.clock] = 0.0;  // the timing clock (set below for time-phase timing)
  if (equations == Equations::kSettle) {
    factor = k / settle_tau_run;
    factor_rate = k_rate / settle_tau_run;
    forcing = false;
    ydot[slots.phase] = 0.0;
  } else if (m.time_phase) {
    span = m.primitive.basis().evaluate(y[slots.phase], phi.data());
    factor = time_phase_factor(t, y, ydot, k, k_rate, factor_rate, with_rate);
  } else if (m.arc_length_model) {
    factor = arc_phase_factor(t, y, ydot, k, k_rate, factor_rate, with_rate, span);
  } else {
    span = m.primitive.basis().evaluate(y[slots.phase], phi.data());
    factor = k / m.duration;  // 1 / tau in Eqs. (1), (2), (5)
    factor_rate = k_rate / m.duration;
    ydot[slots.phase] = -factor * m.alpha_x * y[slots.phase];  // Eq. (5)
  }
  for (int j = 0; j < m.dofs; ++j) {
    double f = 0.0;
    if (forcing) {
      f = Basis::dot(span, phi.data(), m.weights.data() + j * m.basis_count) *
          (m.offset_scaling ? g[j] - start[j] : 1.0);
    }
    // Eq. (35) / (1): L zdot = sdot (alpha_z (beta_z (g - y) - z) + F)
    z_rate[j] = factor * (m.alpha_z * (m.beta_z * (g[j] - position[j]) - z[j]) + f);
    position_rate[j] = factor * z[j];  // Eq. (36) / (2)
  }
  if (factor_out) *factor_out = factor;
  if (factor_rate_out) *factor_rate_out = factor_rate;
}

double Dynamics::unit_rate(const double* y) noexcept {
  const Model& m = model;
  if (equations == Equations::kSettle) return 1.0 / settle_tau_run;
  if (m.time_phase) {
    double fitted = 0.0;
    double rate_u = 0.0;
    timing.at(y[slots.clock], fitted, rate_u);
    return speed_clamp(fitted, m.speed_knee, nullptr) / m.length;
  }
  if (m.arc_length_model) {
    const double x = y[slots.phase];
    const BasisSpan span = m.primitive.basis().evaluate(x, phi.data());
    return executed_speed_at(span, x, nullptr) / m.length;
  }
  return 1.0 / m.duration;
}

}  // namespace aldmp::detail
