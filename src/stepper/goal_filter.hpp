#pragma once
// The goal filter of the Stepper, critically damped (C1: the goal's rate is continuous, so a
// goal change steps neither the acceleration nor the jerk): with e0 = from - to and r0 the rate
// at t0, g(t) = to + (e0 + (e0 / T_g + r0) t) exp(-t / T_g), t from t0.
#include <algorithm>
#include <cmath>
#include <vector>

#include <Eigen/Core>

namespace aldmp::detail {

class GoalFilter {
 public:
  explicit GoalFilter(const Eigen::VectorXd& goal);

  // The filtered goal (and its rate) at t.
  void at(double t, double* g, double* rate = nullptr) const noexcept {
    const double elapsed = std::max(0.0, t - t0_);
    const double T = tau_;
    const double decay = T > 0.0 ? std::exp(-elapsed / T) : 0.0;
    for (int j = 0; j < dofs_; ++j) {
      const double e0 = from_[j] - to_[j];
      const double slope = T > 0.0 ? e0 / T + rate0_[j] : 0.0;
      g[j] = to_[j] + (e0 + slope * elapsed) * decay;
      if (rate != nullptr) {
        rate[j] = T > 0.0 ? (rate0_[j] - slope * elapsed / T) * decay : 0.0;
      }
    }
  }
  // Where the filter goes.
  const double* target() const noexcept { return to_.data(); }
  double target(int j) const noexcept { return to_[j]; }
  // Whether set_goal() moved it since restart().
  bool changed() const noexcept { return changed_; }
  void forget_change() noexcept { changed_ = false; }

  // At `goal` from t on (a start).
  void restart(double t, const double* goal) noexcept;
  // Towards `goal` from t: time constant max(time_constant, sqrt(|dg_j| / A_j)) so that the
  // filtered goal's |g''| = |dg| / T_g^2 stays within A (0: a step).
  void retarget(double t, const double* goal, const Eigen::VectorXd& acceleration_bound,
                double time_constant) noexcept;
  // At its target at once (a seek: what it had left becomes part of the offset).
  void complete() noexcept;

 private:
  int dofs_;
  std::vector<double> from_, to_, rate0_;
  double t0_ = 0.0;
  double tau_ = 0.0;
  bool changed_ = false;  // since start(): a seek then runs the path towards the new goal
  std::vector<double> now_, rate_now_;  // scratch of retarget()
};

}  // namespace aldmp::detail
