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
      dphi(phi.size(), 0.0),
      transform(static_cast<std::size_t>(m.dofs) * m.dofs, 0.0),
      raw_forcing(m.dofs, 0.0),
      forcing(m.dofs, 0.0) {}

// F per DOF into `forcing`: sum w phi, times g - y0 for goal-offset scaling (Eq. 3), mapped by
// S(y0, g) for similarity scaling (spatial_scaling.hpp; S follows the filtered goal).
void Dynamics::forcing_terms(const BasisSpan& span, const double* g) noexcept {
  const Model& m = model;
  const int dofs = m.dofs;
  const int basis_count = m.basis_count;
  const double* weights = m.weights.data();
  const double* basis = phi.data();
  const double* y0 = start.data();
  if (!m.similarity) {
    for (int j = 0; j < dofs; ++j) {
      const double scale = m.offset_scaling ? g[j] - y0[j] : 1.0;
      forcing[j] = Basis::dot(span, basis, weights + j * basis_count) * scale;
    }
    return;
  }
  for (int j = 0; j < dofs; ++j)
    raw_forcing[j] = Basis::dot(span, basis, weights + j * basis_count);
  m.path_transform(y0, g, transform.data());
  for (int j = 0; j < dofs; ++j)
    forcing[j] = Model::apply(transform.data(), dofs, j, raw_forcing.data());
}

namespace {

// Time-phase timing: sdot = k v_ref clamp(sum v^s phi(x_t)) over the timing phase; returns
// sdot / L. (Internal linkage, so that the compiler inlines it into the one caller.)
double time_phase_factor(Dynamics& dynamics, double t, const double* y, double* ydot, double k,
                         double k_rate, double& factor_rate, bool with_rate) noexcept {
  const Model& m = dynamics.model;
  const StateSlots& slots = dynamics.slots;
  const double entry_unit = dynamics.entry_unit;
  std::vector<double>& dphi = dynamics.dphi;
  // T xdot_t = -k alpha_x x_t with T = L / v_ref (the duration when fitted; a v_ref scaled by
  // hand scales the whole motion's speed, as it does for arc-phase timing).
  const double clock_rate = k * m.speed_reference / m.length;
  ydot[slots.clock] = clock_rate;
  double fitted = 0.0;
  double fitted_rate = 0.0;
  dynamics.timing.at(y[slots.clock], fitted, fitted_rate);
  double clamp_slope = 0.0;
  const double speed = speed_clamp(fitted, m.speed_knee, &clamp_slope);
  double b = 1.0;
  double b_rate = 0.0;
  dynamics.entry_blend.evaluate(t, b, b_rate);
  double unit = (1.0 - b) * entry_unit + b * speed;
  double catch_up_rate = 0.0;  // d/dt of the catch-up's speed
  if (dynamics.catch_up.active()) {
    double catch_up_unit = 0.0;
    double catch_up_rate_u = 0.0;
    dynamics.catch_up.at(y[slots.clock], catch_up_unit, catch_up_rate_u);
    unit += m.speed_reference * catch_up_unit;
    catch_up_rate = m.speed_reference * catch_up_rate_u * clock_rate;
  }
  const double factor = k * unit / m.length;
  ydot[slots.phase] = -factor * m.alpha_x * y[slots.phase];  // Eq. (37)
  if (with_rate) {
    double speed_rate = 0.0;
    if (dynamics.acceleration == AccelerationSource::kChainRule) {
      speed_rate = clamp_slope * fitted_rate * clock_rate;
    } else {  // Eq. (27) over the timing phase (a second basis evaluation; not the default)
      const double x_t = std::exp(-m.alpha_x * y[slots.clock]);
      const BasisSpan timing_span = m.primitive.timing_basis().evaluate(x_t, dphi.data());
      speed_rate = k * m.accel_reference * Basis::dot(timing_span, dphi.data(), m.accel_weights);
    }
    factor_rate =
        (k_rate * unit + k * (b_rate * (speed - entry_unit) + b * speed_rate + catch_up_rate)) /
        m.length;
  }
  return factor;
}

// Arc-phase timing: the executed speed of Eq. (25) at the phase; returns sdot / L.
double arc_phase_factor(Dynamics& dynamics, double t, const double* y, double* ydot, double k,
                        double k_rate, double& factor_rate, bool with_rate,
                        BasisSpan& span) noexcept {
  const Model& m = dynamics.model;
  const StateSlots& slots = dynamics.slots;
  const double entry_unit = dynamics.entry_unit;
  const double x = y[slots.phase];
  span = m.primitive.basis().evaluate(x, dynamics.phi.data(),
                                      with_rate ? dynamics.dphi.data() : nullptr);
  double speed_slope = 0.0;
  const double speed = dynamics.executed_speed_at(span, x, with_rate ? &speed_slope : nullptr);
  double b = 1.0;
  double b_rate = 0.0;
  dynamics.entry_blend.evaluate(t, b, b_rate);
  const double unit = (1.0 - b) * entry_unit + b * speed;  // executed sdot at k = 1
  const double factor = k * unit / m.length;               // sdot / L in Eqs. (35)-(37)
  ydot[slots.phase] = -factor * m.alpha_x * x;             // Eq. (37)
  if (with_rate) {
    double speed_rate = 0.0;  // d sdot(x) / dt
    if (dynamics.acceleration == AccelerationSource::kChainRule) {
      speed_rate = speed_slope * ydot[slots.phase];
    } else {
      speed_rate = k * m.accel_reference * Basis::dot(span, dynamics.phi.data(), m.accel_weights);
    }
    const double sddot = k_rate * unit + k * (b_rate * (speed - entry_unit) + b * speed_rate);
    factor_rate = sddot / m.length;
  }
  return factor;
}

}  // namespace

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
  bool with_forcing = true;
  BasisSpan span{};
  ydot[slots.clock] = 0.0;  // the timing clock (set below for time-phase timing)
  if (equations == Equations::kSettle) {
    factor = k / settle_tau_run;
    factor_rate = k_rate / settle_tau_run;
    with_forcing = false;
    ydot[slots.phase] = 0.0;
  } else if (m.time_phase) {
    span = m.primitive.basis().evaluate(y[slots.phase], phi.data());
    factor = time_phase_factor(*this, t, y, ydot, k, k_rate, factor_rate, with_rate);
  } else if (m.arc_length_model) {
    factor = arc_phase_factor(*this, t, y, ydot, k, k_rate, factor_rate, with_rate, span);
  } else {
    span = m.primitive.basis().evaluate(y[slots.phase], phi.data());
    factor = k / m.duration;  // 1 / tau in Eqs. (1), (2), (5)
    factor_rate = k_rate / m.duration;
    ydot[slots.phase] = -factor * m.alpha_x * y[slots.phase];  // Eq. (5)
  }
  // Locals: the stores to ydot below could alias the model's members.
  const int dofs = m.dofs;
  const double alpha_z = m.alpha_z;
  const double beta_z = m.beta_z;
  if (with_forcing) forcing_terms(span, g);
  const double* forcing_term = forcing.data();
  for (int j = 0; j < dofs; ++j) {
    const double f = with_forcing ? forcing_term[j] : 0.0;
    // Eq. (35) / (1): L zdot = sdot (alpha_z (beta_z (g - y) - z) + F)
    z_rate[j] = factor * (alpha_z * (beta_z * (g[j] - position[j]) - z[j]) + f);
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
    double unit = speed_clamp(fitted, m.speed_knee, nullptr);
    if (catch_up.active()) {
      double catch_up_unit = 0.0;
      catch_up.at(y[slots.clock], catch_up_unit, rate_u);
      unit += m.speed_reference * catch_up_unit;
    }
    return unit / m.length;
  }
  if (m.arc_length_model) {
    const double x = y[slots.phase];
    const BasisSpan span = m.primitive.basis().evaluate(x, phi.data());
    return executed_speed_at(span, x, nullptr) / m.length;
  }
  return 1.0 / m.duration;
}

}  // namespace aldmp::detail
