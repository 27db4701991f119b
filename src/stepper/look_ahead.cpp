#include "stepper/look_ahead.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "aldmp/error.hpp"

namespace aldmp::detail {

// Own peaks at speed scale 1: AL-DMP ydot = y' sdot, yddot = y'' sdot^2 + y' sddot (Eqs. 28-29)
// with the executed speed and sddot = dsdot/dx xdot; DMP ydot = z / tau, yddot = (dz/du) / tau^2.
LookAhead::LookAhead(const ReferenceTable& reference, const TimingTable& timing, Dynamics& dynamics)
    : dofs_(dynamics.model.dofs),
      peak_velocity_(Eigen::VectorXd::Zero(dofs_)),
      peak_acceleration_(Eigen::VectorXd::Zero(dofs_)) {
  if (dynamics.model.time_phase) {
    build_time_phase(reference, timing, dynamics.model);
  } else {
    build_path(reference, dynamics);
  }
}

void LookAhead::note_node(int i, int j, double velocity, double acceleration) noexcept {
  const std::size_t node = static_cast<std::size_t>(i) * dofs_ + j;
  v_[node] = velocity;
  a_[node] = acceleration;
  peak_velocity_[j] = std::max(peak_velocity_[j], std::abs(velocity));
  peak_acceleration_[j] = std::max(peak_acceleration_[j], std::abs(acceleration));
}

// Along the executed timing: at clock u, s = arc L; y', y'' from the path table.
void LookAhead::build_time_phase(const ReferenceTable& reference, const TimingTable& timing,
                                 const Model& m) {
  samples_ = timing.samples();
  step_ = timing.step();
  rate_ = m.speed_reference / m.length;  // du_t/dt = k v_ref / L (= k / T when fitted)
  v_.assign(static_cast<std::size_t>(samples_) * dofs_, 0.0);
  a_.assign(static_cast<std::size_t>(samples_) * dofs_, 0.0);
  for (int i = 0; i < samples_; ++i) {
    double slope = 0.0;
    const double sdot = speed_clamp(timing.fitted(i), m.speed_knee, &slope);
    const double sddot = slope * timing.fitted_rate(i) * m.speed_reference / m.length;
    const double position = std::clamp(timing.arc(i), 0.0, 1.0) / reference.step();
    const int cell = std::clamp(static_cast<int>(position), 0, reference.samples() - 2);
    const double w = std::clamp(position - cell, 0.0, 1.0);
    for (int j = 0; j < dofs_; ++j) {
      const double z = (1 - w) * reference.z(cell, j) + w * reference.z(cell + 1, j);
      const double dz = (1 - w) * reference.dz(cell, j) + w * reference.dz(cell + 1, j);
      note_node(i, j, sdot / m.length * z,
                sdot * sdot / (m.length * m.length) * dz + sddot / m.length * z);
    }
  }
}

void LookAhead::build_path(const ReferenceTable& reference, Dynamics& dynamics) {
  const Model& m = dynamics.model;
  samples_ = reference.samples();
  step_ = reference.step();
  rate_ = m.arc_length_model ? 0.0 : 1.0 / m.duration;  // AL-DMP: the largest sdot / L below
  v_.assign(static_cast<std::size_t>(samples_) * dofs_, 0.0);
  a_.assign(static_cast<std::size_t>(samples_) * dofs_, 0.0);
  for (int i = 0; i < samples_; ++i) {
    const double u = i * step_;
    const double x = std::exp(-m.alpha_x * u);
    double velocity_factor = 1.0 / m.duration;
    double acceleration_factor = 1.0 / (m.duration * m.duration);
    double tangent_rate = 0.0;
    if (m.arc_length_model) {
      const BasisSpan span =
          m.primitive.basis().evaluate(x, dynamics.phi.data(), dynamics.dphi.data());
      double slope_x = 0.0;
      const double sdot = dynamics.executed_speed_at(span, x, &slope_x);
      const double sddot = slope_x * (-sdot * m.alpha_x * x / m.length);
      velocity_factor = sdot / m.length;
      acceleration_factor = sdot * sdot / (m.length * m.length);
      tangent_rate = sddot / m.length;
      rate_ = std::max(rate_, sdot / m.length);
    }
    for (int j = 0; j < dofs_; ++j) {
      note_node(i, j, velocity_factor * reference.z(i, j),
                acceleration_factor * reference.dz(i, j) + tangent_rate * reference.z(i, j));
    }
  }
}

void LookAhead::set_limits(const Eigen::VectorXd& velocity, const Eigen::VectorXd& acceleration) {
  const int d = dofs_;
  if (velocity.size() == 0 && acceleration.size() == 0) {
    allowed_.clear();
    levels_ = 0;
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
  const int n = samples_;
  int levels = 1;
  while ((1 << levels) <= n) ++levels;
  allowed_.assign(static_cast<std::size_t>(levels) * n, std::numeric_limits<double>::infinity());
  for (int i = 0; i < n; ++i) {
    double k = std::numeric_limits<double>::infinity();
    for (int j = 0; j < d; ++j) {
      const std::size_t a = static_cast<std::size_t>(i) * d + j;
      if (v_[a] != 0.0) k = std::min(k, velocity[j] / std::abs(v_[a]));
      if (a_[a] != 0.0) k = std::min(k, std::sqrt(acceleration[j] / std::abs(a_[a])));
    }
    allowed_[static_cast<std::size_t>(i)] = k;
  }
  for (int l = 1; l < levels; ++l) {
    const std::size_t row = static_cast<std::size_t>(l) * n;
    const std::size_t below = static_cast<std::size_t>(l - 1) * n;
    const int half = 1 << (l - 1);
    for (int i = 0; i + (1 << l) <= n; ++i) {
      allowed_[row + i] = std::min(allowed_[below + i], allowed_[below + i + half]);
    }
  }
  levels_ = levels;
}

double LookAhead::smallest(double u, double reach) const noexcept {
  constexpr double kNone = std::numeric_limits<double>::infinity();
  const int n = samples_;
  const double first = std::floor(u / step_);
  const double last = std::ceil((u + reach * rate_) / step_);
  if (!(first < n)) return kNone;  // beyond the profile (a standard DMP's long tail)
  const int i0 = static_cast<int>(std::clamp(first, 0.0, n - 1.0));
  const int i1 = static_cast<int>(std::clamp(last, static_cast<double>(i0), n - 1.0));
  int level = 0;
  while ((2 << level) <= i1 - i0 + 1) ++level;
  const std::size_t row = static_cast<std::size_t>(level) * n;
  return std::min(allowed_[row + i0], allowed_[row + i1 + 1 - (1 << level)]);
}

}  // namespace aldmp::detail
