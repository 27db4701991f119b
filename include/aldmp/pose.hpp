#pragma once
// Cartesian poses: position in R^3 and orientation as a unit quaternion (issue 15); the pose
// primitive of both kinds, fitting it from a recording, offline rollout and assessment.
//
// The orientation is represented in the goal's logarithmic chart: r = 2 log(q * conj(g)), the
// rotation vector from the goal g to q (Ude et al. 2014's error e = 2 log(g * conj(q)) is -r
// there), and q = exp(r / 2) * g, unit by construction. The orientation DMP is the linear DMP of
// r (Eqs. 1-5, or Eqs. 9-12 in the arc length for the AL-DMP) towards r = 0: the formulation of
// Koutras and Doulgeri (CoRL 2019), which fits and reproduces exactly where the time-domain
// equations of Ude et al. 2014 (eta_dot = alpha_z (beta_z e - eta) + f, q_dot = 1/2 eta * q)
// agree with it to first order in |r|. The chart covers every orientation but -g (|r| < 2 pi on
// the double cover). docs/design.md, "Poses", has the equations and the decisions.
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "aldmp/demonstration.hpp"
#include "aldmp/primitive.hpp"

namespace aldmp {

struct Pose {
  Eigen::Vector3d position = Eigen::Vector3d::Zero();
  Eigen::Quaterniond orientation = Eigen::Quaterniond::Identity();
};

// The 6 chart coordinates of a pose: (position, 2 log(q * conj(reference))). The sign of q is
// taken as given (the double cover): |r| may exceed pi for a recording made sign-continuous.
Eigen::Matrix<double, 6, 1> pose_to_chart(const Pose& pose,
                                          const Eigen::Quaterniond& reference) noexcept;
// The inverse: (position, exp(r / 2) * reference).
Pose pose_from_chart(const Eigen::Matrix<double, 6, 1>& chart,
                     const Eigen::Quaterniond& reference) noexcept;

// A recorded pose demonstration: K time stamps and K poses (orientation signs continuous, unit).
struct PoseDemonstration {
  Eigen::VectorXd time;
  std::vector<Pose> poses;
  std::string source;                 // file name or "" (for messages)
  std::vector<std::string> warnings;  // e.g. quaternions normalized while reading
  int samples() const { return static_cast<int>(time.size()); }
};

// Column names of a pose CSV: t, x, y, z, qw, qx, qy, qz (time, position, quaternion w first).
inline const std::vector<std::string>& default_pose_columns() {
  static const std::vector<std::string> columns{"t", "x", "y", "z", "qw", "qx", "qy", "qz"};
  return columns;
}

// Reads a pose CSV with a header row (the rules of read_csv(): '#' comments and blank lines
// skipped, finite values, strictly increasing time). `columns` names the 8 columns in the order
// of default_pose_columns() (empty = those names). Quaternion signs are made continuous; a
// quaternion with | |q| - 1 | > kQuaternionNormTolerance is refused, above 1e-9 it is normalized
// and one warning says how many were. Throws aldmp::Error naming file, line, column and value.
PoseDemonstration read_pose_csv(const std::string& path,
                                const std::vector<std::string>& columns = {},
                                double time_scale = 1.0);
inline constexpr double kQuaternionNormTolerance = 1e-3;

// Throws aldmp::Error (naming the source and the sample) unless at least min_samples samples,
// as many poses as time stamps, all finite, time strictly increasing, unit quaternions (1e-9).
void validate(const PoseDemonstration& demo, int min_samples = 3);

// The demonstration in the chart of `reference` (6 DOFs named x, y, z, rx, ry, rz), orientation
// signs made continuous first.
Demonstration chart_demonstration(const PoseDemonstration& demo,
                                  const Eigen::Quaterniond& reference);

// Length per radian of the AL-DMP's pose metric, ds^2 = |dp|^2 + rho^2 |dr|^2 (r in the goal
// chart, so |dr| is the rotation angle along rotations through the goal and to first order near
// it): 0.1 m/rad counts one radian like 10 cm at the tool, the scale of a hand-held tool.
inline constexpr double kDefaultAngularScale = 0.1;

// The fields of a pose primitive. N = basis count.
struct PosePrimitiveData {
  std::string name;
  Kind kind = Kind::kAlDmp;
  Gains gains;
  // How the position's shape follows a new start and goal: kFixed (translated) or kSimilarity
  // (turned and scaled with the start-to-goal vector of the position; the orientation's chart
  // is not turned). Not kGoalOffset.
  ForcingScaling scaling = ForcingScaling::kFixed;
  Eigen::VectorXd centers;  // N
  Eigen::VectorXd widths;   // N
  Pose start;               // of the demonstration (orientation sign as recorded, continuous)
  Pose goal;                // of the demonstration; also the orientation chart's reference
  double duration = 0.0;    // T [s]
  Eigen::MatrixXd weights;  // 6 x N: rows 0-2 position, rows 3-5 the orientation's chart r
  // AL-DMP only (zero / empty for a standard DMP):
  double length = 0.0;            // L in the pose metric
  double angular_scale = 0.0;     // rho [length / rad] of the metric
  Eigen::VectorXd start_tangent;  // 6, chart coordinates' d/ds at s = 0
  Timing timing = Timing::kTimePhase;
  double speed_reference = 0.0;   // as PrimitiveData
  Eigen::VectorXd speed_weights;  // N
  double accel_reference = 0.0;
  Eigen::VectorXd accel_weights;  // N

  bool operator==(const PosePrimitiveData& o) const;
};

class PosePrimitive {
 public:
  // Validates every field (sizes, finiteness, signs, unit quaternions within 1e-9 -- then
  // normalized); throws aldmp::Error naming the field.
  explicit PosePrimitive(PosePrimitiveData data);

  const PosePrimitiveData& data() const { return data_; }
  // The same primitive as a 6-DOF joint-space primitive in the goal chart (what runs it).
  const Primitive& chart_primitive() const { return chart_; }
  const std::string& name() const { return data_.name; }
  Kind kind() const { return data_.kind; }
  double duration() const { return data_.duration; }
  double length() const { return data_.length; }
  double angular_scale() const { return data_.angular_scale; }
  int basis_count() const { return chart_.basis_count(); }
  Timing timing() const { return data_.timing; }
  const Eigen::Quaterniond& chart_reference() const { return data_.goal.orientation; }

  bool operator==(const PosePrimitive& other) const { return data_ == other.data_; }
  bool operator!=(const PosePrimitive& other) const { return !(*this == other); }

 private:
  PosePrimitiveData data_;
  Primitive chart_;
};

struct PoseFitOptions {
  Kind kind = Kind::kAlDmp;
  int basis_count = 30;
  Gains gains;
  std::optional<double> min_arc_step;  // delta of Eq. (18) in the pose metric; unset = automatic
  std::optional<double> smoothing;     // sigma [s]; unset = automatic, 0 = off (as FitOptions)
  Timing timing = Timing::kTimePhase;
  int timing_basis_count = 0;                   // time-phase only, as FitOptions (0 = automatic)
  double start_ramp_time = 0.01;                // arc-phase only, as FitOptions
  double angular_scale = kDefaultAngularScale;  // rho [length / rad], > 0
  // kFixed or kSimilarity of the position (PosePrimitiveData::scaling); the weights are the same.
  ForcingScaling scaling = ForcingScaling::kFixed;
  std::string name;
};

// Copies the settings that FitOptions and PoseFitOptions share (kind, basis count, gains, delta,
// smoothing, timing, timing basis count, start ramp, name), either way.
template <typename From, typename To>
void copy_shared_fit_options(const From& from, To& to) {
  to.kind = from.kind;
  to.basis_count = from.basis_count;
  to.gains = from.gains;
  to.min_arc_step = from.min_arc_step;
  to.smoothing = from.smoothing;
  to.timing = from.timing;
  to.timing_basis_count = from.timing_basis_count;
  to.start_ramp_time = from.start_ramp_time;
  to.name = from.name;
}

// Fits a pose primitive: the demonstration in the chart of its last orientation, fitted by
// fit() with the metric (1, 1, 1, rho^2, rho^2, rho^2) (so the noise handling of the fit --
// estimate, smoothing in time and in arc length -- applies to the orientation's rotation
// vectors too). Throws aldmp::Error naming the problem.
PosePrimitive fit_pose(const PoseDemonstration& demo, const PoseFitOptions& options = {});

}  // namespace aldmp
