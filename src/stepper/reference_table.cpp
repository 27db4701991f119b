#include "stepper/reference_table.hpp"

#include <algorithm>
#include <cmath>

namespace aldmp::detail {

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

ReferenceTable::ReferenceTable(const Model& model, std::vector<double>& phi) : model_(model) {
  // u in [0, 1] on the path of an AL-DMP; a standard DMP's phase goes on: to x = 1e-3.
  end_ = model.arc_length_model ? 1.0 : std::max(1.0, std::log(1e3) / model.alpha_x);
  samples_ = model.arc_length_model ? 1025 : 2049;
  step_ = end_ / (samples_ - 1);
  const std::size_t size = static_cast<std::size_t>(samples_) * model.dofs;
  y_.assign(size, 0.0);
  z_.assign(size, 0.0);
  dz_.assign(size, 0.0);
  transform_.assign(static_cast<std::size_t>(model.dofs) * model.dofs, 0.0);
  offset_.assign(model.dofs, 0.0);
  velocity_.assign(model.dofs, 0.0);
  integrate(phi);
}

void ReferenceTable::integrate(std::vector<double>& phi) {
  const Model& m = model_;
  const PrimitiveData& d = m.primitive.data();
  const int dofs = m.dofs;
  const StateSlots slots(dofs);
  const int n = slots.size - 1;  // y, z, x in u = s / L: no timing clock
  std::vector<double> state(n), k1(n), k2(n), k3(n), k4(n), trial(n);
  // d/du of (y, z, x) for the primitive's own start and goal (Eqs. 9-11 / 1-2, 5 over u).
  const auto rate = [&](const std::vector<double>& s, std::vector<double>& out) {
    const double x = s[slots.phase];
    const BasisSpan span = m.primitive.basis().evaluate(x, phi.data());
    for (int j = 0; j < dofs; ++j) {
      double f = Basis::dot(span, phi.data(), m.weights.data() + j * m.basis_count);
      if (m.offset_scaling) f *= d.goal[j] - d.start[j];
      out[slots.z + j] = m.alpha_z * (m.beta_z * (d.goal[j] - s[j]) - s[slots.z + j]) + f;
      out[j] = s[slots.z + j];
    }
    out[slots.phase] = -m.alpha_x * x;
  };
  for (int j = 0; j < dofs; ++j) {
    state[j] = d.start[j];
    state[slots.z + j] = m.arc_length_model ? m.length * d.start_tangent[j] : 0.0;  // Eq. (32)
  }
  state[slots.phase] = 1.0;
  const int substeps = 4;
  const double h = step_ / substeps;
  for (int i = 0; i < samples_; ++i) {
    rate(state, k1);
    for (int j = 0; j < dofs; ++j) {
      y_[index(i, j)] = state[j];
      z_[index(i, j)] = state[slots.z + j];
      dz_[index(i, j)] = k1[slots.z + j];
    }
    if (i + 1 == samples_) break;
    for (int step = 0; step < substeps; ++step) {  // classical Runge-Kutta
      rate(state, k1);
      for (int r = 0; r < n; ++r) trial[r] = state[r] + 0.5 * h * k1[r];
      rate(trial, k2);
      for (int r = 0; r < n; ++r) trial[r] = state[r] + 0.5 * h * k2[r];
      rate(trial, k3);
      for (int r = 0; r < n; ++r) trial[r] = state[r] + h * k3[r];
      rate(trial, k4);
      for (int r = 0; r < n; ++r) state[r] += h / 6.0 * (k1[r] + 2 * k2[r] + 2 * k3[r] + k4[r]);
    }
  }
}

void ReferenceTable::at(double u, const double* start, const double* goal, double* y_out,
                        double* z_out) const noexcept {
  const Model& m = model_;
  const PrimitiveData& d = m.primitive.data();
  const double u_table = std::min(u, end_);
  const double rest = u - u_table;
  const double position = u_table / step_;
  const int i = std::clamp(static_cast<int>(position), 0, samples_ - 2);
  const double w = std::clamp(position - i, 0.0, 1.0);
  const double h = step_;
  const double w2 = w * w;
  const double w3 = w2 * w;
  const double h00 = 2 * w3 - 3 * w2 + 1;
  const double h10 = w3 - 2 * w2 + w;
  const double h01 = 3 * w2 - 2 * w3;
  const double h11 = w3 - w2;
  const Flow tail = attractor_flow(m.alpha_z, m.beta_z, rest);
  const Flow flow = attractor_flow(m.alpha_z, m.beta_z, u);
  for (int j = 0; j < m.dofs; ++j) {
    const std::size_t a = index(i, j);
    const std::size_t b = a + m.dofs;
    double y = h00 * y_[a] + h10 * h * z_[a] + h01 * y_[b] + h11 * h * z_[b];
    double z = h00 * z_[a] + h10 * h * dz_[a] + h01 * z_[b] + h11 * h * dz_[b];
    if (rest > 0.0) {  // beyond the table (a standard DMP's late phase): F ~ 0 there
      const double e = y - d.goal[j];
      y = d.goal[j] + tail.m00 * e + tail.m01 * z;
      z = tail.m10 * e + tail.m11 * z;
    }
    offset_[j] = y - d.goal[j];
    velocity_[j] = z;
  }
  const int n = m.dofs;
  m.path_transform(start, goal, transform_.data());
  for (int j = 0; j < n; ++j) {
    double mapped_start = 0.0;  // (S (y0_ref - g_ref))_j
    double mapped_offset = 0.0;
    double mapped_velocity = 0.0;
    for (int k = 0; k < n; ++k) {
      const double s = transform_[j * n + k];
      mapped_start += s * (d.start[k] - d.goal[k]);
      mapped_offset += s * offset_[k];
      mapped_velocity += s * velocity_[k];
    }
    const double D = (start[j] - goal[j]) - mapped_start;
    y_out[j] = goal[j] + mapped_offset + flow.m00 * D;
    z_out[j] = mapped_velocity + flow.m10 * D;
  }
}

}  // namespace aldmp::detail
