#include "stepper/speed_ramp.hpp"

#include <cmath>

namespace aldmp::detail {

double SpeedRamp::shorter_below_cap(double time, double period, double T, double k, double slope,
                                    double target, double shaping) const noexcept {
  // Rising while re-targeted below: e.g. a STOP or a PAUSE in a start ramp.
  if (!(slope > 0.0 && target < k)) return T;
  // Beyond k by at most kAwayShare of the change (a STOP that speeds up runs past its stop
  // time), never into the cap; no shorter than the acceleration bound allows (the shaping time)
  // nor than the start ramp's own time scale (10 periods, StepperOptions::start_ramp_time's
  // default): faster changes of k step the velocity between ticks.
  constexpr double kAwayShare = 0.05;
  const double ceiling = std::min(cap_, k + kAwayShare * (k - target));
  const double shortest = std::max(10.0 * period, round_up(shaping, period));
  for (int shorten = 0; shorten < 12 && T > shortest; ++shorten) {
    const Ramp trial{time, T, k, slope, target};
    double highest = k;
    for (int i = 1; i < 16; ++i) {
      double value = 0.0;
      double rate = 0.0;
      trial.evaluate(time + T * i / 48.0, value, rate);  // the overshoot is in the first third
      highest = std::max(highest, value);
    }
    if (highest <= ceiling) break;
    T = std::max(shortest, round_up(0.5 * T, period));
  }
  return T;
}

}  // namespace aldmp::detail
