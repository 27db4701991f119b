#pragma once
// Synthetic demonstrations for the timing claims of issue 11 (tests and bench/timing_accuracy):
// rest-to-rest minimum-jerk motions on a curved 2-DOF path and on a straight line, the paper's
// Fig. 1 warp of the curved one (speed x 2(t+1) exp((t+1)^2 - 2), abrupt end) and the curved
// one with a 0.3 s dwell half way. Sampled at `rate` Hz.
#include <algorithm>
#include <cmath>
#include <functional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "aldmp/demonstration.hpp"

namespace aldmp::timing_demos {

inline double minimum_jerk(double u) {
  u = std::clamp(u, 0.0, 1.0);
  return u * u * u * (10.0 + u * (-15.0 + 6.0 * u));
}

// Path parameter p in [0, 1] -> position.
inline Eigen::VectorXd curved_path(double p) {
  Eigen::VectorXd y(2);
  y << 0.8 * p + 0.15 * std::sin(3.0 * p), 0.4 * std::sin(M_PI * p) - 0.2 * p;
  return y;
}
inline Eigen::VectorXd straight_path(double p) {
  Eigen::VectorXd y(2);
  y << 0.3 + 0.6 * p, -0.1 + 0.45 * p;
  return y;
}

inline Demonstration sampled(const std::function<Eigen::VectorXd(double)>& path,
                             const std::function<double(double)>& parameter, double duration,
                             double rate, const std::string& name) {
  const int samples = static_cast<int>(std::lround(duration * rate)) + 1;
  Demonstration demo;
  demo.time = Eigen::VectorXd::LinSpaced(samples, 0.0, duration);
  demo.positions.resize(samples, 2);
  for (int k = 0; k < samples; ++k) demo.positions.row(k) = path(parameter(demo.time[k])).transpose();
  demo.source = name;
  return demo;
}

// 1 s, minimum jerk along the curved path.
inline Demonstration curved(double rate = 1000.0) {
  return sampled(curved_path, [](double t) { return minimum_jerk(t); }, 1.0, rate, "curved");
}
// The same path with time warped as in the paper's Fig. 1: tau(t) = exp((t+1)^2 - 2) - exp(-1),
// dtau/dt = 2 (t+1) exp((t+1)^2 - 2); T = 0.5209 s where tau(T) = 1.
inline Demonstration warped(double rate = 1000.0) {
  const double duration = std::sqrt(2.0 + std::log(1.0 + std::exp(-1.0))) - 1.0;
  return sampled(
      curved_path,
      [](double t) { return minimum_jerk(std::exp((t + 1) * (t + 1) - 2.0) - std::exp(-1.0)); },
      duration, rate, "warped");
}
inline Demonstration line(double rate = 1000.0) {
  return sampled(straight_path, [](double t) { return minimum_jerk(t); }, 1.0, rate, "line");
}
// Half the curved path in 0.5 s, 0.3 s at rest, the other half in 0.5 s (rest to rest each).
inline Demonstration dwell(double rate = 1000.0) {
  return sampled(
      curved_path,
      [](double t) {
        if (t <= 0.5) return 0.5 * minimum_jerk(t / 0.5);
        if (t <= 0.8) return 0.5;
        return 0.5 + 0.5 * minimum_jerk((t - 0.8) / 0.5);
      },
      1.3, rate, "dwell");
}

inline std::vector<Demonstration> all(double rate = 1000.0) {
  return {curved(rate), warped(rate), line(rate), dwell(rate)};
}

}  // namespace aldmp::timing_demos
