#pragma once
// The speed scale k of the Stepper: the commanded scale, an outside cap, urgent ramps, and the
// cubic ramp that follows them (C1, so the acceleration of Eq. (38) stays continuous).
#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include <Eigen/Core>

#include "stepper/model.hpp"

namespace aldmp::detail {

// Cubic Hermite ramp from (k0, k0') at t0 to (k1, 0) at t0 + duration.
struct Ramp {
  double t0 = 0.0;
  double duration = 0.0;
  double k0 = 0.0;
  double slope0 = 0.0;
  double k1 = 0.0;

  // A ramp that is done: k at `value` from t on.
  static Ramp constant(double t, double value) noexcept { return Ramp{t, 0.0, value, 0.0, value}; }

  bool done(double t) const noexcept { return duration <= 0.0 || t >= t0 + duration - 1e-12; }
  // The cubic at u = (t - t0) / duration in [0, 1], without evaluate()'s clamp at 0.
  double value(double u) const noexcept {
    const double u2 = u * u;
    const double u3 = u2 * u;
    return (2 * u3 - 3 * u2 + 1) * k0 + (u3 - 2 * u2 + u) * duration * slope0 +
           (3 * u2 - 2 * u3) * k1;
  }
  void evaluate(double t, double& k, double& slope) const noexcept {
    if (done(t)) {
      k = k1;
      slope = 0.0;
      return;
    }
    const double u = std::max(0.0, (t - t0) / duration);
    const double u2 = u * u;
    k = value(u);
    slope =
        ((6 * u2 - 6 * u) * k0 + (6 * u2 - 6 * u) * -k1) / duration + (3 * u2 - 4 * u + 1) * slope0;
    if (k < 0.0) {  // only after a retarget while already decelerating fast
      k = 0.0;
      slope = 0.0;
    }
  }
};

class SpeedRamp {
 public:
  explicit SpeedRamp(int dofs) : urgent_bound_(static_cast<std::size_t>(dofs), 0.0) {}

  // The executed speed scale k = min(ramp, cap) and dk/dt at t.
  void at(double t, double& k, double& slope) const noexcept {
    active(t).evaluate(t, k, slope);
    if (k > cap_) {
      k = cap_;
      slope = 0.0;
    }
  }

  double commanded() const noexcept { return commanded_; }
  void command(double scale) noexcept { commanded_ = scale; }
  double cap() const noexcept { return cap_; }
  void set_cap(double cap) noexcept { cap_ = cap; }
  // The ramp to the target (after the reversal, if there is one).
  const Ramp& ramp() const noexcept { return ramp_; }
  void set_ramp(const Ramp& ramp) noexcept {
    ramp_ = ramp;
    reversing_ = false;
  }
  bool done(double t) const noexcept { return ramp_.done(t); }

  bool urgent() const noexcept { return urgent_; }
  void end_urgent() noexcept { urgent_ = false; }
  void set_urgent(const double* acceleration) noexcept {
    std::copy(acceleration, acceleration + urgent_bound_.size(), urgent_bound_.begin());
    urgent_ = true;
  }
  // The per-DOF acceleration a speed ramp may add: the urgent one while set, else `bound`.
  double ramp_bound(int j, const Eigen::VectorXd& bound) const noexcept {
    return urgent_ ? urgent_bound_[static_cast<std::size_t>(j)] : bound[j];
  }

  // Re-plans from the current k and k' to `target`: C1, over max(base, 1.5 |dk| unit_ratio)
  // with unit_ratio() = max_j |v_unit_j| / A_j (called only when k changes) so that the k' ydot /
  // k term of the acceleration stays within A; shortened (never below two periods) where the
  // cubic would overshoot its target. Never steps k.
  template <class UnitRatio>
  void replan(double time, double period, double base, double target,
              UnitRatio&& unit_ratio) noexcept {
    if (urgent_) base = 2.0 * period;
    double k = 0.0;
    double slope = 0.0;
    at(time, k, slope);
    const double change = std::abs(target - k);
    if (change == 0.0 && slope == 0.0) {
      set_ramp(Ramp::constant(time, target));
      return;
    }
    const double ratio = unit_ratio();
    const double shaping = shaping_time(change, ratio);
    double T = round_up(std::max(base, shaping), period);
    if (slope * (target - k) > 0.0 && std::abs(slope) * T > 3.0 * change) {
      T = std::max(2.0 * period, std::floor(3.0 * change / std::abs(slope) / period) * period);
    }
    if (T <= 0.0) T = period;
    const Ramp under_way = active(time);
    reversing_ = false;
    if (!urgent_ && slope < 0.0 && target > k && dips(T, k, slope, target)) {
      reverse_first(under_way, time, period, base, k, slope, target, ratio);
      return;
    }
    ramp_ =
        Ramp{time, shorter_below_cap(time, period, T, k, slope, target, shaping), k, slope, target};
  }

 private:
  // The time within which a change of k keeps its k' ydot / k term within the bound (1.25: the
  // unit velocity changes along the ramp).
  static double shaping_time(double change, double unit_ratio) noexcept {
    return 1.5 * change * 1.25 * std::max(unit_ratio, 0.0);
  }
  // The piece of the ramp that sets k at t.
  const Ramp& active(double t) const noexcept {
    return reversing_ && !reversal_.done(t) ? reversal_ : ramp_;
  }
  // Rising while re-targeted below (slope away from the target), the cubic first overshoots by
  // up to ~slope T / 4: a STOP in a start ramp would speed up (and run past its stop time), and
  // k would kink at the cap (an acceleration step). Shorter ramps overshoot less: halved until
  // the overshoot is within 5 % of the change and below the cap, never shorter than the
  // acceleration bound allows (the shaping time) or than 10 periods, at most 12 halvings.
  double shorter_below_cap(double time, double period, double T, double k, double slope,
                           double target, double shaping) const noexcept;
  // Falling while re-targeted above (a RESUME in a fast pause), the cubic first dips by up to
  // ~|slope| T / 4, to k = 0 and a clamp there (an acceleration step) when the pause is far
  // along. True when the cubic over T dips below k by more than kAwayShare of the change.
  static bool dips(double T, double k, double slope, double target) noexcept;
  // Such a ramp in two pieces: first the fall is reversed, a cubic from (k, slope) to (k_m, 0)
  // over T1 = kReversalPeriods periods that falls monotonically (k_m = k - |slope| T1 / 3), then
  // the ramp from (k_m, 0) to the target. Where k_m would fall below a quarter of k (the fall is
  // nearly over), T1 is shortened to the whole periods within 2.25 k / |slope| (k_m >= k / 4;
  // its k'' ~ 10.7 / T1^2 of the change against a pause's 6 / T^2); below two periods, the ramp
  // under way is kept to its end (a pause's: k = 0 for an instant, with k' = 0) and the ramp to
  // the target starts from there. k stays C1 throughout.
  void reverse_first(const Ramp& under_way, double time, double period, double base, double k,
                     double slope, double target, double unit_ratio) noexcept {
    double reversal_time = round_up(kReversalPeriods * period, period);
    if (k - std::abs(slope) * reversal_time / 3.0 < 0.25 * k) {
      reversal_time = std::floor(2.25 * k / std::abs(slope) / period) * period;
    }
    if (reversal_time >= 2.0 * period) {
      reversal_ = Ramp{time, reversal_time, k, slope, k - std::abs(slope) * reversal_time / 3.0};
    } else {
      reversal_ = under_way;  // to its end
    }
    reversing_ = true;
    const double from = reversal_.k1;
    const double begin = reversal_.t0 + std::max(reversal_.duration, 0.0);
    const double T = std::max(
        round_up(std::max(base, shaping_time(std::abs(target - from), unit_ratio)), period),
        period);
    ramp_ = Ramp{begin, T, from, 0.0, target};
  }
  static constexpr double kAwayShare = 0.05;
  static constexpr double kReversalPeriods = 20.0;

  double commanded_ = 1.0;  // the commanded speed scale (kept while paused or idle)
  double cap_ = std::numeric_limits<double>::infinity();
  Ramp ramp_;  // the planned speed scale; executed k = min(ramp, cap)
  // While reversing_: the first piece of a two-piece ramp (reverse_first), then ramp_.
  bool reversing_ = false;
  Ramp reversal_;
  // Urgent speed ramps (set_urgent_ramps): their per-DOF bound instead of the acceleration
  // bound, and no floor of speed_ramp_time.
  bool urgent_ = false;
  std::vector<double> urgent_bound_;
};

}  // namespace aldmp::detail
