#include "stepper/goal_filter.hpp"

namespace aldmp::detail {

GoalFilter::GoalFilter(const Eigen::VectorXd& goal)
    : dofs_(static_cast<int>(goal.size())),
      from_(goal.data(), goal.data() + goal.size()),
      to_(from_),
      rate0_(from_.size(), 0.0),
      now_(from_.size(), 0.0),
      rate_now_(from_.size(), 0.0) {}

void GoalFilter::restart(double t, const double* goal) noexcept {
  for (int j = 0; j < dofs_; ++j) to_[j] = from_[j] = goal[j];
  t0_ = t;
  tau_ = 0.0;
  changed_ = false;
  std::fill(rate0_.begin(), rate0_.end(), 0.0);
}

void GoalFilter::retarget(double t, const double* goal, const Eigen::VectorXd& acceleration_bound,
                          double time_constant) noexcept {
  at(t, now_.data(), rate_now_.data());
  double shaping = 0.0;
  for (int j = 0; j < dofs_; ++j) {
    shaping = std::max(shaping, std::abs(goal[j] - now_[j]) / acceleration_bound[j]);
    from_[j] = now_[j];
    to_[j] = goal[j];
    rate0_[j] = tau_ > 0.0 ? rate_now_[j] : 0.0;
  }
  t0_ = t;
  changed_ = true;
  tau_ = time_constant > 0.0 ? std::max(time_constant, std::sqrt(shaping)) : 0.0;
}

void GoalFilter::complete() noexcept {
  from_ = to_;
  std::fill(rate0_.begin(), rate0_.end(), 0.0);
}

}  // namespace aldmp::detail
