#include "aldmp/spatial_scaling.hpp"

#include <algorithm>
#include <cmath>

namespace aldmp {

namespace {

// By ScalingNote: its name, and what the fallback did (for a CLI warning).
struct NoteText {
  std::string_view name, message;
};
constexpr NoteText kNoteTexts[] = {
    {"exact", "similarity scaling: exact"},
    {"small-offset",
     "similarity scaling: the new start-to-goal offset is below 2 % of the demonstrated one, so "
     "the shape is not turned or scaled (translated only, blended below 2 %)"},
    {"closed-loop",
     "similarity scaling: the demonstration's start and goal coincide (a closed loop), so the "
     "shape is not turned or scaled (translated only)"},
    {"opposite",
     "similarity scaling: the new goal is (almost) opposite the demonstrated one; the shape is "
     "turned by a half turn in the plane of the demonstrated motion"},
};

}  // namespace

std::string_view to_string(ScalingNote note) {
  return kNoteTexts[static_cast<std::size_t>(note)].name;
}
std::string_view scaling_fallback_message(ScalingNote note) {
  return kNoteTexts[static_cast<std::size_t>(note)].message;
}

namespace {

// The primitive's own motion, M^(1/2) (y - y0), at 401 points: Eqs. (9)-(11) over u = s / L in
// [0, 1] (AL-DMP, z0 = L y'(0)) or Eqs. (1)-(2), (5) over u = t / tau in [0, ln(1e3) / alpha_x]
// (standard DMP, z0 = 0), by the classical Runge-Kutta method (4 steps per point).
Eigen::MatrixXd own_path(const Primitive& primitive, const std::vector<double>& root) {
  const PrimitiveData& d = primitive.data();
  const int n = primitive.dofs();
  const bool arc = d.kind == Kind::kAlDmp;
  const double end = arc ? 1.0 : std::max(1.0, std::log(1e3) / d.gains.alpha_x);
  const int points = 401;
  const int substeps = 4;
  const double h = end / ((points - 1) * substeps);
  Eigen::VectorXd phi = Eigen::VectorXd::Zero(primitive.basis_count());
  // state: y (n), z (n), x
  const auto rate = [&](const Eigen::VectorXd& s) {
    Eigen::VectorXd out(2 * n + 1);
    const BasisSpan span = primitive.basis().evaluate(s[2 * n], phi.data());
    for (int j = 0; j < n; ++j) {
      const Eigen::VectorXd row = d.weights.row(j).transpose();
      double f = Basis::dot(span, phi.data(), row.data());
      if (d.scaling == ForcingScaling::kGoalOffset) f *= d.goal[j] - d.start[j];
      out[n + j] = d.gains.alpha_z * (d.gains.beta_z * (d.goal[j] - s[j]) - s[n + j]) + f;
      out[j] = s[n + j];
    }
    out[2 * n] = -d.gains.alpha_x * s[2 * n];
    return out;
  };
  Eigen::VectorXd state = Eigen::VectorXd::Zero(2 * n + 1);
  state.head(n) = d.start;
  if (arc) state.segment(n, n) = d.length * d.start_tangent;
  state[2 * n] = 1.0;
  Eigen::MatrixXd path(points, n);
  for (int i = 0; i < points; ++i) {
    for (int j = 0; j < n; ++j) path(i, j) = root[j] * (state[j] - d.start[j]);
    if (i + 1 == points) break;
    for (int step = 0; step < substeps; ++step) {
      const Eigen::VectorXd k1 = rate(state);
      const Eigen::VectorXd k2 = rate(state + 0.5 * h * k1);
      const Eigen::VectorXd k3 = rate(state + 0.5 * h * k2);
      const Eigen::VectorXd k4 = rate(state + h * k3);
      state += h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
    }
  }
  return path;
}

// Entry (i, j) of the minimal rotation taking the unit vector a to the unit vector b,
// c = a . b > -1: R = I + K + K^2 / (1 + c), K = b a^T - a b^T, K^2 = c (b a^T + a b^T) -
// b b^T - a a^T.
template <typename A, typename B>
double rotation_entry(const A& a, const B& b, double c, int i, int j) noexcept {
  const double k = b(i) * a(j) - a(i) * b(j);
  const double k2 = c * (b(i) * a(j) + a(i) * b(j)) - b(i) * b(j) - a(i) * a(j);
  return (i == j ? 1.0 : 0.0) + k + k2 / (1.0 + c);
}

}  // namespace

SpatialScaling::SpatialScaling(const Primitive& primitive, int spatial_dofs)
    : scaling_(primitive.data().scaling),
      dofs_(primitive.dofs()),
      spatial_dofs_(spatial_dofs > 0 && spatial_dofs < dofs_ ? spatial_dofs : dofs_) {
  const PrimitiveData& d = primitive.data();
  root_.assign(dofs_, 1.0);
  if (d.kind == Kind::kAlDmp) {
    for (int j = 0; j < dofs_; ++j) root_[j] = std::sqrt(d.metric[j]);
  }
  demo_offset_.resize(dofs_);
  demo_.resize(dofs_);
  plane_.assign(dofs_, 0.0);
  double norm2 = 0.0;
  for (int j = 0; j < dofs_; ++j) {
    demo_offset_[j] = d.goal[j] - d.start[j];
    demo_[j] = j < spatial_dofs_ ? root_[j] * demo_offset_[j] : 0.0;
    norm2 += demo_[j] * demo_[j];
  }
  demo_norm_ = std::sqrt(norm2);
  // The primitive's own path (in the metric's coordinates, from its start): its size (the
  // AL-DMP's L, a standard DMP's travel) tells a closed loop, its largest excursion across the
  // offset is the plane of the motion (the half turn's).
  const Eigen::MatrixXd path = own_path(primitive, root_).leftCols(spatial_dofs_);
  double size = 0.0;  // (the AL-DMP's L over all its DOFs)
  for (Eigen::Index k = 1; k < path.rows(); ++k) size += (path.row(k) - path.row(k - 1)).norm();
  closed_loop_ = !(demo_norm_ > kClosedLoopFraction * size);
  if (closed_loop_) return;
  for (double& value : demo_) value /= demo_norm_;
  double best = 0.0;
  for (Eigen::Index k = 0; k < path.rows(); ++k) {
    std::vector<double> across(dofs_, 0.0);
    for (int j = 0; j < spatial_dofs_; ++j) across[j] = path(k, j);
    double along = 0.0;
    for (int j = 0; j < dofs_; ++j) along += across[j] * demo_[j];
    double norm = 0.0;
    for (int j = 0; j < dofs_; ++j) {
      across[j] -= along * demo_[j];
      norm += across[j] * across[j];
    }
    if (norm > best * (1.0 + 1e-9)) {
      best = norm;
      plane_ = across;
    }
  }
  if (!(best > 1e-18 * norm2)) {  // a straight motion: the axis least aligned with it
    int axis = 0;
    for (int j = 1; j < spatial_dofs_; ++j) {
      if (std::abs(demo_[j]) < std::abs(demo_[axis])) axis = j;
    }
    plane_.assign(dofs_, 0.0);
    plane_[axis] = 1.0;
    for (int j = 0; j < dofs_; ++j) plane_[j] -= demo_[axis] * demo_[j];
  }
  double plane_norm = 0.0;
  for (double value : plane_) plane_norm += value * value;
  plane_norm = std::sqrt(plane_norm);
  for (double& value : plane_) value /= plane_norm;
}

ScalingNote SpatialScaling::compute(const double* start, const double* goal, double* matrix,
                                    double* ratio) const noexcept {
  const int n = dofs_;
  if (ratio != nullptr) *ratio = 1.0;
  for (int i = 0; i < n * n; ++i) matrix[i] = 0.0;
  if (scaling_ == ForcingScaling::kGoalOffset) {
    for (int j = 0; j < n; ++j) matrix[j * n + j] = (goal[j] - start[j]) / demo_offset_[j];
    return ScalingNote::kExact;
  }
  if (scaling_ == ForcingScaling::kSimilarity && !closed_loop_) {
    return similarity(start, goal, matrix, ratio);
  }
  for (int j = 0; j < n; ++j) matrix[j * n + j] = 1.0;
  return scaling_ == ForcingScaling::kSimilarity ? ScalingNote::kClosedLoop : ScalingNote::kExact;
}

ScalingNote SpatialScaling::similarity(const double* start, const double* goal, double* matrix,
                                       double* ratio) const noexcept {
  const int n = dofs_;
  const int m = spatial_dofs_;  // S is s R on the first m DOFs, the identity on the rest
  double norm2 = 0.0;
  for (int j = 0; j < m; ++j) {
    const double offset = root_[j] * (goal[j] - start[j]);
    norm2 += offset * offset;
  }
  const double norm = std::sqrt(norm2);
  const double scale = norm / demo_norm_;
  if (!(scale > kSimilarityMinRatio)) {
    for (int j = 0; j < n; ++j) matrix[j * n + j] = 1.0;
    return ScalingNote::kSmallOffset;
  }
  const auto a = [this](int j) { return demo_[j]; };
  const auto b = [&](int j) { return root_[j] * (goal[j] - start[j]) / norm; };
  const auto p = [this](int j) { return plane_[j]; };
  double c = 0.0;
  for (int j = 0; j < m; ++j) c += a(j) * b(j);
  // Near the half turn the minimal rotation's plane is undefined: a quarter turn to the plane
  // of the motion, then the minimal rotation from there (exactly a -> b; in 2-D the same
  // rotation as the minimal one).
  const bool opposite = 1.0 + c < 1e-6;
  double c_pb = 0.0;
  if (opposite) {
    for (int j = 0; j < m; ++j) c_pb += p(j) * b(j);
  }
  for (int i = m; i < n; ++i) matrix[i * n + i] = 1.0;
  for (int i = 0; i < m; ++i) {
    for (int j = 0; j < m; ++j) {
      double r = 0.0;
      if (opposite) {
        for (int k = 0; k < m; ++k) {
          r += rotation_entry(p, b, c_pb, i, k) * rotation_entry(a, p, 0.0, k, j);
        }
      } else {
        r = rotation_entry(a, b, c, i, j);
      }
      matrix[i * n + j] = scale * r * root_[j] / root_[i];  // S = s M^(-1/2) R M^(1/2)
    }
  }
  // Between kSimilarityMinRatio and twice it: S = (1 - w) I + w s R, w a C1 cubic in s.
  const double t = scale / kSimilarityMinRatio - 1.0;
  double arc_ratio = scale;
  ScalingNote note = opposite ? ScalingNote::kOpposite : ScalingNote::kExact;
  if (t < 1.0) {
    const double w = t * t * (3.0 - 2.0 * t);
    for (int i = 0; i < m; ++i) {
      for (int j = 0; j < m; ++j) matrix[i * n + j] *= w;
      matrix[i * n + i] += 1.0 - w;
    }
    arc_ratio = (1.0 - w) + w * scale;
    note = ScalingNote::kSmallOffset;
  }
  if (ratio != nullptr) *ratio = arc_ratio;
  return note;
}

Eigen::MatrixXd SpatialScaling::matrix(const Eigen::VectorXd& start, const Eigen::VectorXd& goal,
                                       ScalingNote* note, double* ratio) const {
  Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> m(dofs_, dofs_);
  const ScalingNote result = compute(start.data(), goal.data(), m.data(), ratio);
  if (note != nullptr) *note = result;
  return m;
}

}  // namespace aldmp
