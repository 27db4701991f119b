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
    ramp_.evaluate(t, k, slope);
    if (k > cap_) {
      k = cap_;
      slope = 0.0;
    }
  }

  double commanded() const noexcept { return commanded_; }
  void command(double scale) noexcept { commanded_ = scale; }
  double cap() const noexcept { return cap_; }
  void set_cap(double cap) noexcept { cap_ = cap; }
  const Ramp& ramp() const noexcept { return ramp_; }
  void set_ramp(const Ramp& ramp) noexcept { ramp_ = ramp; }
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
      ramp_ = Ramp::constant(time, target);
      return;
    }
    // 1.25: the unit velocity changes along the ramp.
    const double shaping = 1.5 * change * 1.25 * std::max(unit_ratio(), 0.0);
    double T = round_up(std::max(base, shaping), period);
    if (slope * (target - k) > 0.0 && std::abs(slope) * T > 3.0 * change) {
      T = std::max(2.0 * period, std::floor(3.0 * change / std::abs(slope) / period) * period);
    }
    if (T <= 0.0) T = period;
    ramp_ =
        Ramp{time, shorter_below_cap(time, period, T, k, slope, target, shaping), k, slope, target};
  }

 private:
  // Rising while re-targeted below (slope away from the target), the cubic first overshoots by
  // up to ~slope T / 4: a STOP in a start ramp would speed up (and run past its stop time), and
  // k would kink at the cap (an acceleration step). Shorter ramps overshoot less: halved until
  // the overshoot is within 5 % of the change and below the cap, never shorter than the
  // acceleration bound allows (the shaping time) or than 10 periods, at most 12 halvings. (A
  // ramp falling while re-targeted above, a RESUME in a fast pause, may still dip to 0 and be
  // clamped there: docs/design.md, "Limitations".)
  double shorter_below_cap(double time, double period, double T, double k, double slope,
                           double target, double shaping) const noexcept;

  double commanded_ = 1.0;  // the commanded speed scale (kept while paused or idle)
  double cap_ = std::numeric_limits<double>::infinity();
  Ramp ramp_;  // the planned speed scale; executed k = min(ramp, cap)
  // Urgent speed ramps (set_urgent_ramps): their per-DOF bound instead of the acceleration
  // bound, and no floor of speed_ramp_time.
  bool urgent_ = false;
  std::vector<double> urgent_bound_;
};

}  // namespace aldmp::detail
