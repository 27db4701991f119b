#include "stepper/timing_table.hpp"

#include <cmath>

namespace aldmp::detail {

namespace {
// A fitted end speed above this fraction of v_ref is a demonstration that ends moving (its path
// is completed at that speed beyond the demonstrated time).
constexpr double kEndsMovingFraction = 0.02;
}  // namespace

TimingTable::TimingTable(const Model& m, std::vector<double>& phi, std::vector<double>& dphi)
    : enabled_(m.time_phase) {
  if (!enabled_) return;
  const double alpha_x = m.alpha_x;
  samples_ = std::max(1025, 20 * m.primitive.timing_basis_count() + 1);
  step_ = 1.0 / (samples_ - 1);
  fitted_.assign(samples_, 0.0);
  fitted_rate_.assign(samples_, 0.0);
  arc_.assign(samples_, 0.0);
  for (int i = 0; i < samples_; ++i) {
    const double x_t = std::exp(-alpha_x * i * step_);
    const BasisSpan span = m.primitive.timing_basis().evaluate(x_t, phi.data(), dphi.data());
    fitted_[i] = m.speed_reference * Basis::dot(span, phi.data(), m.speed_weights);
    fitted_rate_[i] =
        m.speed_reference * Basis::dot(span, dphi.data(), m.speed_weights) * (-alpha_x * x_t);
  }
  // s / L = int sdot / v_ref du, Simpson's rule per cell with the Hermite midpoint.
  const double knee = m.speed_knee;
  for (int i = 1; i < samples_; ++i) {
    const double h = step_;
    const double f0 = fitted_[i - 1];
    const double f1 = fitted_[i];
    const double middle = 0.5 * (f0 + f1) + 0.125 * h * (fitted_rate_[i - 1] - fitted_rate_[i]);
    const double cell = h / 6.0 *
                        (speed_clamp(f0, knee, nullptr) + 4.0 * speed_clamp(middle, knee, nullptr) +
                         speed_clamp(f1, knee, nullptr));
    arc_[i] = arc_[i - 1] + cell / m.speed_reference;
  }
  ends_at_rest_ = fitted_[samples_ - 1] < kEndsMovingFraction * m.speed_reference;
}

double TimingTable::clock_of_arc(double sigma) const noexcept {
  if (!(sigma > 0.0)) return 0.0;
  if (arc_[samples_ - 1] < sigma) return 1.0;
  int lo = 1;
  int hi = samples_ - 1;
  while (lo < hi) {  // smallest i with arc_[i] >= sigma
    const int mid = (lo + hi) / 2;
    if (arc_[mid] >= sigma) {
      hi = mid;
    } else {
      lo = mid + 1;
    }
  }
  const double below = arc_[lo - 1];
  const double w = (sigma - below) / (arc_[lo] - below);
  return (lo - 1 + std::clamp(w, 0.0, 1.0)) * step_;
}

}  // namespace aldmp::detail
