// Offline rollout of a pose primitive and its reproduction errors (pose_rollout.hpp).
#include "aldmp/pose_rollout.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "aldmp/error.hpp"
#include "aldmp/quaternion.hpp"

namespace aldmp {
namespace {

using Vector6d = Eigen::Matrix<double, 6, 1>;

using Row6 = Eigen::Matrix<double, 1, 6>;

// The demonstration's poses in the primitive's chart, signs continuous and ending on the
// reference's side (so the chart is continuous over the recording).
Eigen::MatrixXd demo_chart(PoseDemonstration demo, const Eigen::Quaterniond& reference) {
  std::vector<Eigen::Quaterniond> signs(demo.poses.size());
  for (std::size_t k = 0; k < signs.size(); ++k) signs[k] = demo.poses[k].orientation;
  make_sign_continuous(signs);
  const double side = signs.back().dot(reference) < 0.0 ? -1.0 : 1.0;
  for (std::size_t k = 0; k < signs.size(); ++k)
    demo.poses[k].orientation.coeffs() = side * signs[k].coeffs();
  return chart_demonstration(demo, reference).positions;
}

// The options against the primitive; returns the time the rollout may take.
double checked_max_time(const PosePrimitive& primitive, const PoseRolloutOptions& options) {
  if (!(options.speed_scale > 0.0) || !std::isfinite(options.speed_scale)) {
    throw Error("pose rollout: speed scale must be positive, got " +
                std::to_string(options.speed_scale));
  }
  const double max_time =
      options.max_time.value_or(3.0 * primitive.duration() / options.speed_scale + 1.0);
  if (!(max_time > 0.0) || !std::isfinite(max_time))
    throw Error("pose rollout: max_time must be positive");
  return max_time;
}

// The samples a rollout of `max_time` may record at the stepper's period (checked first), with
// room for the start and a last step.
Eigen::Index checked_capacity(double max_time, const PoseRolloutOptions& options) {
  const double period = options.stepper.stepper.period;
  if (!(period > 0.0) || !std::isfinite(period)) {
    throw Error("pose rollout: period must be positive, got " + std::to_string(period));
  }
  const Eigen::Index capacity = static_cast<Eigen::Index>(std::ceil(max_time / period)) + 2;
  if (capacity > (Eigen::Index{1} << 26)) {
    throw Error("pose rollout: " + std::to_string(capacity) +
                " samples is too long a rollout (max_time / period)");
  }
  return capacity;
}

// Holds `stepper` at `start`, at rest, and starts it towards `goal`: a refused command throws,
// naming what it was.
void start_motion(PoseStepper& stepper, const PosePrimitive& primitive, const Pose& start,
                  const Pose& goal, double speed_scale) {
  const Eigen::Vector3d rest = Eigen::Vector3d::Zero();
  const auto command = [&](CommandResult result, const char* what) {
    if (result != CommandResult::kAccepted) {
      throw Error(std::string("pose rollout of '") + primitive.name() + "': " + what +
                  " refused (" + to_string(result) + ")");
    }
  };
  command(stepper.hold(start), "start pose");
  command(stepper.set_speed_scale(speed_scale), "speed scale");
  command(stepper.start(&start, &rest, &rest, &goal), "goal pose");
}

// The rollout's columns, sized together: `rows` samples (those already there are kept).
void resize(PoseRollout& out, Eigen::Index rows) {
  for (Eigen::VectorXd* v : {&out.time, &out.phase, &out.arc_length, &out.arc_speed}) {
    v->conservativeResize(rows);
  }
  for (Eigen::MatrixXd* m : {&out.position, &out.linear_velocity, &out.linear_acceleration,
                             &out.angular_velocity, &out.angular_acceleration}) {
    m->conservativeResize(rows, 3);
  }
}

// Writes `p` as sample `samples` of `out` (sized for it) and counts it.
void record(const PoseSetpoint& p, PoseRollout& out, Eigen::Index& samples) {
  out.time[samples] = p.time;
  out.phase[samples] = p.phase;
  out.arc_length[samples] = p.arc_length;
  out.arc_speed[samples] = p.arc_speed;
  out.position.row(samples) = p.position.transpose();
  out.linear_velocity.row(samples) = p.linear_velocity.transpose();
  out.linear_acceleration.row(samples) = p.linear_acceleration.transpose();
  out.angular_velocity.row(samples) = p.angular_velocity.transpose();
  out.angular_acceleration.row(samples) = p.angular_acceleration.transpose();
  out.orientation.push_back(p.orientation);
  ++samples;
}

// Poses in the primitive's chart, one a row, the angle part scaled by rho: points of the pose
// metric, where the rollout's distance to the recording is measured.
using ChartPath = Eigen::Matrix<double, Eigen::Dynamic, 6, Eigen::RowMajor>;

ChartPath scaled_chart_path(const PoseRollout& run, const Eigen::Quaterniond& reference,
                            double rho) {
  const int run_samples = run.samples();
  ChartPath path(run_samples, 6);
  for (int i = 0; i < run_samples; ++i) {
    Vector6d c = pose_to_chart(
        {run.position.row(i).transpose(), run.orientation[static_cast<std::size_t>(i)]}, reference);
    c.tail<3>() *= rho;
    path.row(i) = c.transpose();
  }
  return path;
}

// The point of the polyline `path` nearest to `point`, in the pose metric (a single sample is
// a segment of length 0).
Row6 nearest_on_path(const ChartPath& path, const Row6& point) {
  const int run_samples = static_cast<int>(path.rows());
  double best = std::numeric_limits<double>::infinity();
  Row6 nearest = path.row(0);
  for (int j = 0; j + 1 < std::max(run_samples, 2); ++j) {
    const Row6 a = path.row(j);
    const Row6 ab = path.row(std::min(j + 1, run_samples - 1)) - a;
    const double span = ab.squaredNorm();
    const double along = span > 0.0 ? std::clamp((point - a).dot(ab) / span, 0.0, 1.0) : 0.0;
    const double distance = (a + along * ab - point).squaredNorm();
    if (distance < best) {
      best = distance;
      nearest = a + along * ab;
    }
  }
  return nearest;
}

// The recording's extent into `r`: its position path length, its rotation and its length in
// the pose metric (angles weighted by rho).
void add_demo_lengths(const PoseDemonstration& demo, double rho, PoseReproduction& r) {
  for (int k = 1; k < demo.samples(); ++k) {
    const Pose& a = demo.poses[static_cast<std::size_t>(k - 1)];
    const Pose& b = demo.poses[static_cast<std::size_t>(k)];
    const double dp = (b.position - a.position).norm();
    const double dtheta = angle_between(a.orientation, b.orientation);
    r.position_path_length += dp;
    r.rotation_angle += dtheta;
    r.length += std::sqrt(dp * dp + rho * rho * dtheta * dtheta);
  }
}

}  // namespace

PoseRollout rollout_pose(const PosePrimitive& primitive, const PoseRolloutOptions& options) {
  const double max_time = checked_max_time(primitive, options);
  const Eigen::Index capacity = checked_capacity(max_time, options);
  PoseStepper stepper(primitive, options.stepper);
  const Pose start = options.start.value_or(primitive.data().start);
  const Pose goal = options.goal.value_or(primitive.data().goal);
  start_motion(stepper, primitive, start, goal, options.speed_scale);

  PoseRollout out;
  resize(out, capacity);
  out.orientation.reserve(static_cast<std::size_t>(capacity));
  Eigen::Index samples = 0;
  PoseSetpoint setpoint;
  setpoint.position = start.position;  // t = 0: the start, at rest (its sign as the chart's)
  setpoint.orientation = pose_from_chart(pose_to_chart(start, primitive.chart_reference()),
                                         primitive.chart_reference())
                             .orientation;
  record(setpoint, out, samples);
  bool path_done = false;
  const double end_phase = primitive.chart_primitive().end_phase();
  while (setpoint.time < max_time && samples < capacity) {
    if (stepper.step(setpoint) != StepResult::kOk) {
      throw Error("pose rollout of '" + primitive.name() +
                  "': step failed at t = " + std::to_string(setpoint.time));
    }
    if (samples == 1 && setpoint.orientation.dot(out.orientation[0]) < 0.0) {
      out.orientation[0].coeffs() *= -1.0;  // the start's sign as the stepper maps it
    }
    record(setpoint, out, samples);
    if (!path_done && setpoint.phase <= end_phase) {
      path_done = true;
      out.path_end_time = setpoint.time;
    }
    if (setpoint.state == MotionState::kFinished) {
      out.finished = true;
      break;
    }
  }
  resize(out, samples);
  if (!path_done) out.path_end_time = out.time[samples - 1];
  return out;
}

PoseReproduction assess_pose(const PosePrimitive& primitive, const PoseDemonstration& demo,
                             const PoseRolloutOptions& options) {
  validate(demo, 2);
  const PoseRollout run = rollout_pose(primitive, options);
  const Eigen::Quaterniond& reference = primitive.chart_reference();
  const double rho =
      primitive.kind() == Kind::kAlDmp ? primitive.angular_scale() : kDefaultAngularScale;
  const int run_samples = run.samples();
  const ChartPath path = scaled_chart_path(run, reference, rho);
  const Eigen::MatrixXd recorded = demo_chart(demo, reference);
  const auto pose_at = [&](const Row6& scaled) {
    Vector6d c = scaled.transpose();
    c.tail<3>() /= rho;
    return pose_from_chart(c, reference);
  };

  PoseReproduction r;
  const int samples = demo.samples();
  const int stride = std::max(1, samples / 2000);
  int measured = 0;
  double p_temporal = 0.0, a_temporal = 0.0, p_spatial = 0.0, a_spatial = 0.0;
  for (int k = 0; k < samples; k = k == samples - 1 ? samples : std::min(k + stride, samples - 1)) {
    const Pose& target = demo.poses[static_cast<std::size_t>(k)];
    const double t = demo.time[k] - demo.time[0];
    const double u = std::clamp(t / options.stepper.stepper.period, 0.0, run_samples - 1.0);
    const int i = std::max(0, std::min(static_cast<int>(u), run_samples - 2));
    const double w = run_samples > 1 ? u - i : 0.0;
    const Pose at_time = pose_at(run_samples > 1 ? Row6((1 - w) * path.row(i) + w * path.row(i + 1))
                                                 : Row6(path.row(0)));
    const double p_error = (at_time.position - target.position).norm();
    const double a_error = angle_between(at_time.orientation, target.orientation);
    p_temporal += p_error * p_error;
    a_temporal += a_error * a_error;
    r.position_temporal_max = std::max(r.position_temporal_max, p_error);
    r.angle_temporal_max = std::max(r.angle_temporal_max, a_error);
    // The recorded pose as a point of the pose metric, against the executed path's nearest.
    Row6 point = recorded.row(k);
    point.tail<3>() *= rho;
    const Pose on_path = pose_at(nearest_on_path(path, point));
    const double p_near = (on_path.position - target.position).norm();
    const double a_near = angle_between(on_path.orientation, target.orientation);
    p_spatial += p_near * p_near;
    a_spatial += a_near * a_near;
    r.position_spatial_max = std::max(r.position_spatial_max, p_near);
    r.angle_spatial_max = std::max(r.angle_spatial_max, a_near);
    ++measured;
  }
  r.position_temporal_rms = std::sqrt(p_temporal / measured);
  r.angle_temporal_rms = std::sqrt(a_temporal / measured);
  r.position_spatial_rms = std::sqrt(p_spatial / measured);
  r.angle_spatial_rms = std::sqrt(a_spatial / measured);
  const Pose& last = demo.poses.back();
  r.position_goal_error = (run.position.row(run_samples - 1).transpose() - last.position).norm();
  r.angle_goal_error = angle_between(run.orientation.back(), last.orientation);
  add_demo_lengths(demo, rho, r);
  return r;
}

}  // namespace aldmp
