#pragma once
// Gaussian basis of the forcing term and of the speed profiles (paper Eqs. 3-4, Section III):
//   Psi_i(x) = exp(-h_i (x - c_i)^2),  phi_i(x) = Psi_i(x) x / sum_j Psi_j(x).
#include <Eigen/Core>

namespace aldmp {

// Indices [first, last] of the basis functions that are not negligible at a phase; entries of
// phi outside the span are left untouched by evaluate() and must be treated as zero.
struct BasisSpan {
  int first = 0;
  int last = -1;
};

class Basis {
 public:
  // The paper's layout (Section III): c_i = exp(-alpha_x (i-1)/(N-1)), h_i = 2/(c_{i+1}-c_i)^2,
  // h_N = h_{N-1}. The centers are uniform in arc length (Eq. 12). Throws aldmp::Error.
  static Basis paper_layout(int count, double alpha_x);

  // Explicit centers and widths (as loaded from a file). Throws aldmp::Error unless count >= 2,
  // sizes agree, every value is finite, and widths are positive.
  Basis(Eigen::VectorXd centers, Eigen::VectorXd widths);

  int size() const { return static_cast<int>(centers_.size()); }
  const Eigen::VectorXd& centers() const { return centers_; }
  const Eigen::VectorXd& widths() const { return widths_; }

  // phi_i(x) for the significant i into phi[first..last] (and d phi_i/dx into dphi if given).
  // Computed relative to the largest Psi, so it never divides 0 by 0 far from every center.
  // Allocation-free; phi and dphi must hold size() values.
  BasisSpan evaluate(double x, double* phi, double* dphi = nullptr) const noexcept;

  // sum_i weights_i phi_i over a span evaluated before.
  static double dot(const BasisSpan& span, const double* phi, const double* weights) noexcept;

  bool operator==(const Basis& other) const {  // same functions (decreasing_ is derived)
    return centers_ == other.centers_ && widths_ == other.widths_;
  }

 private:
  Eigen::VectorXd centers_;
  Eigen::VectorXd widths_;
  bool decreasing_ = false;  // centers sorted (the paper's layout): find the span by bisection
};

}  // namespace aldmp
