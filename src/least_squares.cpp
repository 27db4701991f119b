#include "least_squares.hpp"

#include <cmath>

#include <Eigen/QR>

namespace aldmp::detail {

BandedLeastSquares::BandedLeastSquares(int unknowns, int right_hand_sides)
    : n_(unknowns),
      m_(right_hand_sides),
      r_(RowMajor::Zero(unknowns, unknowns)),
      qtb_(RowMajor::Zero(unknowns, right_hand_sides)),
      row_end_(Eigen::VectorXi::Constant(unknowns, -1)),
      a_(Eigen::VectorXd::Zero(unknowns)),
      b_(right_hand_sides) {}

void BandedLeastSquares::add_row(const BasisSpan& span, const double* row, const double* rhs,
                                 double weight) {
  if (!(weight > 0.0) || span.last < span.first) return;
  const double root = std::sqrt(weight);
  a_.setZero();
  for (int i = span.first; i <= span.last; ++i) a_[i] = root * row[i];
  for (int c = 0; c < m_; ++c) b_[c] = root * rhs[c];
  int last = span.last;
  for (int j = span.first; j < n_ && j <= last; ++j) {
    if (a_[j] == 0.0) continue;
    if (row_end_[j] < 0) {  // empty row of R: the new row becomes it
      for (int c = j; c <= last; ++c) r_(j, c) = a_[c];
      for (int c = 0; c < m_; ++c) qtb_(j, c) = b_[c];
      row_end_[j] = last;
      return;
    }
    const double rjj = r_(j, j);
    const double aj = a_[j];
    const double radius = std::sqrt(rjj * rjj + aj * aj);  // no overflow: |entries| << 1e150
    const double cosine = rjj / radius;
    const double sine = aj / radius;
    const int end = std::max(last, row_end_[j]);
    for (int c = j; c <= end; ++c) {
      const double rc = r_(j, c);
      const double ac = a_[c];
      r_(j, c) = cosine * rc + sine * ac;
      a_[c] = -sine * rc + cosine * ac;
    }
    for (int c = 0; c < m_; ++c) {
      const double qc = qtb_(j, c);
      const double bc = b_[c];
      qtb_(j, c) = cosine * qc + sine * bc;
      b_[c] = -sine * qc + cosine * bc;
    }
    a_[j] = 0.0;
    row_end_[j] = end;
    last = end;
  }
}

Eigen::MatrixXd BandedLeastSquares::solve() const {
  Eigen::CompleteOrthogonalDecomposition<Eigen::MatrixXd> decomposition(r_);
  return decomposition.solve(Eigen::MatrixXd(qtb_));
}

}  // namespace aldmp::detail
