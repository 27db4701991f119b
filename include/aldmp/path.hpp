#pragma once
// The spatial course of an AL-DMP alone: Eqs. (9)-(11) integrated in the arc-length domain.
#include <Eigen/Core>

#include "aldmp/primitive.hpp"

namespace aldmp {

struct PathSamples {
  Eigen::VectorXd arc_length;  // s_j, uniform on [0, L] (on [0, s L] under similarity scaling)
  Eigen::VectorXd phase;       // x(s_j), Eq. (12)
  Eigen::MatrixXd position;    // y(s_j), samples x d
  Eigen::MatrixXd tangent;     // y'(s_j) = z / L (z / (s L))
};

// Integrates Eqs. (9)-(11) from y0 = start (default: the primitive's), z0 = L y'(0), x = 1 to
// s = L with `samples` points (>= 2), towards goal (default: the primitive's), the forcing term
// and z0 mapped by the spatial scaling (spatial_scaling.hpp). Throws
// aldmp::Error for a standard DMP or bad arguments.
PathSamples evaluate_path(const Primitive& primitive, int samples = 1001,
                          const Eigen::VectorXd& start = {}, const Eigen::VectorXd& goal = {});

}  // namespace aldmp
