#pragma once
// The reference table of the Stepper: the primitive's own motion (its start, goal, z0) in
// u = s / L (AL-DMP, Eqs. 9-11) or u = t / tau (DMP, Eqs. 1-2, 5): y, z and dz/du at uniform u,
// and the path of a motion with another start and goal from it (seeks).
#include <vector>

#include "stepper/model.hpp"

namespace aldmp::detail {

// exp(A u) for the transformation system in u (u = s / L or t / tau) without forcing:
// d(y - g)/du = z, dz/du = -alpha beta (y - g) - alpha z, i.e. A = [[0, 1], [-ab, -a]].
struct Flow {
  double m00, m01, m10, m11;
};
Flow attractor_flow(double alpha, double beta, double u) noexcept;

class ReferenceTable {
 public:
  // RK4 over u; `phi` is basis scratch.
  ReferenceTable(const Model& model, std::vector<double>& phi);

  int samples() const noexcept { return samples_; }
  double step() const noexcept { return step_; }
  // Node i, DOF j.
  double y(int i, int j) const noexcept { return y_[index(i, j)]; }
  double z(int i, int j) const noexcept { return z_[index(i, j)]; }
  double dz(int i, int j) const noexcept { return dz_[index(i, j)]; }

  // The path of the motion from `start` to `goal` at u: the table (cubic Hermite in u) moved by
  // the linearity of Eqs. (9)-(10) in y0 and g:
  //   y - g = S (y_ref - g_ref) + [exp(A u) (D, 0)]_0,  z = S z_ref + [exp(A u) (D, 0)]_1,
  // D = (y0 - g) - S (y0_ref - g_ref), S the spatial scaling's matrix (Model::path_transform;
  // also the map of z0, as in start()): diagonal for fixed and goal-offset scaling.
  void at(double u, const double* start, const double* goal, double* y_out,
          double* z_out) const noexcept;

 private:
  std::size_t index(int i, int j) const noexcept {
    return static_cast<std::size_t>(i) * model_.dofs + j;
  }
  void integrate(std::vector<double>& phi);

  const Model& model_;
  int samples_ = 0;
  double step_ = 0.0;
  double end_ = 0.0;
  std::vector<double> y_, z_, dz_;
  // Scratch of at(): S, and the table's y - g_ref and z at u.
  mutable std::vector<double> transform_, offset_, velocity_;
};

}  // namespace aldmp::detail
