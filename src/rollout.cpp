#include "aldmp/rollout.hpp"

#include <algorithm>
#include <cmath>
#include <vector>

#include "aldmp/error.hpp"

namespace aldmp {

namespace {

// The options against the primitive; returns the time the rollout may take.
double checked_max_time(const Primitive& primitive, const RolloutOptions& options) {
  const int dofs = primitive.dofs();
  const auto check = [&](const Eigen::VectorXd& v, const char* what) {
    if (v.size() != 0 && v.size() != dofs) {
      throw Error(std::string("rollout: ") + what + " has " + std::to_string(v.size()) +
                  " values, the primitive has " + std::to_string(dofs) + " degrees of freedom");
    }
    if (!v.allFinite()) throw Error(std::string("rollout: ") + what + " is not finite");
  };
  check(options.start, "start");
  check(options.goal, "goal");
  if (!(options.speed_scale > 0.0) || !std::isfinite(options.speed_scale)) {
    throw Error("rollout: speed scale must be positive, got " +
                std::to_string(options.speed_scale));
  }
  const double max_time =
      options.max_time.value_or(3.0 * primitive.duration() / options.speed_scale + 1.0);
  if (!(max_time > 0.0)) throw Error("rollout: max_time must be positive");
  return max_time;
}

// The trajectory's columns, sized together: `rows` samples (kept), `dofs` wide.
void resize(Trajectory& out, Eigen::Index rows, int dofs) {
  for (Eigen::VectorXd* v : {&out.time, &out.phase, &out.arc_length, &out.arc_speed}) {
    v->conservativeResize(rows);
  }
  for (Eigen::MatrixXd* m : {&out.position, &out.velocity, &out.acceleration}) {
    m->conservativeResize(rows, dofs);
  }
}

}  // namespace

Trajectory rollout(const Primitive& primitive, const RolloutOptions& options) {
  const int dofs = primitive.dofs();
  const double max_time = checked_max_time(primitive, options);
  Stepper stepper(primitive, options.stepper);
  const Eigen::VectorXd start = options.start.size() ? options.start : primitive.data().start;
  const Eigen::VectorXd goal = options.goal.size() ? options.goal : primitive.data().goal;
  const Eigen::VectorXd rest = Eigen::VectorXd::Zero(dofs);
  stepper.hold(start.data());
  stepper.set_speed_scale(options.speed_scale);
  stepper.start(start.data(), rest.data(), goal.data());

  const double period = options.stepper.period;
  const Eigen::Index capacity = static_cast<Eigen::Index>(std::ceil(max_time / period)) + 2;
  if (capacity > (Eigen::Index{1} << 26)) {
    throw Error("rollout: " + std::to_string(capacity) +
                " samples is too long a rollout (max_time / period)");
  }
  Trajectory out;
  SpatialScaling(primitive, options.stepper.spatial_dofs)
      .matrix(start, goal, &out.scaling_note, &out.length_ratio);
  resize(out, capacity, dofs);
  Eigen::Index samples = 0;
  const auto record = [&](const Setpoint& p) {
    out.time[samples] = p.time;
    out.phase[samples] = p.phase;
    out.arc_length[samples] = p.arc_length;
    out.arc_speed[samples] = p.arc_speed;
    out.position.row(samples) = p.position.transpose();
    out.velocity.row(samples) = p.velocity.transpose();
    out.acceleration.row(samples) = p.acceleration.transpose();
    ++samples;
  };
  Setpoint setpoint = stepper.make_setpoint();
  setpoint.position = start;  // t = 0: the start, at rest
  record(setpoint);
  bool path_done = false;
  const double end_phase = primitive.end_phase();
  while (setpoint.time < max_time && samples < capacity) {
    const StepResult result = stepper.step(setpoint);
    if (result != StepResult::kOk) {
      throw Error("rollout of '" + primitive.name() +
                  "': step failed at t = " + std::to_string(setpoint.time));
    }
    record(setpoint);
    if (!path_done && setpoint.phase <= end_phase) {
      path_done = true;
      out.path_end_time = setpoint.time;
      out.path_end_position = setpoint.position;
    }
    if (setpoint.state == MotionState::kFinished) {
      out.finished = true;
      break;
    }
    if (path_done && options.stop_within &&
        (setpoint.position - goal).norm() <= *options.stop_within)
      break;
  }
  resize(out, samples, dofs);
  if (!path_done) {
    out.path_end_time = out.time[samples - 1];
    out.path_end_position = out.position.row(samples - 1).transpose();
  }
  return out;
}

namespace {

// Distance of `point` to the segment between columns `segment` and `segment + 1` of `points`
// (d x n: each point contiguous), without temporaries.
double segment_distance(const Eigen::MatrixXd& points, int segment, const double* point) {
  const Eigen::Index dofs = points.rows();
  const double* a = points.data() + segment * dofs;
  const double* b = a + dofs;
  double ab_ab = 0.0;
  double ap_ab = 0.0;
  for (Eigen::Index j = 0; j < dofs; ++j) {
    const double ab = b[j] - a[j];
    ab_ab += ab * ab;
    ap_ab += (point[j] - a[j]) * ab;
  }
  const double u = ab_ab > 0.0 ? std::clamp(ap_ab / ab_ab, 0.0, 1.0) : 0.0;
  double distance2 = 0.0;
  for (Eigen::Index j = 0; j < dofs; ++j) {
    const double e = a[j] + u * (b[j] - a[j]) - point[j];
    distance2 += e * e;
  }
  return std::sqrt(distance2);
}

// Exact distance from a point to a polyline (the executed path), with no assumption on where
// the nearest point is: the segments are grouped in blocks of kBlock consecutive segments, each
// with a bounding sphere of its vertices (which contains the block's segments, their convex
// hull), and the blocks in groups of kBlock with a sphere around theirs. A query first searches
// the neighbourhood of its previous match (a tight upper bound for ordered queries), then every
// group and block whose sphere can still hold a closer point. The result is the global minimum
// whatever the path does (a hook back near its start, a loop, a pause).
class PolylineDistance {
 public:
  explicit PolylineDistance(const Eigen::MatrixXd& path) : points_(path.transpose()) {
    const int segments = std::max(0, static_cast<int>(path.rows()) - 1);
    const int blocks = (segments + kBlock - 1) / kBlock;
    block_centers_.resize(blocks, path.cols());
    block_radii_.resize(blocks);
    for (int b = 0; b < blocks; ++b) {
      const int first = b * kBlock;
      const int last = std::min(segments, first + kBlock);  // vertices first..last
      block_centers_.row(b) = path.middleRows(first, last - first + 1).colwise().mean();
      double radius = 0.0;
      for (int i = first; i <= last; ++i) {
        radius = std::max(radius, (path.row(i) - block_centers_.row(b)).norm());
      }
      block_radii_[b] = radius;
    }
    const int groups = (blocks + kBlock - 1) / kBlock;
    group_centers_.resize(groups, path.cols());
    group_radii_.resize(groups);
    for (int g = 0; g < groups; ++g) {
      const int first = g * kBlock;
      const int count = std::min(blocks, first + kBlock) - first;
      group_centers_.row(g) = block_centers_.middleRows(first, count).colwise().mean();
      double radius = 0.0;
      for (int b = first; b < first + count; ++b) {
        radius = std::max(radius,
                          (block_centers_.row(b) - group_centers_.row(g)).norm() + block_radii_[b]);
      }
      group_radii_[g] = radius;
    }
  }

  // Distance of `point` to the polyline; `hint` is a segment to start from (updated to the
  // segment of the nearest point).
  double operator()(const Eigen::RowVectorXd& point, int& hint) const {
    const int segments = static_cast<int>(points_.cols()) - 1;
    if (segments < 1) return (points_.col(0).transpose() - point).norm();
    hint = std::clamp(hint, 0, segments - 1);
    double best = segment_distance(points_, hint, point.data());
    int best_segment = hint;
    const auto visit = [&](int first, int last) {
      for (int j = first; j < last; ++j) {
        const double distance = segment_distance(points_, j, point.data());
        if (distance < best) {
          best = distance;
          best_segment = j;
        }
      }
    };
    visit(std::max(0, hint - kBlock), std::min(segments, hint + kBlock));
    const int blocks = static_cast<int>(block_radii_.size());
    for (Eigen::Index g = 0; g < group_radii_.size(); ++g) {
      if ((group_centers_.row(g) - point).norm() - group_radii_[g] >= best) continue;
      const int first_block = static_cast<int>(g) * kBlock;
      for (int b = first_block; b < std::min(blocks, first_block + kBlock); ++b) {
        if ((block_centers_.row(b) - point).norm() - block_radii_[b] >= best) continue;
        visit(b * kBlock, std::min(segments, (b + 1) * kBlock));
      }
    }
    hint = best_segment;
    return best;
  }

 private:
  static constexpr int kBlock = 16;
  Eigen::MatrixXd points_;  // d x n, the path's points as columns
  Eigen::MatrixXd block_centers_, group_centers_;
  Eigen::VectorXd block_radii_, group_radii_;
};

}  // namespace

// First time after which every later sample stays within `radius` of `goal`.
double arrival(const Eigen::VectorXd& time, const Eigen::MatrixXd& position,
               const Eigen::VectorXd& goal, double radius) {
  int k = static_cast<int>(time.size()) - 1;
  while (k > 0 && (position.row(k - 1).transpose() - goal).norm() <= radius) --k;
  return time[k] - time[0];
}

Reproduction assess(const Primitive& primitive, const Demonstration& demo,
                    const RolloutOptions& options, double arrival_tolerance) {
  validate(demo);
  if (demo.dofs() != primitive.dofs()) {
    throw Error("assess: the demonstration has " + std::to_string(demo.dofs()) +
                " degrees of freedom, the primitive " + std::to_string(primitive.dofs()));
  }
  // Past the end of its path an AL-DMP converges monotonically (Eqs. 39-40 from near rest):
  // once within a tenth of the arrival radius it stays inside, so the rollout can stop there.
  // A standard DMP's forcing term is still active after T (x = exp(-alpha_x)): no shortcut.
  double length = 0.0;
  for (int k = 1; k < demo.samples(); ++k)
    length += (demo.positions.row(k) - demo.positions.row(k - 1)).norm();
  RolloutOptions until_arrival = options;
  if (!until_arrival.stop_within && primitive.kind() == Kind::kAlDmp) {
    until_arrival.stop_within = 0.1 * arrival_tolerance * length;
  }
  const Trajectory run = rollout(primitive, until_arrival);
  Reproduction r;
  const int samples = demo.samples();
  const int run_samples = run.samples();
  double temporal = 0.0;
  double spatial = 0.0;
  // Every sample's distance to the executed path is at most its distance to the rollout at the
  // same time (that point lies on the path), so spatial <= temporal sample by sample. Both are
  // taken over the same samples: every one up to 2000, evenly spaced ones beyond (an RMS over a
  // dense recording does not need all of them, and the exact distance costs a search each).
  const PolylineDistance distance_to_path(run.position);
  const int stride = std::max(1, samples / 2000);
  int measured = 0;
  int segment = 0;
  Eigen::RowVectorXd y(demo.dofs());
  Eigen::RowVectorXd target(demo.dofs());
  for (int k = 0; k < samples; k = k == samples - 1 ? samples : std::min(k + stride, samples - 1)) {
    const double t = demo.time[k] - demo.time[0];
    // Linear interpolation of the rollout at the demonstration's time stamp.
    const double u = std::clamp(t / options.stepper.period, 0.0, run_samples - 1.0);
    const int i = std::max(0, std::min(static_cast<int>(u), run_samples - 2));
    const double w = run_samples > 1 ? u - i : 0.0;
    if (run_samples > 1) {
      y = (1 - w) * run.position.row(i) + w * run.position.row(i + 1);
    } else {
      y = run.position.row(0);
    }
    target = demo.positions.row(k);
    temporal += (y - target).squaredNorm();
    const double nearest = distance_to_path(target, segment);
    spatial += nearest * nearest;
    ++measured;
  }
  r.temporal_rms = std::sqrt(temporal / measured);
  r.spatial_rms = std::sqrt(spatial / measured);
  r.goal_error = (run.path_end_position - demo.positions.row(samples - 1).transpose()).norm();
  r.length = length;
  const Eigen::VectorXd goal = demo.positions.row(samples - 1).transpose();
  r.demo_arrival_time = arrival(demo.time, demo.positions, goal, arrival_tolerance * length);
  r.arrival_time = arrival(run.time, run.position, goal, arrival_tolerance * length);
  r.duration_error = r.arrival_time - r.demo_arrival_time;
  return r;
}

}  // namespace aldmp
