#include "stepper/speed_ramp.hpp"

#include <cmath>

namespace aldmp::detail {

double SpeedRamp::shorter_below_cap(double time, double period, double T, double k, double slope,
                                    double target, double shaping) const noexcept {
  // Rising while re-targeted below: e.g. a STOP or a PAUSE in a start ramp.
  if (!(slope > 0.0 && target < k)) return T;
  // Halved (at most 12 times, never below `shortest`) until the cubic stays below `ceiling`.
  const auto below = [&](double ceiling, double shortest) {
    double t = T;
    for (int shorten = 0; shorten < 12 && t > shortest; ++shorten) {
      const Ramp trial{time, t, k, slope, target};
      double highest = k;
      for (int i = 1; i < 16; ++i) {
        double value = 0.0;
        double rate = 0.0;
        trial.evaluate(time + t * i / 48.0, value, rate);  // the overshoot is in the first third
        highest = std::max(highest, value);
      }
      if (highest <= ceiling) break;
      t = std::max(shortest, round_up(0.5 * t, period));
    }
    return t;
  };
  const double shaping_time = round_up(shaping, period);
  // Never into the cap (k would kink there), as short as two periods if need be.
  const double under_cap =
      std::isfinite(cap_) ? below(cap_, std::max(2.0 * period, shaping_time)) : T;
  // Beyond k by at most kAwayShare of the change (a STOP that speeds up runs past its stop
  // time), no shorter than the start ramp's own time scale (10 periods, StepperOptions::
  // start_ramp_time's default): faster changes of k step the velocity between ticks.
  const double overshoot =
      below(k + kAwayShare * (k - target), std::max(10.0 * period, shaping_time));
  return std::min(under_cap, overshoot);
}

bool SpeedRamp::dips(double T, double k, double slope, double target) noexcept {
  // The cubic's minimum (end slope 0) is at u* = |slope| T / (3 |slope| T + 6 (target - k)),
  // evaluated without Ramp::evaluate's clamp at 0 (a short stretch below 0 is what it finds).
  const double fall = std::abs(slope) * T;
  const double lowest =
      Ramp{0.0, T, k, slope, target}.value(fall / (3.0 * fall + 6.0 * (target - k)));
  return lowest < k - kAwayShare * (target - k) || lowest <= 0.0;
}

}  // namespace aldmp::detail
