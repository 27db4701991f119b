#pragma once
// Spatial scaling: how a primitive's shape follows a new start and goal (docs/design.md,
// "Spatial scaling"). A motion from y0 to g is the primitive's own motion mapped by
//   y(t) - g = S (y_ref(t) - g_ref)   (up to the attractor's correction of a start offset),
// with F = S F_ref in Eqs. (1) / (35) and z = S z_ref. S is
//   fixed:       the identity (a translation);
//   goal-offset: diag((g - y0) / (g_ref - y0_ref)), the paper's Eq. (3) per degree of freedom;
//   similarity:  s R, R the minimal rotation (in the metric of the primitive) taking the
//                demonstrated start-to-goal direction to the new one, s the ratio of the offset
//                norms. The AL-DMP's arc length scales by s and so does its speed, so the phase
//                and the duration are the demonstration's.
#include <cstdint>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "aldmp/primitive.hpp"

namespace aldmp {

// What compute() did, for the API's callers to report (a CLI warning, a Python field).
enum class ScalingNote : std::uint8_t {
  kExact,        // the scaling asked for
  kSmallOffset,  // similarity: the new offset is below kSimilarityMinRatio of the
                 // demonstrated one: blended into the identity (translation only)
  kClosedLoop,   // similarity: the demonstration's start and goal (almost) coincide: identity
  kOpposite,     // similarity: the new direction is (almost) opposite the demonstrated one;
                 // the half turn is in the plane of the demonstrated motion
};
std::string_view to_string(ScalingNote note);
// What the fallback did, in a sentence (for a CLI warning).
std::string_view scaling_fallback_message(ScalingNote note);

// Below this ratio of the new offset norm to the demonstrated one, similarity scaling falls back
// to the identity: S = I for s <= r, S = s R for s >= 2 r, a C1 blend between (continuous in
// the goal, so a goal shaped through the start keeps the setpoints continuous).
inline constexpr double kSimilarityMinRatio = 1e-2;
// A demonstration whose offset norm is below this fraction of its own size (the AL-DMP's arc
// length L; a standard DMP's chord plus forcing displacement) is a closed loop: no direction to
// turn, S = I.
inline constexpr double kClosedLoopFraction = 1e-2;

class SpatialScaling {
 public:
  // Allocates; integrates the primitive's own path once (its size, the plane of its motion).
  // spatial_dofs > 0: similarity scaling turns and scales only the first spatial_dofs degrees of
  // freedom (a pose primitive's position, of its 6-DOF chart) and leaves the rest as they are.
  explicit SpatialScaling(const Primitive& primitive, int spatial_dofs = 0);

  ForcingScaling scaling() const noexcept { return scaling_; }
  int dofs() const noexcept { return dofs_; }
  // The demonstration is a closed loop (similarity falls back to translation only).
  bool closed_loop() const noexcept { return closed_loop_; }

  // S for the motion from start to goal (dofs values each) into matrix (dofs x dofs,
  // row-major); the arc-length ratio (s for similarity, 1 otherwise) into *ratio if given.
  // Real-time safe: noexcept, no allocation.
  ScalingNote compute(const double* start, const double* goal, double* matrix,
                      double* ratio = nullptr) const noexcept;
  // The same as an Eigen matrix (allocates).
  Eigen::MatrixXd matrix(const Eigen::VectorXd& start, const Eigen::VectorXd& goal,
                         ScalingNote* note = nullptr, double* ratio = nullptr) const;

 private:
  ScalingNote similarity(const double* start, const double* goal, double* matrix,
                         double* ratio) const noexcept;

  ForcingScaling scaling_;
  int dofs_;
  int spatial_dofs_;  // the first spatial_dofs_ DOFs are turned and scaled (similarity)
  bool closed_loop_ = false;
  double demo_norm_ = 0.0;           // |g_ref - y0_ref| in the metric
  std::vector<double> root_;         // sqrt(m_j)
  std::vector<double> demo_;         // a = M^(1/2) (g_ref - y0_ref) / |.|
  std::vector<double> plane_;        // unit, orthogonal to a: the plane of the demonstrated motion
  std::vector<double> demo_offset_;  // g_ref - y0_ref (goal-offset)
};

}  // namespace aldmp
