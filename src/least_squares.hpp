#pragma once
// Weighted linear least squares with many right-hand sides for banded design rows: rows are
// folded into an N x N triangular factor by Givens rotations (never forming A^T A), then the
// minimum-norm solution of R w = Q^T b comes from a complete orthogonal decomposition of R,
// which is the Moore-Penrose solution w = A^+ f of Eq. (24).
#include <Eigen/Core>

#include "aldmp/basis.hpp"

namespace aldmp::detail {

class BandedLeastSquares {
 public:
  BandedLeastSquares(int unknowns, int right_hand_sides);
  // Adds the row sqrt(weight) * [row(span) | rhs]; entries of `row` outside span are ignored.
  void add_row(const BasisSpan& span, const double* row, const double* rhs, double weight);
  // N x m solution.
  Eigen::MatrixXd solve() const;

 private:
  int n_;
  int m_;
  using RowMajor = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  RowMajor r_;    // N x N upper triangular (rotations walk along rows)
  RowMajor qtb_;  // N x m
  Eigen::VectorXi row_end_;
  Eigen::VectorXd a_;
  Eigen::VectorXd b_;
};

}  // namespace aldmp::detail
