#pragma once
// Shared helpers of the core tests: bundled data, synthetic demonstrations, measures.
#include <cmath>
#include <functional>
#include <random>
#include <string>

#include <Eigen/Core>

#include "aldmp/demonstration.hpp"
#include "aldmp/fit.hpp"
#include "aldmp/rollout.hpp"

namespace aldmp::test {

inline std::string data_file(const std::string& name) {
  return std::string(ALDMP_DATA_DIR) + "/" + name;
}

inline double minimum_jerk(double u) {
  u = std::clamp(u, 0.0, 1.0);
  return u * u * u * (10.0 + u * (-15.0 + 6.0 * u));
}

// A demonstration y(t) = path(timing(t)) sampled at `rate` Hz over [0, duration].
inline Demonstration sample(const std::function<Eigen::VectorXd(double)>& path,
                            const std::function<double(double)>& timing, double duration,
                            double rate) {
  const int samples = static_cast<int>(std::lround(duration * rate)) + 1;
  Demonstration demo;
  demo.time = Eigen::VectorXd::LinSpaced(samples, 0.0, duration);
  const Eigen::VectorXd first = path(timing(0.0));
  demo.positions.resize(samples, first.size());
  for (int k = 0; k < samples; ++k) demo.positions.row(k) = path(timing(demo.time[k])).transpose();
  demo.source = "synthetic";
  return demo;
}

// A planar arc of radius `radius` over `angle` radians, rest-to-rest in `duration` seconds.
inline Demonstration arc_demo(double radius, double angle, double duration, double rate) {
  return sample(
      [&](double u) {
        Eigen::VectorXd y(2);
        y << radius * std::cos(angle * u), radius * std::sin(angle * u);
        return y;
      },
      [&](double t) { return minimum_jerk(t / duration); }, duration, rate);
}

inline Demonstration with_noise(Demonstration demo, double sigma, unsigned seed) {
  std::mt19937 generator(seed);
  std::normal_distribution<double> noise(0.0, sigma);
  for (Eigen::Index k = 0; k < demo.positions.rows(); ++k) {
    for (Eigen::Index j = 0; j < demo.positions.cols(); ++j)
      demo.positions(k, j) += noise(generator);
  }
  return demo;
}

inline double relative_difference(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
  return (a - b).norm() / a.norm();
}

}  // namespace aldmp::test
