#pragma once
// Synthetic demonstrations for the timing claims of issue 11 (tests and bench/timing_accuracy):
// rest-to-rest minimum-jerk motions on a curved 2-DOF path and on a straight line, the paper's
// Fig. 1 warp of the curved one (speed x 2(t+1) exp((t+1)^2 - 2), abrupt end) and the curved
// one with a 0.3 s dwell half way. Sampled at `rate` Hz.
#include <algorithm>
#include <cmath>
#include <cstdio>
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
  for (int k = 0; k < samples; ++k)
    demo.positions.row(k) = path(parameter(demo.time[k])).transpose();
  demo.source = name;
  return demo;
}

// 1 s, minimum jerk along the curved path.
inline Demonstration curved(double rate = 1000.0) {
  return sampled(
      curved_path, [](double t) { return minimum_jerk(t); }, 1.0, rate, "curved");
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
  return sampled(
      straight_path, [](double t) { return minimum_jerk(t); }, 1.0, rate, "line");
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

// A wider family for the automatic timing basis (bench/timing_accuracy sweep): dwells of
// 0.1-0.8 s at 30-80 % of the curved path, rest to rest on each side; the same with the motion
// halted at full speed (no deceleration: the hardest profile a recording can have); a slow-start
// warp u = sqrt(t / T) and an exponential one, over 0.6-3 s.
inline std::vector<Demonstration> sweep(double rate = 1000.0) {
  std::vector<Demonstration> demos;
  for (const double rest : {0.1, 0.3, 0.8}) {
    for (const double at : {0.3, 0.5, 0.8}) {
      const auto smooth = [rest, at](double t) {
        if (t <= at) return at * minimum_jerk(t / at);
        if (t <= at + rest) return at;
        return at + (1.0 - at) * minimum_jerk((t - at - rest) / (1.0 - at));
      };
      char name[64];
      std::snprintf(name, sizeof name, "dwell %.1f s at %.0f %%", rest, 100 * at);
      demos.push_back(sampled(curved_path, smooth, 1.0 + rest, rate, name));
      const auto halted = [rest, at](double t) {
        const double moving = t <= at ? t : (t <= at + rest ? at : t - rest);
        return minimum_jerk(moving);
      };
      std::snprintf(name, sizeof name, "halt %.1f s at %.0f %%", rest, 100 * at);
      demos.push_back(sampled(curved_path, halted, 1.0 + rest, rate, name));
    }
  }
  for (const double duration : {0.6, 1.0, 3.0}) {
    char name[64];
    std::snprintf(name, sizeof name, "sqrt warp %.1f s", duration);
    demos.push_back(sampled(
        curved_path, [duration](double t) { return minimum_jerk(std::sqrt(t / duration)); },
        duration, rate, name));
    std::snprintf(name, sizeof name, "exp warp %.1f s", duration);
    demos.push_back(sampled(
        curved_path,
        [duration](double t) {
          return minimum_jerk((std::exp(2.0 * t / duration) - 1.0) / (std::exp(2.0) - 1.0));
        },
        duration, rate, name));
  }
  return demos;
}

}  // namespace aldmp::timing_demos
