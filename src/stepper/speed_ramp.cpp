#include "stepper/speed_ramp.hpp"

#include <cmath>

namespace aldmp::detail {

double SpeedRamp::shorter_below_cap(double time, double period, double T, double k, double slope,
                                    double target, double shaping) const noexcept {
  const double shortest = std::max(2.0 * period, round_up(shaping, period));
  if (!(slope > 0.0 && target < k && std::isfinite(cap_))) return T;
  for (int shorten = 0; shorten < 12 && T > shortest; ++shorten) {
    const Ramp trial{time, T, k, slope, target};
    double highest = k;
    for (int i = 1; i < 16; ++i) {
      double value = 0.0;
      double rate = 0.0;
      trial.evaluate(time + T * i / 48.0, value, rate);  // the overshoot is in the first third
      highest = std::max(highest, value);
    }
    if (highest <= cap_) break;
    T = std::max(shortest, round_up(0.5 * T, period));
  }
  return T;
}

}  // namespace aldmp::detail
