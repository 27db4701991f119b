#include "least_squares.hpp"

#include <algorithm>
#include <cmath>

#include <Eigen/Cholesky>
#include <Eigen/QR>

namespace aldmp::detail {

BandedLeastSquares::BandedLeastSquares(int unknowns, int right_hand_sides)
    : n_(unknowns),
      m_(right_hand_sides),
      normal_(Eigen::MatrixXd::Zero(unknowns, unknowns)),
      rhs_(Eigen::MatrixXd::Zero(unknowns, right_hand_sides)) {}

void BandedLeastSquares::reserve(int rows, int width) {
  spans_.reserve(static_cast<std::size_t>(std::max(rows, 0)));
  values_.reserve(static_cast<std::size_t>(std::max(rows, 0)) *
                  static_cast<std::size_t>(std::max(width, 0) + m_));
}

void BandedLeastSquares::add_row(const BasisSpan& span, const double* row, const double* rhs,
                                 double weight) {
  if (!(weight > 0.0) || span.last < span.first) return;
  const double root = std::sqrt(weight);
  const std::size_t at = values_.size();
  values_.resize(at + static_cast<std::size_t>(span.last - span.first + 1 + m_));
  double* a = values_.data() + at;
  double* b = a + (span.last - span.first + 1);
  for (int i = span.first; i <= span.last; ++i) a[i - span.first] = root * row[i];
  for (int c = 0; c < m_; ++c) b[c] = root * rhs[c];
  spans_.push_back(span);
  // The lower triangle of the span's block, and the right-hand sides (column-major: columns
  // are contiguous).
  for (int c = span.first; c <= span.last; ++c) {
    const double ac = a[c - span.first];
    double* column = normal_.col(c).data();
    for (int r = c; r <= span.last; ++r) column[r] += a[r - span.first] * ac;
  }
  for (int c = 0; c < m_; ++c) {
    double* column = rhs_.col(c).data();
    const double bc = b[c];
    for (int r = span.first; r <= span.last; ++r) column[r] += a[r - span.first] * bc;
  }
}

void BandedLeastSquares::penalize_second_differences(double relative, const Eigen::VectorXd& scale,
                                                     const Eigen::VectorXd& row_weight) {
  if (!(relative > 0.0) || n_ < 3 || spans_.empty()) return;
  const double weight = relative * normal_.diagonal().mean();
  const std::vector<double> zeros(static_cast<std::size_t>(m_), 0.0);
  Eigen::VectorXd row = Eigen::VectorXd::Zero(n_);
  for (int i = 0; i + 2 < n_; ++i) {
    row[i] = scale[i];
    row[i + 1] = -2.0 * scale[i + 1];
    row[i + 2] = scale[i + 2];
    add_row(BasisSpan{i, i + 2}, row.data(), zeros.data(),
            row_weight.size() == 0 ? weight : weight * row_weight[i]);
  }
}

Eigen::MatrixXd BandedLeastSquares::solve(bool* by_normal_equations) const {
  if (by_normal_equations != nullptr) *by_normal_equations = false;
  if (spans_.empty()) return Eigen::MatrixXd::Zero(n_, m_);
  const Eigen::LDLT<Eigen::MatrixXd, Eigen::Lower> ldlt(normal_);
  if (ldlt.info() == Eigen::Success && ldlt.isPositive() && ldlt.rcond() > kMinNormalRcond) {
    Eigen::MatrixXd solution = ldlt.solve(rhs_);
    if (solution.allFinite()) {
      if (by_normal_equations != nullptr) *by_normal_equations = true;
      return solution;
    }
  }
  return solve_orthogonal();
}

Eigen::MatrixXd BandedLeastSquares::solve_orthogonal() const {
  using RowMajor = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  RowMajor r = RowMajor::Zero(n_, n_);  // upper triangular (rotations walk along rows)
  RowMajor qtb = RowMajor::Zero(n_, m_);
  Eigen::VectorXi row_end = Eigen::VectorXi::Constant(n_, -1);
  Eigen::VectorXd a = Eigen::VectorXd::Zero(n_);
  Eigen::VectorXd b(m_);
  std::size_t at = 0;
  for (const BasisSpan& span : spans_) {
    const int width = span.last - span.first + 1;
    a.setZero();
    for (int i = 0; i < width; ++i) a[span.first + i] = values_[at + static_cast<std::size_t>(i)];
    for (int c = 0; c < m_; ++c) b[c] = values_[at + static_cast<std::size_t>(width + c)];
    at += static_cast<std::size_t>(width + m_);
    int last = span.last;
    for (int j = span.first; j < n_ && j <= last; ++j) {
      if (a[j] == 0.0) continue;
      if (row_end[j] < 0) {  // empty row of R: the new row becomes it
        for (int c = j; c <= last; ++c) r(j, c) = a[c];
        for (int c = 0; c < m_; ++c) qtb(j, c) = b[c];
        row_end[j] = last;
        break;
      }
      const double rjj = r(j, j);
      const double aj = a[j];
      const double radius = std::sqrt(rjj * rjj + aj * aj);  // no overflow: |entries| << 1e150
      const double cosine = rjj / radius;
      const double sine = aj / radius;
      const int end = std::max(last, row_end[j]);
      for (int c = j; c <= end; ++c) {
        const double rc = r(j, c);
        const double ac = a[c];
        r(j, c) = cosine * rc + sine * ac;
        a[c] = -sine * rc + cosine * ac;
      }
      for (int c = 0; c < m_; ++c) {
        const double qc = qtb(j, c);
        const double bc = b[c];
        qtb(j, c) = cosine * qc + sine * bc;
        b[c] = -sine * qc + cosine * bc;
      }
      a[j] = 0.0;
      row_end[j] = end;
      last = end;
    }
  }
  // Directions the rows excite less than kMinRelativeSingular of the best (basis functions only
  // the far tails of the samples reach: a stretch of the phase without samples) are left out, so
  // their weights are those of the minimum norm, ~0, not 1e13.
  Eigen::CompleteOrthogonalDecomposition<Eigen::MatrixXd> decomposition;
  decomposition.setThreshold(kMinRelativeSingular);
  decomposition.compute(r);
  return decomposition.solve(Eigen::MatrixXd(qtb));
}

}  // namespace aldmp::detail
