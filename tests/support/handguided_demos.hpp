#pragma once
// Hand-guided-like recordings for issue 24 (tests and bench/handguided.cpp): a planar path in
// 3-D (z varies by ~1 mm), L 0.2-0.3 m, recorded at 1 kHz with rests of 1-3 s at both ends and
// pauses of 0.2-2 s mid-path (each segment rest to rest, minimum jerk), white jitter of 10-100 um
// per coordinate at rest plus a slow drift, and a small tremor in motion. The noise-free motion
// (`truth`) comes with it, so that a fit can be measured against what the hand did.
#include <algorithm>
#include <cmath>
#include <random>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "aldmp/demonstration.hpp"

namespace aldmp::handguided {

struct Recording {
  Demonstration recording;     // what the sensor gave
  Demonstration truth;         // the motion without jitter, drift and tremor
  double length = 0.0;         // L of the truth's path [m]
  double motion_start = 0.0;   // end of the leading rest [s]
  double motion_end = 0.0;     // start of the trailing rest [s]
  std::vector<double> pauses;  // durations of the pauses mid-path [s]
  Eigen::Vector3d goal;        // the truth's final position
  double sigma_rest = 0.0;     // white jitter at rest, per coordinate [m]
  double sigma_motion = 0.0;   // white jitter in motion, per coordinate [m]
};

inline double minimum_jerk(double u) {
  u = std::clamp(u, 0.0, 1.0);
  return u * u * u * (10.0 + u * (-15.0 + 6.0 * u));
}

// Planar shapes, parameter p in [0, 1], in the plane's own (a, b) coordinates (unit scale).
inline Eigen::Vector2d shape_point(int shape, double p) {
  switch (shape % 4) {
    case 0:  // S curve
      return {p, 0.35 * std::sin(2.0 * M_PI * p)};
    case 1:  // a loop
      return {p + 0.25 * std::sin(2.0 * M_PI * p), 0.3 * (1.0 - std::cos(2.0 * M_PI * p))};
    case 2:  // hook
      return {0.8 * std::sin(0.75 * M_PI * p), 0.6 * (1.0 - std::cos(0.75 * M_PI * p)) - 0.2 * p};
    default:  // a "2": arc then a straight stroke
      return p < 0.6
                 ? Eigen::Vector2d(0.3 * std::sin(M_PI * p / 0.6), 0.3 * std::cos(M_PI * p / 0.6))
                 : Eigen::Vector2d(-(p - 0.6) / 0.4 * 0.3, -0.3);
  }
}

// Seed and shape pick the path, the rests, the pauses and the noise; `motion` is the time
// spent moving [s] (the recording is longer by its rests and pauses).
inline Recording recording(unsigned seed, int shape, double motion) {
  std::mt19937 random(seed);
  const auto uniform = [&](double lo, double hi) {
    return std::uniform_real_distribution<double>(lo, hi)(random);
  };
  std::normal_distribution<double> gauss(0.0, 1.0);
  constexpr double kRate = 1000.0;
  // The path: the shape in a tilted plane, sampled densely, scaled to L in [0.2, 0.3] m.
  const double target_length = uniform(0.2, 0.3);
  const double tilt = uniform(0.0, 2e-3);  // rad: z varies ~1 mm over the path
  const double heading = uniform(0.0, 2.0 * M_PI);
  const Eigen::Vector3d origin(uniform(0.3, 0.5), uniform(-0.2, 0.2), uniform(0.1, 0.3));
  constexpr int kDense = 4001;
  std::vector<Eigen::Vector3d> dense(kDense);
  std::vector<double> dense_arc(kDense, 0.0);
  for (int i = 0; i < kDense; ++i) {
    const Eigen::Vector2d q = shape_point(shape, double(i) / (kDense - 1));
    const double a = std::cos(heading) * q.x() - std::sin(heading) * q.y();
    const double b = std::sin(heading) * q.x() + std::cos(heading) * q.y();
    dense[i] = Eigen::Vector3d(a, b, tilt * a + 2e-3 * std::sin(3.0 * q.x()));
    if (i > 0) dense_arc[i] = dense_arc[i - 1] + (dense[i] - dense[i - 1]).norm();
  }
  const double scale = target_length / dense_arc.back();
  const auto at_arc = [&](double s) {  // the path at arc-length fraction s in [0, 1]
    const double a = std::clamp(s, 0.0, 1.0) * dense_arc.back();
    const auto it = std::upper_bound(dense_arc.begin(), dense_arc.end(), a);
    const int i = std::clamp(static_cast<int>(it - dense_arc.begin()), 1, kDense - 1);
    const double w = (a - dense_arc[i - 1]) / std::max(dense_arc[i] - dense_arc[i - 1], 1e-300);
    return Eigen::Vector3d(origin + scale * ((1 - w) * dense[i - 1] + w * dense[i]));
  };
  // The timing: rests, pauses at random fractions of the path, minimum jerk per segment with a
  // duration proportional to its length (the hand's speed varies by segment by +-30 %).
  Recording out;
  const double lead = uniform(1.0, 3.0);
  const double trail = uniform(1.0, 3.0);
  const int pause_count = static_cast<int>(seed % 3);
  std::vector<double> cuts{0.0};
  for (int p = 0; p < pause_count; ++p) cuts.push_back(uniform(0.2, 0.8));
  std::sort(cuts.begin(), cuts.end());
  cuts.push_back(1.0);
  std::vector<double> segment_time(cuts.size() - 1);
  double total_weight = 0.0;
  for (std::size_t i = 0; i + 1 < cuts.size(); ++i) {
    segment_time[i] = std::max(cuts[i + 1] - cuts[i], 0.05) * uniform(0.7, 1.3);
    total_weight += segment_time[i];
  }
  for (double& t : segment_time) t *= motion / total_weight;
  for (int p = 0; p < pause_count; ++p) out.pauses.push_back(uniform(0.2, 2.0));
  // Events: [start, end) of each segment on the recording's clock.
  std::vector<double> begin(segment_time.size());
  double clock = lead;
  for (std::size_t i = 0; i < segment_time.size(); ++i) {
    begin[i] = clock;
    clock += segment_time[i] + (i < out.pauses.size() ? out.pauses[i] : 0.0);
  }
  out.motion_start = lead;
  out.motion_end = begin.back() + segment_time.back();
  const double duration = out.motion_end + trail;
  const auto progress = [&](double t, double* speed) {  // arc fraction at t, and its rate
    for (std::size_t i = segment_time.size(); i-- > 0;) {
      if (t >= begin[i]) {
        const double u = std::min((t - begin[i]) / segment_time[i], 1.0);
        *speed = u < 1.0
                     ? (cuts[i + 1] - cuts[i]) * 30.0 * u * u * (1 - u) * (1 - u) / segment_time[i]
                     : 0.0;
        return cuts[i] + (cuts[i + 1] - cuts[i]) * minimum_jerk(u);
      }
    }
    *speed = 0.0;
    return 0.0;
  };
  // Noise: jitter (white) between sigma_rest at rest and sigma_motion in motion, a drift (two
  // slow sines per coordinate, 10-40 um) and a tremor in motion (8-11 Hz, 10-30 um).
  const double sigma_rest = out.sigma_rest = uniform(10e-6, 100e-6);
  const double sigma_motion = out.sigma_motion = uniform(5e-6, 15e-6);
  const double tremor = uniform(10e-6, 30e-6);
  const double tremor_hz = uniform(8.0, 11.0);
  Eigen::Vector3d drift_amplitude, drift_phase, tremor_phase;
  for (int j = 0; j < 3; ++j) {
    drift_amplitude[j] = uniform(10e-6, 40e-6);
    drift_phase[j] = uniform(0.0, 2.0 * M_PI);
    tremor_phase[j] = uniform(0.0, 2.0 * M_PI);
  }
  const int samples = static_cast<int>(std::lround(duration * kRate)) + 1;
  for (Demonstration* demo : {&out.recording, &out.truth}) {
    demo->time = Eigen::VectorXd::LinSpaced(samples, 0.0, (samples - 1) / kRate);
    demo->positions.resize(samples, 3);
    demo->names = {"x", "y", "z"};
  }
  const double peak_rate = 1.875 * 1.0 / motion;  // the mean segment's peak arc rate
  for (int k = 0; k < samples; ++k) {
    const double t = out.truth.time[k];
    double rate = 0.0;
    const Eigen::Vector3d y = at_arc(progress(t, &rate));
    out.truth.positions.row(k) = y.transpose();
    const double moving = std::min(1.0, rate / (0.05 * peak_rate));  // 0 at rest, 1 in motion
    const double sigma = sigma_rest + (sigma_motion - sigma_rest) * moving;
    for (int j = 0; j < 3; ++j) {
      const double drift = drift_amplitude[j] * (std::sin(2.0 * M_PI * t / 7.0 + drift_phase[j]) +
                                                 0.5 * std::sin(2.0 * M_PI * t / 3.1));
      const double shake = moving * tremor * std::sin(2.0 * M_PI * tremor_hz * t + tremor_phase[j]);
      out.recording.positions(k, j) = y[j] + drift + shake + sigma * gauss(random);
    }
  }
  out.goal = out.truth.positions.row(samples - 1).transpose();
  for (int k = 1; k < samples; ++k)
    out.length += (out.truth.positions.row(k) - out.truth.positions.row(k - 1)).norm();
  const std::string name = "handguided_s" + std::to_string(seed) + "_shape" + std::to_string(shape);
  out.recording.source = name;
  out.truth.source = name + "_truth";
  return out;
}

// The family of the tests and the report: shapes 0-3, motions of 2-20 s (recordings of ~4-30 s).
struct Case {
  unsigned seed;
  int shape;
  double motion;
};
inline std::vector<Case> family() {
  return {{1, 0, 2.0},  {2, 1, 4.0},  {3, 2, 6.0},  {4, 3, 9.0},
          {5, 0, 12.0}, {6, 1, 15.0}, {7, 2, 20.0}, {8, 3, 3.0}};
}
// A wider family that the tests do not assert on (a check against tuning to family()): seeds
// 11-30, the shapes in turn, 2-20 s of motion.
inline std::vector<Case> wide_family() {
  std::vector<Case> cases;
  for (unsigned seed = 11; seed <= 30; ++seed)
    cases.push_back({seed, static_cast<int>(seed % 4), 2.0 + (seed * 7 % 19)});
  return cases;
}

}  // namespace aldmp::handguided
