#pragma once
// Weighted linear least squares with many right-hand sides for banded design rows (the fits of
// Eqs. 24, 26 and 27). The rows are folded into banded normal equations A^T W A w = A^T W f and
// solved by an LDL^T factorization when they are well conditioned, which the Gaussian bases of
// a demonstration that covers its phase are (cond(A) ~ 16 for N = 20..80 on uniform sampling,
// so cond(A^T A) ~ 300). Otherwise (a phase range without samples, fewer samples than basis
// functions) the kept rows are folded into an N x N triangular factor by Givens rotations and the
// minimum-norm solution of R w = Q^T f comes from a complete orthogonal decomposition of R: the
// Moore-Penrose solution w = A^+ f of Eq. (24), without squaring the condition number.
#include <vector>

#include <Eigen/Core>

#include "aldmp/basis.hpp"

namespace aldmp::detail {

class BandedLeastSquares {
 public:
  BandedLeastSquares(int unknowns, int right_hand_sides);
  // Room for `rows` rows of about `width` entries each (optional).
  void reserve(int rows, int width);
  // Adds the row sqrt(weight) * [row(span) | rhs]; entries of `row` outside span are ignored.
  void add_row(const BasisSpan& span, const double* row, const double* rhs, double weight);
  // Adds, as rows after the data rows, the penalty relative x mean(diag A^T W A) x
  // sum_i row_weight_i (D S w)_i^2 for each right-hand side: D the N - 2 second differences,
  // S = diag(scale) (a P-spline penalty on scale_i w_i; row_weight empty: all 1). Relative to the
  // rows' own scale, so independent of their count and size.
  void penalize_second_differences(double relative, const Eigen::VectorXd& scale,
                                   const Eigen::VectorXd& row_weight = Eigen::VectorXd());
  // N x m solution; *by_normal_equations (if given) tells which path it took.
  Eigen::MatrixXd solve(bool* by_normal_equations = nullptr) const;
  // Below this reciprocal condition estimate of A^T W A the orthogonal path is taken: the normal
  // equations' relative error is at most ~eps / rcond (2e-8 here).
  static constexpr double kMinNormalRcond = 1e-8;
  // The orthogonal path's rank threshold, relative to the largest pivot of R (~ singular values
  // of the weighted rows): the square root of kMinNormalRcond, so that both paths agree on what
  // is well determined.
  static constexpr double kMinRelativeSingular = 1e-4;

 private:
  Eigen::MatrixXd solve_orthogonal() const;

  int n_;
  int m_;
  Eigen::MatrixXd normal_;  // lower triangle of A^T W A
  Eigen::MatrixXd rhs_;     // A^T W f, N x m
  // The scaled rows for the orthogonal path: per row its span and then span + m values.
  std::vector<BasisSpan> spans_;
  std::vector<double> values_;
};

}  // namespace aldmp::detail
