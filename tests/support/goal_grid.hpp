#pragma once
// The goal grid of issue 25 (tests/core/test_spatial_scaling.cpp and bench/goal_grid.cpp): new
// goals at 0.1x to 3x the demonstrated start-to-goal offset, turned -180 to 180 degrees in the
// plane of the motion and out of it, and the measures of a rollout to each.
#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "aldmp/demonstration.hpp"
#include "aldmp/primitive.hpp"
#include "aldmp/rollout.hpp"
#include "aldmp/spatial_scaling.hpp"

namespace aldmp::goal_grid {

inline double minimum_jerk(double u) {
  u = std::clamp(u, 0.0, 1.0);
  return u * u * u * (10.0 + u * (-15.0 + 6.0 * u));
}

// LASA-like handwriting shapes (synthetic, after the LASA data set's S, angle and C shapes, not
// its data), and a loop that goes backwards along its own offset: 2-D, rest to rest (minimum
// jerk) in `duration` s, `samples` samples.
inline std::vector<Demonstration> lasa_like(int samples = 501, double duration = 1.0) {
  const auto shape = [&](const char* name, const auto& path) {
    Demonstration demo;
    demo.time = Eigen::VectorXd::LinSpaced(samples, 0.0, duration);
    demo.positions.resize(samples, 2);
    for (int k = 0; k < samples; ++k) {
      demo.positions.row(k) = path(minimum_jerk(demo.time[k] / duration)).transpose();
    }
    demo.source = name;
    return demo;
  };
  return {
      shape("S-shape", [](double p) { return Eigen::Vector2d(0.3 * std::sin(2.0 * M_PI * p), p); }),
      shape("angle",
            [](double p) {
              return Eigen::Vector2d(p, 0.5 - 0.5 * std::sqrt(std::pow(2.0 * p - 1.0, 2) + 0.01));
            }),
      shape("C-shape", [](double p) { return Eigen::Vector2d(-0.5 * std::sin(M_PI * p), p); }),
      shape("loop", [](double p) {
        return Eigen::Vector2d(p - 0.25 * std::sin(2.0 * M_PI * p), 0.3 * std::sin(2.0 * M_PI * p));
      })};
}

// The reach: (0, 0) to (1, 0) in 1 s (minimum jerk), a sideways bump of 0.3; with
// `dofs` = 3 a smaller bump out of the plane too (0.1 sin(2 pi p)).
inline Demonstration bump_reach(int dofs = 2, double rate = 1000.0) {
  const int samples = static_cast<int>(std::lround(rate)) + 1;
  Demonstration demo;
  demo.time = Eigen::VectorXd::LinSpaced(samples, 0.0, 1.0);
  demo.positions = Eigen::MatrixXd::Zero(samples, dofs);
  for (int k = 0; k < samples; ++k) {
    const double p = minimum_jerk(demo.time[k]);
    demo.positions(k, 0) = p;
    demo.positions(k, 1) = 0.3 * std::sin(M_PI * p);
    if (dofs > 2) demo.positions(k, 2) = 0.1 * std::sin(2.0 * M_PI * p);
  }
  demo.source = dofs == 2 ? "2-D reach" : "3-D reach";
  return demo;
}

// Unit vectors of the grid's turns: e the demonstrated offset direction, in the direction in
// the plane of the motion (across the offset, towards the largest excursion of the path), out
// a direction orthogonal to both (dofs >= 3).
struct Frame {
  Eigen::VectorXd e, in, out;
};
inline Frame frame_of(const Eigen::MatrixXd& path) {
  const Eigen::VectorXd offset = (path.row(path.rows() - 1) - path.row(0)).transpose();
  Frame f;
  f.e = offset.normalized();
  f.in = Eigen::VectorXd::Zero(offset.size());
  for (Eigen::Index k = 0; k < path.rows(); ++k) {
    Eigen::VectorXd across = (path.row(k) - path.row(0)).transpose();
    across -= across.dot(f.e) * f.e;
    if (across.norm() > f.in.norm()) f.in = across;
  }
  f.in.normalize();
  f.out = Eigen::VectorXd::Zero(offset.size());
  if (offset.size() >= 3) {
    for (Eigen::Index j = 0; j < offset.size(); ++j) {
      Eigen::VectorXd axis = Eigen::VectorXd::Unit(offset.size(), j);
      axis -= axis.dot(f.e) * f.e + axis.dot(f.in) * f.in;
      if (axis.norm() > f.out.norm()) f.out = axis;
    }
    f.out.normalize();
  }
  return f;
}

struct Goal {
  double ratio;       // |new offset| / |demonstrated offset|
  double degrees;     // the turn
  bool out_of_plane;  // turned towards Frame::out instead of Frame::in
  Eigen::VectorXd goal;
};

// ratios x turns (every 45 degrees), in the plane and (dofs >= 3) out of it.
inline std::vector<Goal> goals(const Eigen::VectorXd& start, const Eigen::VectorXd& goal,
                               const Frame& f, const std::vector<double>& ratios,
                               int turn_step_degrees = 45) {
  std::vector<Goal> out;
  const double norm = (goal - start).norm();
  for (const bool out_of_plane : {false, true}) {
    if (out_of_plane && start.size() < 3) continue;
    for (const double ratio : ratios) {
      for (int deg = -180; deg <= 180; deg += turn_step_degrees) {
        if (out_of_plane && (deg == 0 || std::abs(deg) == 180)) continue;  // in the plane too
        const double a = deg * M_PI / 180.0;
        const Eigen::VectorXd& across = out_of_plane ? f.out : f.in;
        out.push_back({ratio, static_cast<double>(deg), out_of_plane,
                       start + ratio * norm * (std::cos(a) * f.e + std::sin(a) * across)});
      }
    }
  }
  return out;
}

inline const std::vector<double>& default_ratios() {
  static const std::vector<double> ratios{0.1, 0.3, 0.6, 1.0, 2.0, 3.0};
  return ratios;
}

// Backwards excursion of a path from start towards goal, as a fraction of |goal - start|: the
// largest retreat along the start-to-goal direction after the progress made so far, or behind
// the start.
inline double backwards(const Eigen::MatrixXd& position, const Eigen::VectorXd& start,
                        const Eigen::VectorXd& goal) {
  const Eigen::VectorXd offset = goal - start;
  const double norm = offset.norm();
  const Eigen::VectorXd e = offset / norm;
  double progress = 0.0;
  double worst = 0.0;
  for (Eigen::Index k = 0; k < position.rows(); ++k) {
    const double p = (position.row(k).transpose() - start).dot(e);
    progress = std::max(progress, p);
    worst = std::max({worst, progress - p, -p});
  }
  return worst / norm;
}

// The largest increase of the distance to the goal after its smallest so far [units].
inline double away_from_goal(const Eigen::MatrixXd& position, const Eigen::VectorXd& goal) {
  double closest = (position.row(0).transpose() - goal).norm();
  double worst = 0.0;
  for (Eigen::Index k = 0; k < position.rows(); ++k) {
    const double distance = (position.row(k).transpose() - goal).norm();
    closest = std::min(closest, distance);
    worst = std::max(worst, distance - closest);
  }
  return worst;
}

inline double path_length(const Eigen::MatrixXd& position) {
  double length = 0.0;
  for (Eigen::Index k = 1; k < position.rows(); ++k)
    length += (position.row(k) - position.row(k - 1)).norm();
  return length;
}

// The primitive's own rollout (to its goal) mapped to start and goal: y0 + S (y_ref - y0_ref).
inline Eigen::MatrixXd transformed(const Primitive& primitive, const Trajectory& own,
                                   const Eigen::VectorXd& start, const Eigen::VectorXd& goal,
                                   ForcingScaling as = ForcingScaling::kSimilarity) {
  PrimitiveData d = primitive.data();
  d.scaling = as;
  const Primitive with(d);
  const Eigen::MatrixXd S = SpatialScaling(with).matrix(start, goal);
  Eigen::MatrixXd out(own.samples(), primitive.dofs());
  for (int k = 0; k < own.samples(); ++k) {
    out.row(k) = (start + S * (own.position.row(k).transpose() - d.start)).transpose();
  }
  return out;
}

// RMS distance between two sampled paths over their common samples, the shorter one held at
// its last sample to the longer's end.
inline double rms_difference(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
  const Eigen::Index n = std::max(a.rows(), b.rows());
  double sum = 0.0;
  for (Eigen::Index k = 0; k < n; ++k) {
    const Eigen::Index ka = std::min(k, a.rows() - 1);
    const Eigen::Index kb = std::min(k, b.rows() - 1);
    sum += (a.row(ka) - b.row(kb)).squaredNorm();
  }
  return std::sqrt(sum / static_cast<double>(n));
}

}  // namespace aldmp::goal_grid
