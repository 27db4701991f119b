#pragma once
// Offline execution of a primitive with the same Stepper the daemon runs.
#include <optional>

#include <Eigen/Core>

#include "aldmp/demonstration.hpp"
#include "aldmp/primitive.hpp"
#include "aldmp/spatial_scaling.hpp"
#include "aldmp/stepper.hpp"

namespace aldmp {

struct RolloutOptions {
  StepperOptions stepper;  // stepper.period is 1 / rate
  Eigen::VectorXd start;   // empty: the primitive's start
  Eigen::VectorXd goal;    // empty: the primitive's goal
  double speed_scale = 1.0;
  // Stop after the motion finished (state kFinished), or at this time [s]; unset = 3 T + 1 s.
  std::optional<double> max_time;
  // Also stop once the path is complete and |y - goal| <= stop_within (e.g. for measuring).
  std::optional<double> stop_within;
};

struct Trajectory {
  Eigen::VectorXd time, phase, arc_length, arc_speed;
  Eigen::MatrixXd position, velocity, acceleration;  // samples x d
  // Time at which the demonstrated path was completed (phase reached exp(-alpha_x)), or the
  // duration of the rollout if it never was.
  double path_end_time = 0.0;
  Eigen::VectorXd path_end_position;
  bool finished = false;
  // The spatial scaling at the start and goal (spatial_scaling.hpp): kExact, or the fallback
  // similarity scaling took (a closed-loop demonstration, a new offset near zero, a half turn);
  // and the ratio of the path's arc length to the primitive's (s of similarity scaling, else 1).
  ScalingNote scaling_note = ScalingNote::kExact;
  double length_ratio = 1.0;
  int samples() const { return static_cast<int>(time.size()); }
};

// Samples at t = 0 (the start, at rest) and then every period. Throws aldmp::Error on bad
// options or a failed step.
Trajectory rollout(const Primitive& primitive, const RolloutOptions& options = {});

// How well a primitive reproduces a demonstration, in the demonstration's units.
struct Reproduction {
  // Both over the demonstration's samples (evenly spaced ones, at most ~2000, for longer ones):
  double temporal_rms = 0.0;  // RMS |y_rollout(t_k) - y_k|
  double spatial_rms = 0.0;   // RMS exact distance of y_k to the executed path (the polyline
                              // of the rollout, timing ignored); never above temporal_rms
  double goal_error = 0.0;    // |y(path end) - g|: where the demonstrated path ends
  // Arrival time: the first time after which |y - g| stays <= arrival_tolerance * L. The
  // duration error compares it for the rollout and for the demonstration (a rest-to-rest
  // demonstration creeps into its goal; the time to cover the last 1e-5 of L is noise).
  double demo_arrival_time = 0.0;
  double arrival_time = 0.0;
  double duration_error = 0.0;  // arrival_time - demo_arrival_time [s]
  double length = 0.0;          // L of the demonstration (Euclidean polyline length)
};
Reproduction assess(const Primitive& primitive, const Demonstration& demo,
                    const RolloutOptions& options = {}, double arrival_tolerance = 1e-3);

}  // namespace aldmp
