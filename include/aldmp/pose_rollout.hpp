#pragma once
// Offline execution of a pose primitive with the PoseStepper, and how well it reproduces a
// pose demonstration.
#include <optional>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "aldmp/pose.hpp"
#include "aldmp/pose_stepper.hpp"

namespace aldmp {

struct PoseRolloutOptions {
  PoseStepperOptions stepper;  // stepper.stepper.period is 1 / rate
  std::optional<Pose> start;   // unset: the primitive's start
  std::optional<Pose> goal;    // unset: the primitive's goal
  double speed_scale = 1.0;
  std::optional<double> max_time;  // unset = 3 T + 1 s; stops earlier once finished
};

struct PoseRollout {
  Eigen::VectorXd time, phase, arc_length, arc_speed;
  Eigen::MatrixXd position, linear_velocity, linear_acceleration;  // samples x 3
  Eigen::MatrixXd angular_velocity, angular_acceleration;          // samples x 3
  std::vector<Eigen::Quaterniond> orientation;                     // samples
  double path_end_time = 0.0;  // the demonstrated path completed (or the rollout's duration)
  bool finished = false;
  int samples() const { return static_cast<int>(time.size()); }
};

// Samples at t = 0 (the start, at rest) and then every period. Throws aldmp::Error on bad
// options or a failed step.
PoseRollout rollout_pose(const PosePrimitive& primitive, const PoseRolloutOptions& options = {});

// Reproduction errors against a recording, in its units (angles in radians).
struct PoseReproduction {
  // Temporal: at the demonstration's time stamps (the rollout interpolated linearly).
  double position_temporal_rms = 0.0, position_temporal_max = 0.0;
  double angle_temporal_rms = 0.0, angle_temporal_max = 0.0;
  // Spatial: to the nearest point of the executed path (timing ignored), nearest in the pose
  // metric (p, rho r) over the rollout's polyline (rho: the primitive's angular scale, for a
  // standard DMP kDefaultAngularScale); the position and angle parts of that distance.
  double position_spatial_rms = 0.0, position_spatial_max = 0.0;
  double angle_spatial_rms = 0.0, angle_spatial_max = 0.0;
  double position_goal_error = 0.0;  // at the end of the rollout
  double angle_goal_error = 0.0;
  double position_path_length = 0.0;  // polyline length of the recorded positions
  double rotation_angle = 0.0;        // total rotation of the recording (sum of sample angles)
  double length = 0.0;                // sum of sqrt(|dp|^2 + rho^2 dtheta^2) over the samples
};
PoseReproduction assess_pose(const PosePrimitive& primitive, const PoseDemonstration& demo,
                             const PoseRolloutOptions& options = {});

}  // namespace aldmp
