#include "aldmp/basis.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "aldmp/error.hpp"

namespace aldmp {
namespace {
// Basis functions whose exponent exceeds the smallest one by more than this contribute less
// than exp(-46) ~ 1e-20 of the largest and are skipped.
constexpr double kNegligibleExponent = 46.0;
}  // namespace

Basis Basis::paper_layout(int count, double alpha_x) {
  if (count < 2) {
    throw Error("basis count must be at least 2, got " + std::to_string(count));
  }
  if (!(alpha_x > 0.0) || !std::isfinite(alpha_x)) {
    throw Error("alpha_x must be positive and finite, got " + std::to_string(alpha_x));
  }
  Eigen::VectorXd centers(count);
  Eigen::VectorXd widths(count);
  for (int i = 0; i < count; ++i) {
    centers[i] = std::exp(-alpha_x * i / (count - 1));
  }
  for (int i = 0; i + 1 < count; ++i) {
    const double gap = centers[i + 1] - centers[i];
    widths[i] = 2.0 / (gap * gap);
  }
  widths[count - 1] = widths[count - 2];
  return Basis(std::move(centers), std::move(widths));
}

Basis::Basis(Eigen::VectorXd centers, Eigen::VectorXd widths)
    : centers_(std::move(centers)), widths_(std::move(widths)) {
  if (centers_.size() < 2) {
    throw Error("basis: at least 2 centers are needed, got " + std::to_string(centers_.size()));
  }
  if (widths_.size() != centers_.size()) {
    throw Error("basis: " + std::to_string(centers_.size()) + " centers but " +
                std::to_string(widths_.size()) + " widths");
  }
  for (Eigen::Index i = 0; i < centers_.size(); ++i) {
    if (!std::isfinite(centers_[i])) {
      throw Error("basis: center " + std::to_string(i) + " is not finite");
    }
    if (!(widths_[i] > 0.0) || !std::isfinite(widths_[i])) {
      throw Error("basis: width " + std::to_string(i) + " must be positive and finite, got " +
                  std::to_string(widths_[i]));
    }
  }
  decreasing_ = true;
  for (Eigen::Index i = 1; i < centers_.size(); ++i)
    decreasing_ = decreasing_ && centers_[i] < centers_[i - 1];
}

BasisSpan Basis::evaluate(double x, double* phi, double* dphi) const noexcept {
  const int n = size();
  const double* c = centers_.data();
  const double* h = widths_.data();
  const auto exponent = [&](int i) {
    const double d = x - c[i];
    return h[i] * d * d;
  };
  BasisSpan span{n, -1};
  double min_exponent = INFINITY;
  if (decreasing_) {
    // Bisection for the first center below x, then the smallest exponent next to it; the
    // exponents grow away from there, so the span is where they stay within the cut-off.
    int lo = 0;
    int hi = n;
    while (lo < hi) {
      const int mid = (lo + hi) / 2;
      if (c[mid] > x) {
        lo = mid + 1;
      } else {
        hi = mid;
      }
    }
    int best = std::min(lo, n - 1);
    if (lo > 0 && exponent(lo - 1) < exponent(best)) best = lo - 1;
    while (best > 0 && exponent(best - 1) < exponent(best)) --best;
    while (best + 1 < n && exponent(best + 1) < exponent(best)) ++best;
    min_exponent = exponent(best);
    span.first = best;
    span.last = best;
    while (span.first > 0 && exponent(span.first - 1) - min_exponent <= kNegligibleExponent)
      --span.first;
    while (span.last + 1 < n && exponent(span.last + 1) - min_exponent <= kNegligibleExponent)
      ++span.last;
  } else {
    for (int i = 0; i < n; ++i) min_exponent = std::min(min_exponent, exponent(i));
    for (int i = 0; i < n; ++i) {
      if (exponent(i) - min_exponent > kNegligibleExponent) continue;
      span.first = std::min(span.first, i);
      span.last = i;
    }
  }
  double sum = 0.0;
  double sum_derivative = 0.0;
  // Psi_i scaled by exp(min_exponent): the ratios of Eq. (3) are unchanged.
  for (int i = span.first; i <= span.last; ++i) {
    const double d = x - c[i];
    const double psi = std::exp(-(h[i] * d * d - min_exponent));
    phi[i] = psi;
    sum += psi;
    if (dphi != nullptr) {
      dphi[i] = -2.0 * h[i] * d * psi;  // dPsi_i/dx (same scale)
      sum_derivative += dphi[i];
    }
  }
  const double inv_sum = 1.0 / sum;
  for (int i = span.first; i <= span.last; ++i) {
    const double psi = phi[i];
    phi[i] = psi * x * inv_sum;
    if (dphi != nullptr) {
      // d/dx [Psi x / S] = (Psi' x + Psi) / S - Psi x S' / S^2
      dphi[i] = (dphi[i] * x + psi) * inv_sum - psi * x * sum_derivative * inv_sum * inv_sum;
    }
  }
  return span;
}

double Basis::dot(const BasisSpan& span, const double* phi, const double* weights) noexcept {
  double value = 0.0;
  for (int i = span.first; i <= span.last; ++i) value += weights[i] * phi[i];
  return value;
}

}  // namespace aldmp
