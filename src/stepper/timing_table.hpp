#pragma once
// Time-phase timing of the Stepper, tabulated over the clock u_t in [0, 1] (uniform): the
// fitted speed v_ref sum v^s phi(x_t) and its d/du_t, exact at the nodes, cubic Hermite between
// (so the tick evaluates no second basis), and s / L of the executed (clamped) speed, for seeks.
#include <algorithm>
#include <vector>

#include "stepper/model.hpp"

namespace aldmp::detail {

class TimingTable {
 public:
  // Empty unless the model has time-phase timing; `phi`, `dphi` are basis scratch.
  TimingTable(const Model& model, std::vector<double>& phi, std::vector<double>& dphi);

  int samples() const noexcept { return samples_; }
  double step() const noexcept { return step_; }
  double fitted(int i) const noexcept { return fitted_[i]; }
  double fitted_rate(int i) const noexcept { return fitted_rate_[i]; }
  double arc(int i) const noexcept { return arc_[i]; }

  // The fitted time-phase speed at clock u (held beyond [0, 1]) and its d/du.
  void at(double u, double& fitted, double& rate_u) const noexcept {
    const double clamped = std::clamp(u, 0.0, 1.0);
    const double position = clamped / step_;
    const int i = std::min(static_cast<int>(position), samples_ - 2);
    const double w = position - i;
    const double h = step_;
    const double f0 = fitted_[i];
    const double f1 = fitted_[i + 1];
    const double d0 = fitted_rate_[i] * h;
    const double d1 = fitted_rate_[i + 1] * h;
    const double w2 = w * w;
    const double w3 = w2 * w;
    fitted = (2 * w3 - 3 * w2 + 1) * f0 + (w3 - 2 * w2 + w) * d0 + (3 * w2 - 2 * w3) * f1 +
             (w3 - w2) * d1;
    rate_u =
        (u < 0.0 || u > 1.0)
            ? 0.0
            : ((6 * w2 - 6 * w) * (f0 - f1) + (3 * w2 - 4 * w + 1) * d0 + (3 * w2 - 2 * w) * d1) /
                  h;
  }

  // The demonstrated time is over. A demonstration that ends at rest has s within the fit's
  // error of L then; one that ends moving goes on at its end speed (the speed is held beyond
  // u_t = 1) until s = L, at most one more T. Never without time-phase timing.
  bool done(double clock) const noexcept {
    if (!enabled_) return false;
    if (clock >= 2.0) return true;
    return clock >= 1.0 - 1e-12 && ends_at_rest_;
  }

  // The earliest clock at which the executed motion reaches s = sigma L (a seek).
  double clock_of_arc(double sigma) const noexcept;
  // s / L of the executed motion started at clock 0, at clock u in [0, 1] (linear between the
  // nodes, a catch-up's distance).
  double arc_at(double u) const noexcept {
    const double position = std::clamp(u, 0.0, 1.0) / step_;
    const int i = std::min(static_cast<int>(position), samples_ - 2);
    const double w = position - i;
    return (1.0 - w) * arc_[i] + w * arc_[i + 1];
  }

 private:
  bool enabled_;
  bool ends_at_rest_ = false;
  int samples_ = 0;
  double step_ = 0.0;
  std::vector<double> fitted_, fitted_rate_, arc_;
};

}  // namespace aldmp::detail
