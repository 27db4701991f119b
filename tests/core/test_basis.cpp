#include "aldmp/basis.hpp"

#include <cmath>

#include <gtest/gtest.h>

#include "aldmp/error.hpp"

namespace aldmp {
namespace {

TEST(Basis, PaperLayoutCentersAndWidths) {
  const Basis basis = Basis::paper_layout(5, 2.0);
  ASSERT_EQ(basis.size(), 5);
  for (int i = 0; i < 5; ++i) EXPECT_DOUBLE_EQ(basis.centers()[i], std::exp(-2.0 * i / 4.0));
  for (int i = 0; i < 4; ++i) {
    const double gap = basis.centers()[i + 1] - basis.centers()[i];
    EXPECT_DOUBLE_EQ(basis.widths()[i], 2.0 / (gap * gap));
  }
  EXPECT_DOUBLE_EQ(basis.widths()[4], basis.widths()[3]);
}

// sum_i phi_i(x) = x exactly (normalized basis times the phase gate of Eq. 3).
TEST(Basis, NormalizedFunctionsSumToThePhase) {
  const Basis basis = Basis::paper_layout(30, 2.0);
  Eigen::VectorXd phi = Eigen::VectorXd::Zero(30);
  for (double x : {1.0, 0.9, 0.5, 0.2, std::exp(-2.0), 0.05, 1e-3, 0.0}) {
    phi.setZero();
    const BasisSpan span = basis.evaluate(x, phi.data());
    double sum = 0.0;
    for (int i = span.first; i <= span.last; ++i) sum += phi[i];
    EXPECT_NEAR(sum, x, 1e-15) << "x = " << x;
  }
}

// Far beyond every center the plain formula is 0/0; ours stays finite (the nearest center wins).
TEST(Basis, FiniteFarFromAllCenters) {
  const Basis basis = Basis::paper_layout(50, 2.0);
  Eigen::VectorXd phi = Eigen::VectorXd::Zero(50);
  Eigen::VectorXd dphi = Eigen::VectorXd::Zero(50);
  const BasisSpan span = basis.evaluate(1e-6, phi.data(), dphi.data());
  ASSERT_LE(span.first, span.last);
  EXPECT_EQ(span.last, 49);
  EXPECT_TRUE(phi.allFinite());
  EXPECT_NEAR(phi[49], 1e-6, 1e-18);
}

TEST(Basis, DerivativeMatchesFiniteDifference) {
  const Basis basis = Basis::paper_layout(20, 2.0);
  const Eigen::VectorXd w = Eigen::VectorXd::LinSpaced(20, -3.0, 5.0).array().sin();
  Eigen::VectorXd phi = Eigen::VectorXd::Zero(20);
  Eigen::VectorXd dphi = Eigen::VectorXd::Zero(20);
  for (double x : {0.95, 0.6, 0.3, 0.15}) {
    phi.setZero();
    dphi.setZero();
    const BasisSpan span = basis.evaluate(x, phi.data(), dphi.data());
    const double analytic = Basis::dot(span, dphi.data(), w.data());
    const double h = 1e-6;
    Eigen::VectorXd plus = Eigen::VectorXd::Zero(20);
    Eigen::VectorXd minus = Eigen::VectorXd::Zero(20);
    const double f_plus = Basis::dot(basis.evaluate(x + h, plus.data()), plus.data(), w.data());
    const double f_minus = Basis::dot(basis.evaluate(x - h, minus.data()), minus.data(), w.data());
    EXPECT_NEAR(analytic, (f_plus - f_minus) / (2 * h), 1e-5 * (1.0 + std::abs(analytic)));
  }
}

TEST(Basis, RejectsBadLayouts) {
  EXPECT_THROW(Basis::paper_layout(1, 2.0), Error);
  EXPECT_THROW(Basis::paper_layout(10, 0.0), Error);
  EXPECT_THROW(Basis::paper_layout(10, NAN), Error);
  EXPECT_THROW(Basis(Eigen::VectorXd::Ones(3), Eigen::VectorXd::Ones(2)), Error);
  Eigen::VectorXd widths = Eigen::VectorXd::Ones(3);
  widths[1] = -1.0;
  EXPECT_THROW(Basis(Eigen::VectorXd::LinSpaced(3, 1, 0.2), widths), Error);
}

}  // namespace
}  // namespace aldmp
