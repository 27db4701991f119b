#pragma once
// Synthetic pose demonstrations and per-tick measures for the pose tests.
#include <cmath>
#include <functional>
#include <vector>

#include <Eigen/Geometry>

#include "aldmp/pose.hpp"
#include "aldmp/pose_rollout.hpp"
#include "aldmp/quaternion.hpp"

namespace aldmp::test {

inline Eigen::Quaterniond axis_angle(double angle, const Eigen::Vector3d& axis) {
  return Eigen::Quaterniond(Eigen::AngleAxisd(angle, axis.normalized()));
}

// poses(timing(t)) sampled at `rate` Hz over [0, duration] (signs as the path gives them).
inline PoseDemonstration sample_poses(const std::function<Pose(double)>& path,
                                      const std::function<double(double)>& timing, double duration,
                                      double rate) {
  const int samples = static_cast<int>(std::lround(duration * rate)) + 1;
  PoseDemonstration demo;
  demo.time = Eigen::VectorXd::LinSpaced(samples, 0.0, duration);
  for (int k = 0; k < samples; ++k) demo.poses.push_back(path(timing(demo.time[k])));
  demo.source = "synthetic";
  return demo;
}

// A curved 3-D path (about 0.5 m) with a rotation of about 80 degrees about a moving axis.
inline Pose curved_pose(double u) {
  Pose pose;
  pose.position =
      Eigen::Vector3d(0.4 * u, 0.15 * std::sin(M_PI * u), 0.1 * (1.0 - std::cos(M_PI * u)));
  pose.orientation = axis_angle(1.2 * u, Eigen::Vector3d::UnitZ()) *
                     axis_angle(0.6 * std::sin(M_PI * u), Eigen::Vector3d::UnitX()) *
                     axis_angle(0.3, Eigen::Vector3d(1.0, 1.0, 0.0));
  return pose;
}

inline double min_jerk(double u) {
  u = std::clamp(u, 0.0, 1.0);
  return u * u * u * (10.0 + u * (-15.0 + 6.0 * u));
}

inline PoseDemonstration curved_demo(double duration = 2.0, double rate = 200.0) {
  return sample_poses(
      curved_pose, [=](double t) { return min_jerk(t / duration); }, duration, rate);
}

// Largest per-tick change of a samples x 3 matrix (rows).
inline double max_step(const Eigen::MatrixXd& m) {
  double worst = 0.0;
  for (Eigen::Index k = 1; k < m.rows(); ++k)
    worst = std::max(worst, (m.row(k) - m.row(k - 1)).norm());
  return worst;
}

inline double max_row_norm(const Eigen::MatrixXd& m) {
  double worst = 0.0;
  for (Eigen::Index k = 0; k < m.rows(); ++k) worst = std::max(worst, m.row(k).norm());
  return worst;
}

}  // namespace aldmp::test
