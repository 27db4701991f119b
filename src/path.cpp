#include "aldmp/path.hpp"

#include <cmath>
#include <vector>

#include "aldmp/error.hpp"
#include "aldmp/spatial_scaling.hpp"
#include "ode_solver.hpp"

namespace aldmp {
namespace {

struct PathSystem {
  const Primitive* primitive;
  int dofs;
  std::vector<double> goal;
  // F = mix (sum w phi): the identity (fixed), diag(g - y0) (goal-offset, Eq. 3) or S of the
  // similarity scaling (spatial_scaling.hpp); dofs x dofs, row-major.
  std::vector<double> mix;
  std::vector<double> weights;  // row-major
  std::vector<double> phi;
  std::vector<double> raw;  // sum w phi per DOF

  // Eqs. (9)-(11) divided by L: dy/ds = z / L, dz/ds = (alpha_z (beta_z (g - y) - z) + F) / L,
  // dx/ds = -alpha_x x / L.
  static void rhs(double, const double* y, double* ydot, void* self) noexcept {
    auto& p = *static_cast<PathSystem*>(self);
    const PrimitiveData& d = p.primitive->data();
    const int n = p.primitive->basis_count();
    const double x = y[2 * p.dofs];
    const BasisSpan span = p.primitive->basis().evaluate(x, p.phi.data());
    const double inv_length = 1.0 / d.length;
    for (int j = 0; j < p.dofs; ++j)
      p.raw[j] = Basis::dot(span, p.phi.data(), p.weights.data() + j * n);
    for (int j = 0; j < p.dofs; ++j) {
      double f = 0.0;
      for (int k = 0; k < p.dofs; ++k) f += p.mix[j * p.dofs + k] * p.raw[k];
      const double z = y[p.dofs + j];
      ydot[p.dofs + j] =
          (d.gains.alpha_z * (d.gains.beta_z * (p.goal[j] - y[j]) - z) + f) * inv_length;
      ydot[j] = z * inv_length;
    }
    ydot[2 * p.dofs] = -d.gains.alpha_x * x * inv_length;
  }
};

}  // namespace

PathSamples evaluate_path(const Primitive& primitive, int samples, const Eigen::VectorXd& start,
                          const Eigen::VectorXd& goal) {
  if (primitive.kind() != Kind::kAlDmp) {
    throw Error("evaluate_path: '" + primitive.name() +
                "' is a standard DMP; only an AL-DMP has an arc-length domain");
  }
  if (samples < 2) throw Error("evaluate_path: at least 2 samples, got " + std::to_string(samples));
  const int dofs = primitive.dofs();
  const PrimitiveData& d = primitive.data();
  const Eigen::VectorXd y0 = start.size() == 0 ? d.start : start;
  const Eigen::VectorXd g = goal.size() == 0 ? d.goal : goal;
  if (y0.size() != dofs || g.size() != dofs) {
    throw Error("evaluate_path: start and goal need " + std::to_string(dofs) + " values");
  }
  if (!y0.allFinite() || !g.allFinite()) throw Error("evaluate_path: start or goal not finite");
  PathSystem system{&primitive,
                    dofs,
                    std::vector<double>(g.data(), g.data() + dofs),
                    std::vector<double>(static_cast<std::size_t>(dofs) * dofs, 0.0),
                    {},
                    std::vector<double>(primitive.basis_count()),
                    std::vector<double>(dofs, 0.0)};
  Eigen::VectorXd tangent0 = d.start_tangent;
  double ratio = 1.0;  // of the arc length (similarity scaling)
  if (d.scaling == ForcingScaling::kSimilarity) {
    const SpatialScaling spatial(primitive);
    spatial.compute(y0.data(), g.data(), system.mix.data(), &ratio);
    tangent0 =
        Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(
            system.mix.data(), dofs, dofs) *
        d.start_tangent;
  } else {
    for (int j = 0; j < dofs; ++j) system.mix[j * dofs + j] = 1.0;
  }
  if (d.scaling == ForcingScaling::kGoalOffset) {
    for (int j = 0; j < dofs; ++j) {
      system.mix[j * dofs + j] = g[j] - y0[j];
      tangent0[j] *= (g[j] - y0[j]) / (d.goal[j] - d.start[j]);
    }
  }
  system.weights.resize(static_cast<std::size_t>(dofs) * primitive.basis_count());
  for (int j = 0; j < dofs; ++j) {
    for (int i = 0; i < primitive.basis_count(); ++i) {
      system.weights[j * primitive.basis_count() + i] = d.weights(j, i);
    }
  }
  // Four fixed ERK steps per output interval: the path is smooth in s on the scale L / N.
  const double interval = d.length / (samples - 1);
  detail::OdeSolver solver(2 * dofs + 1, &PathSystem::rhs, &system, Integrator::kErk,
                           interval / 4.0, 4, 0.0, 0.0);
  double* y = solver.state();
  for (int j = 0; j < dofs; ++j) {
    y[j] = y0[j];
    y[dofs + j] = d.length * tangent0[j];  // z = L y'(0), Eq. (32)
  }
  y[2 * dofs] = 1.0;
  solver.reset(0.0);
  PathSamples out;
  out.arc_length.resize(samples);
  out.phase.resize(samples);
  out.position.resize(samples, dofs);
  out.tangent.resize(samples, dofs);
  for (int i = 0; i < samples; ++i) {
    const double s = i * interval;
    if (i > 0 && solver.advance(s) != 0) throw Error("evaluate_path: the integrator failed");
    out.arc_length[i] = ratio * s;  // similarity: the arc length scales with the path
    out.phase[i] = y[2 * dofs];
    for (int j = 0; j < dofs; ++j) {
      out.position(i, j) = y[j];
      out.tangent(i, j) = y[dofs + j] / (ratio * d.length);
    }
  }
  return out;
}

}  // namespace aldmp
