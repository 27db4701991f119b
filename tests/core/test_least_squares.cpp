// The banded least squares behind every fit: the normal-equation path where the rows are well
// conditioned, the orthogonal (Givens + complete orthogonal decomposition) path where they are
// not, and both against a dense reference.
#include <cmath>
#include <random>
#include <vector>

#include <gtest/gtest.h>
#include <Eigen/QR>

#include "aldmp/basis.hpp"
#include "least_squares.hpp"

namespace aldmp {
namespace {

struct Problem {
  Eigen::MatrixXd a;  // weighted dense rows
  Eigen::MatrixXd b;
  detail::BandedLeastSquares banded;
};

// Rows of the paper's basis at the phases of `arc` (s / L), three right-hand sides.
Problem problem_at(const std::vector<double>& arc, int n, unsigned seed) {
  const Basis basis = Basis::paper_layout(n, 2.0);
  Problem p{Eigen::MatrixXd::Zero(static_cast<Eigen::Index>(arc.size()), n),
            Eigen::MatrixXd::Zero(static_cast<Eigen::Index>(arc.size()), 3),
            detail::BandedLeastSquares(n, 3)};
  std::mt19937 random(seed);
  std::uniform_real_distribution<double> weight(0.5, 2.0);
  std::normal_distribution<double> value(0.0, 10.0);
  Eigen::VectorXd phi = Eigen::VectorXd::Zero(n);
  for (std::size_t k = 0; k < arc.size(); ++k) {
    phi.setZero();
    const BasisSpan span = basis.evaluate(std::exp(-2.0 * arc[k]), phi.data());
    const double w = weight(random) / static_cast<double>(arc.size());
    const double rhs[3] = {value(random), std::sin(5.0 * arc[k]), 1.0};
    p.banded.add_row(span, phi.data(), rhs, w);
    const auto row = static_cast<Eigen::Index>(k);
    for (int i = span.first; i <= span.last; ++i) p.a(row, i) = std::sqrt(w) * phi[i];
    for (int c = 0; c < 3; ++c) p.b(row, c) = std::sqrt(w) * rhs[c];
  }
  return p;
}

TEST(BandedLeastSquares, WellCoveredPhaseUsesTheNormalEquationsAndMatchesADenseQr) {
  for (const int n : {10, 50, 80}) {
    std::vector<double> arc;
    for (int k = 0; k <= 5000; ++k)
      arc.push_back(std::pow(k / 5000.0, 1.5));  // uneven, like a real speed
    Problem p = problem_at(arc, n, 7u);
    bool by_normal = false;
    const Eigen::MatrixXd got = p.banded.solve(&by_normal);
    EXPECT_TRUE(by_normal) << "N = " << n;
    const Eigen::MatrixXd reference = p.a.colPivHouseholderQr().solve(p.b);
    EXPECT_LE((got - reference).norm(), 1e-10 * reference.norm()) << "N = " << n;
  }
}

TEST(BandedLeastSquares, AnUncoveredPhaseRangeFallsBackToTheMinimumNormSolution) {
  // Samples only in the first third of the phase and a handful of them: rank deficient.
  for (const int count : {4, 40}) {
    std::vector<double> arc;
    for (int k = 0; k < count; ++k) arc.push_back(0.3 * k / (count - 1));
    Problem p = problem_at(arc, 30, 11u);
    bool by_normal = true;
    const Eigen::MatrixXd got = p.banded.solve(&by_normal);
    EXPECT_FALSE(by_normal) << count << " samples";
    ASSERT_TRUE(got.allFinite());
    // The Moore-Penrose solution with the same rank threshold: the same residual as a dense
    // minimum-norm solve, and no larger weights.
    Eigen::CompleteOrthogonalDecomposition<Eigen::MatrixXd> dense;
    dense.setThreshold(detail::BandedLeastSquares::kMinRelativeSingular);
    dense.compute(p.a);
    const Eigen::MatrixXd reference = dense.solve(p.b);
    EXPECT_LE((p.a * got - p.b).norm(), (p.a * reference - p.b).norm() + 1e-9 * p.b.norm())
        << count;
    EXPECT_LE(got.norm(), reference.norm() * (1.0 + 1e-6) + 1e-9) << count;
  }
}

// The smoothness penalty of the shape fit: the same solution as the dense rows stacked with the
// penalty rows, and none of it on weights whose scale_i w_i are linear in i (data they fit
// exactly are not biased).
TEST(BandedLeastSquares, SecondDifferencePenaltyMatchesADenseSolveAndSparesLinearWeights) {
  std::vector<double> arc;
  for (int k = 0; k <= 2000; ++k) arc.push_back(k / 2000.0);
  const int n = 30;
  const Eigen::VectorXd scale = Basis::paper_layout(n, 2.0).centers();
  Problem p = problem_at(arc, n, 5u);
  const double relative = 0.1;
  p.banded.penalize_second_differences(relative, scale);
  const double weight = relative * (p.a.transpose() * p.a).diagonal().mean();
  Eigen::MatrixXd stacked = Eigen::MatrixXd::Zero(p.a.rows() + n - 2, n);
  stacked.topRows(p.a.rows()) = p.a;
  for (int i = 0; i + 2 < n; ++i) {
    stacked(p.a.rows() + i, i) = std::sqrt(weight) * scale[i];
    stacked(p.a.rows() + i, i + 1) = -2.0 * std::sqrt(weight) * scale[i + 1];
    stacked(p.a.rows() + i, i + 2) = std::sqrt(weight) * scale[i + 2];
  }
  Eigen::MatrixXd rhs = Eigen::MatrixXd::Zero(stacked.rows(), 3);
  rhs.topRows(p.a.rows()) = p.b;
  const Eigen::MatrixXd reference = stacked.colPivHouseholderQr().solve(rhs);
  const Eigen::MatrixXd got = p.banded.solve();
  EXPECT_LE((got - reference).norm(), 1e-10 * reference.norm());

  // Weights with scale_i w_i = 3 - 2 i / n, and rows that they fit exactly.
  const Basis basis = Basis::paper_layout(n, 2.0);
  Eigen::VectorXd linear(n);
  for (int i = 0; i < n; ++i) linear[i] = (3.0 - 2.0 * i / n) / scale[i];
  detail::BandedLeastSquares exact(n, 1);
  Eigen::VectorXd phi = Eigen::VectorXd::Zero(n);
  for (const double s : arc) {
    phi.setZero();
    const BasisSpan span = basis.evaluate(std::exp(-2.0 * s), phi.data());
    const double value = Basis::dot(span, phi.data(), linear.data());
    exact.add_row(span, phi.data(), &value, 1.0 / static_cast<double>(arc.size()));
  }
  exact.penalize_second_differences(10.0, scale);
  EXPECT_LE((exact.solve().col(0) - linear).norm(), 1e-9 * linear.norm());
}

TEST(BandedLeastSquares, NoRowsGiveZeroWeights) {
  detail::BandedLeastSquares empty(5, 2);
  const Eigen::MatrixXd w = empty.solve();
  ASSERT_EQ(w.rows(), 5);
  ASSERT_EQ(w.cols(), 2);
  EXPECT_EQ(w.norm(), 0.0);
}

}  // namespace
}  // namespace aldmp
