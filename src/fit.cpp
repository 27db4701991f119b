#include "aldmp/fit.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <vector>

#include <Eigen/Cholesky>
#include <Eigen/QR>

#include "aldmp/envelope.hpp"
#include "aldmp/error.hpp"
#include "least_squares.hpp"

namespace aldmp {
namespace detail {
ArcLengthSamples arc_length_of(const Demonstration& demo, const FitOptions& options);
}
namespace {

// Basis functions a sample's row spans in the paper's layout (exponents within 46 of the
// largest, h = 2 / gap^2: about 10), for reserving the least-squares rows.
constexpr int kTypicalSpan = 12;

// The shape fit's smoothness penalty (issue 24, part 4; docs/design.md, "Shape weights under
// noise"): second differences of c_i w_i ~ f(c_i), the forcing term at the centers (uniform in
// arc length), kShapeSmoothness of the mean diagonal of A^T W A, spared where the unpenalized
// forcing is rougher than kShapeCornerRoughness times its median (a corner, a pause, the end of
// a path that stops at speed), as (that / roughness)^2, and not on the last basis function.
// Under 0.5 % of L of noise the weights move 4.9 % instead of 5.3 % (median, LASA-like shapes).
// Without the sparing, or at 0.3, the hand-guided fits' spatial error and growth after s = L
// exceed their bounds.
constexpr double kShapeSmoothness = 0.1;
constexpr double kShapeCornerRoughness = 2.0;

// The penalty's row weights from the unpenalized weights (n x dofs): 1 where the second
// difference of scale_i w_i (its norm over the DOFs) is at most kShapeCornerRoughness x the
// median, (that / it)^2 above, 0 for the last.
Eigen::VectorXd smoothness_row_weights(const Eigen::MatrixXd& unpenalized,
                                       const Eigen::VectorXd& scale) {
  const int n = static_cast<int>(unpenalized.rows());
  Eigen::VectorXd roughness(n - 2);
  for (int i = 0; i + 2 < n; ++i) {
    roughness[i] = (scale[i] * unpenalized.row(i) - 2.0 * scale[i + 1] * unpenalized.row(i + 1) +
                    scale[i + 2] * unpenalized.row(i + 2))
                       .norm();
  }
  std::vector<double> sorted(roughness.data(), roughness.data() + roughness.size());
  std::nth_element(sorted.begin(), sorted.begin() + static_cast<std::ptrdiff_t>(sorted.size() / 2),
                   sorted.end());
  const double corner = kShapeCornerRoughness * sorted[sorted.size() / 2];
  Eigen::VectorXd weights = Eigen::VectorXd::Ones(n - 2);
  for (int i = 0; i + 2 < n; ++i) {
    if (roughness[i] > corner) weights[i] = (corner / roughness[i]) * (corner / roughness[i]);
  }
  // The last row holds the basis function centered at s = L, which sets the approach to the
  // goal: penalized, arm7's rollout finished 171 ms later (4.114 s), spared 24 ms (3.967 s).
  weights[n - 3] = 0.0;
  return weights;
}

std::string where(const Demonstration& demo) {
  return demo.source.empty() ? std::string("demonstration") : demo.source;
}

// First and second derivative weights, at `at`, of the quadratic through three abscissae.
struct Quadratic {
  double first[3];
  double second[3];
};
Quadratic quadratic(double s0, double s1, double s2, double at) {
  const double d0 = (s0 - s1) * (s0 - s2);
  const double d1 = (s1 - s0) * (s1 - s2);
  const double d2 = (s2 - s0) * (s2 - s1);
  return {
      {((at - s1) + (at - s2)) / d0, ((at - s0) + (at - s2)) / d1, ((at - s0) + (at - s1)) / d2},
      {2.0 / d0, 2.0 / d1, 2.0 / d2}};
}

// Three sample indices around k whose abscissae differ by at least `step` (central where
// possible, one-sided at the ends): the stencil of Eq. (18) with a minimum step.
struct Stencil {
  int index[3];
};

// Time derivatives of the columns of `values` at every sample (3-point, non-uniform).
void time_derivatives(const Eigen::VectorXd& t, const Eigen::MatrixXd& values,
                      Eigen::MatrixXd& first, Eigen::MatrixXd* second) {
  const int k_count = static_cast<int>(t.size());
  first.resize(values.rows(), values.cols());
  if (second != nullptr) second->resize(values.rows(), values.cols());
  for (int k = 0; k < k_count; ++k) {
    const int c = std::clamp(k, 1, k_count - 2);
    const Quadratic q = quadratic(t[c - 1], t[c], t[c + 1], t[k]);
    first.row(k) = q.first[0] * values.row(c - 1) + q.first[1] * values.row(c) +
                   q.first[2] * values.row(c + 1);
    if (second != nullptr) {
      second->row(k) = q.second[0] * values.row(c - 1) + q.second[1] * values.row(c) +
                       q.second[2] * values.row(c + 1);
    }
  }
}

Eigen::VectorXd metric_of(const Demonstration& demo, const FitOptions& options) {
  if (options.metric.size() == 0) return Eigen::VectorXd::Ones(demo.dofs());
  if (options.metric.size() != demo.dofs()) {
    throw Error(where(demo) + ": metric has " + std::to_string(options.metric.size()) +
                " values for " + std::to_string(demo.dofs()) + " degrees of freedom");
  }
  for (int j = 0; j < demo.dofs(); ++j) {
    if (!(options.metric[j] > 0.0) || !std::isfinite(options.metric[j])) {
      std::ostringstream message;
      message << where(demo) << ": metric[" << j << "] must be positive and finite, got "
              << options.metric[j];
      throw Error(message.str());
    }
  }
  return options.metric;
}

void check_options(const Demonstration& demo, const FitOptions& options) {
  if (options.basis_count < 2) {
    throw Error(where(demo) + ": basis count must be at least 2, got " +
                std::to_string(options.basis_count));
  }
  if (options.timing_basis_count != 0 &&
      (options.timing_basis_count < 2 || options.timing_basis_count > kMaxBasisCount)) {
    throw Error(where(demo) + ": timing basis count must be 0 (automatic) or 2.." +
                std::to_string(kMaxBasisCount) + ", got " +
                std::to_string(options.timing_basis_count));
  }
  const auto positive = [&](double value, const char* name) {
    if (!(value > 0.0) || !std::isfinite(value)) {
      std::ostringstream message;
      message << where(demo) << ": " << name << " must be positive and finite, got " << value;
      throw Error(message.str());
    }
  };
  positive(options.gains.alpha_z, "alpha_z");
  positive(options.gains.beta_z, "beta_z");
  positive(options.gains.alpha_x, "alpha_x");
  if (options.min_arc_step) positive(*options.min_arc_step, "min_arc_step");
  if (!(options.start_ramp_time >= 0.0) || !std::isfinite(options.start_ramp_time)) {
    std::ostringstream message;
    message << where(demo) << ": start_ramp_time must be >= 0 and finite, got "
            << options.start_ramp_time;
    throw Error(message.str());
  }
}

// The demonstration smoothed as options.smoothing says (automatic when unset), with the delta
// the noise calls for in `resolved` (preprocess(), demonstration.hpp).
Demonstration prepared(const Demonstration& demo, const FitOptions& options, FitOptions& resolved) {
  validate(demo, 3);
  check_bounds(demo);  // what loading the primitive would refuse, before the work
  check_options(demo, options);
  resolved = options;
  if (options.smoothing == 0.0) return demo;  // off: preprocess() would return it unchanged
  Preprocessed pre = preprocess(
      demo, {options.smoothing, options.min_arc_step, options.metric, options.keep_start_delay});
  resolved.min_arc_step = pre.min_arc_step;
  return std::move(pre.demo);
}

// Scale of the forcing term per degree of freedom (Eq. 3), or an error where it vanishes.
Eigen::VectorXd forcing_scale(const Demonstration& demo, const FitOptions& options) {
  const int dofs = demo.dofs();
  Eigen::VectorXd scale = Eigen::VectorXd::Ones(dofs);
  // Similarity scaling applies S to the forcing term at execution: its weights are fixed's.
  if (options.scaling != ForcingScaling::kGoalOffset) return scale;
  for (int j = 0; j < dofs; ++j) {
    const double offset = demo.positions(demo.samples() - 1, j) - demo.positions(0, j);
    const double range = demo.positions.col(j).maxCoeff() - demo.positions.col(j).minCoeff();
    if (!(std::abs(offset) > 1e-6 * range) || offset == 0.0) {
      std::ostringstream message;
      message << where(demo) << ": degree of freedom " << j
              << (static_cast<int>(demo.names.size()) > j ? " (" + demo.names[j] + ")" : "")
              << ": g - y0 = " << offset << " (range " << range
              << ") is too small for scaling goal-offset, the weights would explode; use "
                 "scaling similarity (the whole shape turned and scaled with the start-to-goal "
                 "vector) or fixed";
      throw Error(message.str());
    }
    scale[j] = offset;
  }
  return scale;
}

PrimitiveData common_fields(const Demonstration& demo, const FitOptions& options) {
  PrimitiveData data;
  data.name = options.name;
  data.kind = options.kind;
  data.gains = options.gains;
  data.scaling = options.scaling;
  const Basis basis = Basis::paper_layout(options.basis_count, options.gains.alpha_x);
  data.centers = basis.centers();
  data.widths = basis.widths();
  data.start = demo.positions.row(0).transpose();
  data.goal = demo.positions.row(demo.samples() - 1).transpose();
  data.duration = demo.time[demo.samples() - 1] - demo.time[0];
  return data;
}

// Trapezoid weights of the abscissae (sum = range): a least-squares fit weighted by them
// approximates the integral of the squared error, independent of how densely it was sampled.
Eigen::VectorXd trapezoid_weights(const Eigen::VectorXd& abscissae) {
  const int k_count = static_cast<int>(abscissae.size());
  Eigen::VectorXd weights(k_count);
  for (int k = 0; k < k_count; ++k) {
    const double left = k > 0 ? abscissae[k] - abscissae[k - 1] : 0.0;
    const double right = k + 1 < k_count ? abscissae[k + 1] - abscissae[k] : 0.0;
    weights[k] = 0.5 * (left + right);
  }
  return weights;
}

// The speed weights of Eq. (25) refined so that the executed profile reproduces the
// demonstration's timing: Levenberg-Marquardt from the linear solution of Eq. (26) on two kinds
// of residuals at a subset of the demonstration's samples,
//   time:  t_model(s_k) - t_k, with t_model(s) = int_0^s ds / sdot_executed(x(s))   [s]
//   speed: (sdot_executed(x_k) - ||ydot_k||) T / v_ref                              [s]
// Eq. (26) alone fits speed residuals, which weigh the slow ends of a rest-to-rest motion
// (little arc length, much time) too little: the executed motion then runs several % fast.
// sdot_executed includes the terminal envelope and the floor, exactly as the stepper runs it.
// The motion's own clock at time t after a start from rest: the Stepper ramps the speed scale
// k from 0 to 1 over `ramp` (cubic, 3 u^2 - 2 u^3), so the clock is int_0^t k = ramp (u^3 -
// u^4 / 2), u = t / ramp, and t - ramp / 2 after the ramp.
double ramp_clock(double t, double ramp) {
  if (!(ramp > 0.0) || t >= ramp) return t - 0.5 * std::max(ramp, 0.0);
  const double u = t / ramp;
  return ramp * u * u * u * (1.0 - 0.5 * u);
}

// The least-squares problem of the arc-phase speed weights (Eq. 25 with the floor and the
// terminal envelope): residuals in time (the model's t(s), by quadrature) and in speed at
// samples of the demonstration, with their Jacobian in the weights.
class SpeedWeightFit {
 public:
  SpeedWeightFit(const Basis& basis, const ArcLengthSamples& arc, const Eigen::VectorXd& time,
                 double alpha_x, double speed_reference, double start_ramp_time)
      : basis_(basis),
        arc_(arc),
        n_(basis.size()),
        speed_reference_(speed_reference),
        floor_(kSpeedFloorFraction * speed_reference),
        width_(terminal_envelope_width(basis.size()) * arc.length) {
    const int k_count = static_cast<int>(time.size());
    tabulate_cells(alpha_x);
    pick_samples(time, start_ramp_time);
    cumulative_.resize(cells_ + 1);
    cumulative_jacobian_.resize(cells_ + 1, n_);
    residual_.resize(2 * r_count_);
    jacobian_.resize(2 * r_count_, n_);
    speed_scale_ = (time[k_count - 1] - time[0]) / speed_reference;
  }

  // The weighted cost of weights `v`; the residuals (and with_jacobian, the Jacobian) are kept.
  double evaluate(const Eigen::VectorXd& v, bool with_jacobian) {
    integrate_time(v, with_jacobian);
    const Eigen::VectorXd sample_fit =
        speed_reference_ * (1.0 + (sample_phi_ * v).array()).matrix();
    double cost = 0.0;
    for (int r = 0; r < r_count_; ++r) {
      const double u = std::clamp(arc_.arc_length[picked_[r]] / h_, 0.0, double(cells_));
      const int i = std::min(static_cast<int>(u), cells_ - 1);
      const double w = u - i;
      residual_[r] = (1 - w) * cumulative_[i] + w * cumulative_[i + 1] - sample_time_[r];
      double slope = 0.0;
      const double speed = speed_floor_max(sample_fit[r] * sample_envelope_[r], floor_, &slope);
      residual_[r_count_ + r] = (speed - arc_.speed[picked_[r]]) * speed_scale_;
      if (with_jacobian) {
        jacobian_.row(r) =
            (1 - w) * cumulative_jacobian_.row(i) + w * cumulative_jacobian_.row(i + 1);
        jacobian_.row(r_count_ + r) =
            (speed_scale_ * slope * sample_envelope_[r] * speed_reference_) * sample_phi_.row(r);
      }
      cost += sample_weight_[r] *
              (residual_[r] * residual_[r] + residual_[r_count_ + r] * residual_[r_count_ + r]);
    }
    return cost;
  }

  const Eigen::VectorXd& residual() const { return residual_; }
  const Eigen::MatrixXd& jacobian() const { return jacobian_; }
  const Eigen::VectorXd& row_weight() const { return row_weight_; }

 private:
  double envelope_at(double s) const {
    return terminal_envelope((arc_.length - s) / width_, nullptr);
  }

  Eigen::MatrixXd basis_rows(const Eigen::VectorXd& phases) const {
    Eigen::MatrixXd rows = Eigen::MatrixXd::Zero(phases.size(), n_);
    Eigen::VectorXd row = Eigen::VectorXd::Zero(n_);
    for (Eigen::Index m = 0; m < phases.size(); ++m) {
      const BasisSpan span = basis_.evaluate(phases[m], row.data());
      for (int i = span.first; i <= span.last; ++i) rows(m, i) = row[i];
    }
    return rows;
  }

  // Quadrature of t_model: midpoint rule on cells of s. At s = L the envelope takes the speed
  // to the floor, so a node there would count 1 / floor.
  void tabulate_cells(double alpha_x) {
    cells_ = std::max(1000, 20 * n_);
    h_ = arc_.length / cells_;
    Eigen::VectorXd cell_phase(cells_);
    cell_envelope_.resize(cells_);
    for (int m = 0; m < cells_; ++m) {
      const double s_mid = (m + 0.5) * h_;
      cell_phase[m] = std::exp(-alpha_x * s_mid / arc_.length);  // Eq. (12)
      cell_envelope_[m] = envelope_at(s_mid);
    }
    cell_phi_ = basis_rows(cell_phase);
  }

  // ~10 residual samples per basis function (at least 300) are plenty for N unknowns and keep
  // the normal equations (samples x N^2) cheap.
  void pick_samples(const Eigen::VectorXd& time, double start_ramp_time) {
    const int k_count = static_cast<int>(time.size());
    const int stride = std::max(1, k_count / std::max(300, 10 * n_));
    for (int k = 0; k < k_count; k += stride) picked_.push_back(k);
    if (picked_.back() != k_count - 1) picked_.push_back(k_count - 1);
    r_count_ = static_cast<int>(picked_.size());
    sample_time_.resize(r_count_);
    Eigen::VectorXd sample_phase(r_count_);
    sample_envelope_.resize(r_count_);
    for (int r = 0; r < r_count_; ++r) {
      // The model's time is the motion's clock (the start ramp makes it lag real time).
      sample_time_[r] = ramp_clock(time[picked_[r]] - time[0], start_ramp_time);
      sample_phase[r] = arc_.phase[picked_[r]];
      sample_envelope_[r] = envelope_at(arc_.arc_length[picked_[r]]);
    }
    sample_phi_ = basis_rows(sample_phase);
    sample_weight_ = trapezoid_weights(sample_time_);
    row_weight_.resize(2 * r_count_);
    row_weight_ << sample_weight_, sample_weight_;
  }

  // The model's time at the cell boundaries (and its Jacobian), the integral of ds / sdot.
  void integrate_time(const Eigen::VectorXd& v, bool with_jacobian) {
    const Eigen::VectorXd cell_fit = speed_reference_ * (1.0 + (cell_phi_ * v).array()).matrix();
    cumulative_[0] = 0.0;
    if (with_jacobian) cumulative_jacobian_.row(0).setZero();
    for (int m = 0; m < cells_; ++m) {
      double slope = 0.0;
      const double speed = speed_floor_max(cell_fit[m] * cell_envelope_[m], floor_, &slope);
      cumulative_[m + 1] = cumulative_[m] + h_ / speed;
      if (with_jacobian) {
        const double d_inverse = -slope * cell_envelope_[m] * speed_reference_ / (speed * speed);
        cumulative_jacobian_.row(m + 1) =
            cumulative_jacobian_.row(m) + (h_ * d_inverse) * cell_phi_.row(m);
      }
    }
  }

  const Basis& basis_;
  const ArcLengthSamples& arc_;
  const int n_;
  const double speed_reference_;
  const double floor_;
  const double width_;
  int cells_ = 0;
  double h_ = 0.0;
  Eigen::VectorXd cell_envelope_;
  Eigen::MatrixXd cell_phi_;
  std::vector<int> picked_;
  int r_count_ = 0;
  Eigen::VectorXd sample_time_;
  Eigen::VectorXd sample_envelope_;
  Eigen::MatrixXd sample_phi_;
  Eigen::VectorXd sample_weight_;
  Eigen::VectorXd row_weight_;
  Eigen::VectorXd cumulative_;
  Eigen::MatrixXd cumulative_jacobian_;
  Eigen::VectorXd residual_;
  Eigen::MatrixXd jacobian_;
  double speed_scale_ = 0.0;
};

Eigen::VectorXd refine_speed_weights(const Basis& basis, const ArcLengthSamples& arc,
                                     const Eigen::VectorXd& time, double alpha_x,
                                     double speed_reference, double start_ramp_time,
                                     Eigen::VectorXd weights) {
  const int n = basis.size();
  SpeedWeightFit fit(basis, arc, time, alpha_x, speed_reference, start_ramp_time);
  const Eigen::VectorXd& row_weight = fit.row_weight();
  double cost = fit.evaluate(weights, true);
  double damping = 1e-3;
  for (int iteration = 0; iteration < 50; ++iteration) {
    const Eigen::MatrixXd weighted = row_weight.cwiseSqrt().asDiagonal() * fit.jacobian();
    Eigen::MatrixXd normal = Eigen::MatrixXd::Zero(n, n);
    normal.selfadjointView<Eigen::Lower>().rankUpdate(weighted.transpose());
    normal = normal.selfadjointView<Eigen::Lower>();
    const Eigen::VectorXd gradient =
        fit.jacobian().transpose() * row_weight.cwiseProduct(fit.residual());
    bool improved = false;
    while (damping < 1e12) {
      Eigen::MatrixXd system = normal;
      system.diagonal() += damping * normal.diagonal() +
                           Eigen::VectorXd::Constant(n, 1e-12 * normal.diagonal().maxCoeff());
      const Eigen::VectorXd trial = weights - system.ldlt().solve(gradient);
      const double trial_cost = fit.evaluate(trial, false);
      if (std::isfinite(trial_cost) && trial_cost < cost) {
        const double decrease = (cost - trial_cost) / cost;
        weights = trial;
        cost = fit.evaluate(weights, true);
        damping = std::max(damping / 3.0, 1e-9);
        improved = decrease > 1e-10;
        break;
      }
      damping *= 4.0;
    }
    if (!improved) break;
  }
  return weights;
}

// Time-phase timing (docs/design.md, "Timing"). With the clock u, x_t = exp(-alpha_x u) and
// sdot = v_ref sum_i v_i phi_i(x_t) (phi of the timing basis), v_ref = L / T, the arc length is
// linear in v:
//   s(t) / L = sum_i v_i C_i(u),  C_i(u) = int_0^u phi_i(x_t(u')) du'.
// The clock is that of the Stepper after a start from rest: u = ramp_clock(t - t_0) / T (the
// demonstration ends at u = 1 - ramp / (2 T)). Least squares on s / L at max(100, 5 N) of the
// samples (C by Simpson's rule between them: O(rows x span), not O(samples)), weighted by
// their trapezoid weights in u (the integral of the squared timing error), with speed rows
// (a smooth speed) and three heavily weighted rows: s(T) = L and the demonstration's speeds at
// t_0 and T (sdot = 0 for a rest-to-rest motion). The fitted Eq. (27) over the same phase comes
// from a banded fit at the same rows.
struct TimePhaseFit {
  Eigen::VectorXd speed;
  Eigen::VectorXd accel;
  // The fitted s(t) against the demonstration's at the rows, in L: the RMS over the clock
  // (trapezoid weights) and the largest.
  double rms_error = 0.0;
  double max_error = 0.0;
  // |t_model - t_demo| [s] where s first reaches (1 - 1e-3) L (the arrival within 1e-3 L of the
  // goal), both interpolated linearly between the rows.
  double arrival_error = 0.0;
};

// The clock u where `s` (at the rows' clocks `u`) first reaches `level`, linear between rows.
double first_crossing(const Eigen::VectorXd& u, const Eigen::VectorXd& s, double level) {
  for (Eigen::Index m = 1; m < s.size(); ++m) {
    if (s[m] >= level) {
      const double ds = s[m] - s[m - 1];
      const double w = ds > 0.0 ? std::clamp((level - s[m - 1]) / ds, 0.0, 1.0) : 1.0;
      return u[m - 1] + w * (u[m] - u[m - 1]);
    }
  }
  return u[u.size() - 1];
}
// The rows of the time-phase fit (s / L at the rows, speeds, the ends) before weighting.
struct TimePhaseRows {
  Eigen::MatrixXd design;
  Eigen::VectorXd target;
  Eigen::MatrixXd speed_design;
  Eigen::VectorXd speed_target;
  Eigen::VectorXd accel_target;
  std::vector<BasisSpan> spans;
  Eigen::VectorXd row_phase;
  Eigen::VectorXd cumulative;  // C_i at the last row
  int count = 0;               // rows of samples
  double end_u = 0.0;          // the clock at the last sample
};

TimePhaseRows time_phase_rows(const Basis& basis, const ArcLengthSamples& arc,
                              const Eigen::VectorXd& time, const Eigen::MatrixXd& speed_rate,
                              double alpha_x, double speed_reference, double accel_reference,
                              double start_ramp_time) {
  TimePhaseRows result;
  const int n = basis.size();
  const int k_count = static_cast<int>(time.size());
  const double duration = time[k_count - 1] - time[0];
  const int stride = std::max(1, (k_count - 1) / std::max(100, 5 * n));
  const int rows = (k_count - 1 + stride - 1) / stride + 1;
  Eigen::MatrixXd& design = result.design;
  Eigen::VectorXd& target = result.target;
  Eigen::MatrixXd& speed_design = result.speed_design;
  Eigen::VectorXd& speed_target = result.speed_target;
  Eigen::VectorXd& accel_target = result.accel_target;
  std::vector<BasisSpan>& spans = result.spans;
  Eigen::VectorXd& row_phase = result.row_phase;
  Eigen::VectorXd& cumulative = result.cumulative;
  design.resize(2 * rows + 3, n);
  target.resize(2 * rows + 3);
  speed_design = Eigen::MatrixXd::Zero(rows, n);
  speed_target.resize(rows);
  accel_target.resize(rows);
  spans.resize(static_cast<std::size_t>(rows));
  row_phase.resize(rows);
  cumulative = Eigen::VectorXd::Zero(n);
  Eigen::VectorXd phi = Eigen::VectorXd::Zero(n);
  Eigen::VectorXd middle = Eigen::VectorXd::Zero(n);
  Eigen::VectorXd previous = Eigen::VectorXd::Zero(n);
  BasisSpan previous_span{};
  double previous_u = 0.0;
  int r = 0;
  // Only the rows' samples: C between consecutive rows by Simpson's rule (the rows are a tenth
  // of a basis width apart), so the cost is O(rows x span), not O(samples).
  for (int k = 0;; k = std::min(k + stride, k_count - 1)) {
    // The clock lags real time by the start ramp's integral of 1 - k (ramp_clock).
    const double u = ramp_clock(time[k] - time[0], start_ramp_time) / duration;
    const BasisSpan span = basis.evaluate(std::exp(-alpha_x * u), phi.data());
    if (r > 0) {
      const BasisSpan mid =
          basis.evaluate(std::exp(-alpha_x * 0.5 * (u + previous_u)), middle.data());
      const double sixth = (u - previous_u) / 6.0;
      for (int i = previous_span.first; i <= previous_span.last; ++i)
        cumulative[i] += sixth * previous[i];
      for (int i = mid.first; i <= mid.last; ++i) cumulative[i] += 4.0 * sixth * middle[i];
      for (int i = span.first; i <= span.last; ++i) cumulative[i] += sixth * phi[i];
      for (int i = mid.first; i <= mid.last; ++i) middle[i] = 0.0;
    }
    design.row(r) = cumulative.transpose();
    target[r] = arc.arc_length[k] / arc.length;
    for (int i = span.first; i <= span.last; ++i) speed_design(r, i) = phi[i];
    speed_target[r] = arc.speed[k] / speed_reference;
    accel_target[r] = speed_rate(k, 0) / accel_reference;
    spans[static_cast<std::size_t>(r)] = span;
    row_phase[r] = u;
    ++r;
    for (int i = previous_span.first; i <= previous_span.last; ++i) previous[i] = 0.0;
    previous.swap(phi);
    previous_span = span;
    previous_u = u;
    if (k == k_count - 1) break;
  }
  result.count = r;
  result.end_u = previous_u;
  return result;
}

// s / L rows weighted by the clock's trapezoid weights, the speed rows after them and the three
// heavy rows of the ends (s(T) = L, sdot(0), sdot(T)); returns the rows used.
int weight_time_phase_rows(const Basis& basis, const ArcLengthSamples& arc, int k_count,
                           double alpha_x, double speed_reference,
                           const Eigen::VectorXd& row_weights, TimePhaseRows& rows) {
  constexpr double kEndRowWeight = 1e4;    // against row weights summing to 1
  constexpr double kSpeedRowWeight = 1e2;  // speeds in v_ref
  constexpr double kSpeedResidualWeight = 5.0;
  const int n = basis.size();
  Eigen::MatrixXd& design = rows.design;
  Eigen::VectorXd& target = rows.target;
  const Eigen::MatrixXd& speed_design = rows.speed_design;
  const Eigen::VectorXd& speed_target = rows.speed_target;
  const Eigen::VectorXd& cumulative = rows.cumulative;
  const double end_u = rows.end_u;
  int r = rows.count;
  for (int m = 0; m < r; ++m) {
    const double root = std::sqrt(row_weights[m]);
    design.row(m) *= root;
    target[m] *= root;
  }
  // Speed rows, weighted like an s-error of one basis spacing's ripple: without them the fitted
  // speed may ripple at the basis scale (its s(t) still exact), and so the acceleration, which
  // a reactive speed cap under tight limits cannot follow.
  const double speed_scale = kSpeedResidualWeight / (n - 1);
  for (int m = 0; m < r; ++m) {
    const double root = speed_scale * std::sqrt(row_weights[m]);
    design.row(r + m) = root * speed_design.row(m);
    target[r + m] = root * speed_target[m];
  }
  r += r;
  const double end_root = std::sqrt(kEndRowWeight);
  design.row(r) = end_root * cumulative.transpose();
  target[r] = end_root;
  Eigen::VectorXd phi = Eigen::VectorXd::Zero(n);
  const double speed_root = std::sqrt(kSpeedRowWeight);
  for (int end = 0; end < 2; ++end) {
    phi.setZero();
    basis.evaluate(end == 0 ? 1.0 : std::exp(-alpha_x * end_u), phi.data());
    design.row(r + 1 + end) = speed_root * phi.transpose();
    target[r + 1 + end] = speed_root * arc.speed[end == 0 ? 0 : k_count - 1] / speed_reference;
  }
  return r + 3;
}

TimePhaseFit fit_time_phase(const Basis& basis, const ArcLengthSamples& arc,
                            const Eigen::VectorXd& time, const Eigen::MatrixXd& speed_rate,
                            double alpha_x, double speed_reference, double accel_reference,
                            double start_ramp_time) {
  const int n = basis.size();
  const int k_count = static_cast<int>(time.size());
  const double duration = time[k_count - 1] - time[0];
  TimePhaseRows rows = time_phase_rows(basis, arc, time, speed_rate, alpha_x, speed_reference,
                                       accel_reference, start_ramp_time);
  const int r = rows.count;
  const Eigen::MatrixXd& design = rows.design;
  const Eigen::VectorXd& target = rows.target;
  const Eigen::VectorXd& row_phase = rows.row_phase;
  const Eigen::MatrixXd& speed_design = rows.speed_design;
  const Eigen::VectorXd& accel_target = rows.accel_target;
  const std::vector<BasisSpan>& spans = rows.spans;
  const Eigen::VectorXd row_weights = trapezoid_weights(row_phase.head(r));
  // The fitted Eq. (27) over the same phase, at the same rows.
  detail::BandedLeastSquares accel(n, 1);
  for (int m = 0; m < r; ++m) {
    const Eigen::VectorXd row = speed_design.row(m).transpose();
    accel.add_row(spans[static_cast<std::size_t>(m)], row.data(), &accel_target[m], row_weights[m]);
  }
  // The unweighted s / L rows, for the arrival of the fitted s(t).
  const Eigen::MatrixXd s_design = design.topRows(r);
  const Eigen::VectorXd s_target = target.head(r);
  const int used =
      weight_time_phase_rows(basis, arc, k_count, alpha_x, speed_reference, row_weights, rows);
  const int s_rows = r;  // the first rows fit s / L (weighted by sqrt(row_weights))
  TimePhaseFit result;
  // Normal equations (N x N, cost rows x N^2 / 2): the columns are smooth integrals and the
  // problem is well conditioned; a relative ridge of 1e-12 guards the exactly singular case
  // (fewer samples than basis functions).
  Eigen::MatrixXd normal = Eigen::MatrixXd::Zero(n, n);
  normal.selfadjointView<Eigen::Lower>().rankUpdate(design.topRows(used).transpose());
  normal.diagonal().array() += 1e-12 * normal.diagonal().maxCoeff();
  const Eigen::VectorXd rhs = design.topRows(used).transpose() * target.head(used);
  result.speed = normal.selfadjointView<Eigen::Lower>().ldlt().solve(rhs);
  result.accel = accel.solve().col(0);
  const Eigen::VectorXd weighted_error =
      design.topRows(s_rows) * result.speed - target.head(s_rows);
  result.rms_error = std::sqrt(weighted_error.squaredNorm() / std::max(row_weights.sum(), 1e-300));
  for (int m = 0; m < s_rows; ++m) {
    const double root = std::sqrt(row_weights[m]);
    if (root > 0.0)
      result.max_error = std::max(result.max_error, std::abs(weighted_error[m]) / root);
  }
  const Eigen::VectorXd model = s_design * result.speed;
  const Eigen::VectorXd clock = row_phase.head(s_rows);
  result.arrival_error = std::abs(first_crossing(clock, model, 1.0 - 1e-3) -
                                  first_crossing(clock, s_target, 1.0 - 1e-3)) *
                         duration;
  return result;
}

// Eq. (22) for the shape weights at every sample, and for arc-phase Eqs. (26)-(27) at the same
// rows: data.weights, and the linear arc-phase timing weights (speed, acceleration) if asked.
void fit_shape(const Demonstration& demo, const ArcLengthSamples& arc, const Basis& basis,
               const FitOptions& options, const Eigen::VectorXd& scale,
               const Eigen::MatrixXd& speed_rate, PrimitiveData& data,
               Eigen::MatrixXd* timing_weights) {
  const int k_count = demo.samples();
  const int dofs = demo.dofs();
  const int n = options.basis_count;
  const Gains& gains = options.gains;
  const double length = arc.length;
  const bool arc_phase = timing_weights != nullptr;
  const Eigen::VectorXd arc_weights = trapezoid_weights(arc.arc_length);
  const Eigen::VectorXd time_weights = trapezoid_weights(demo.time);
  detail::BandedLeastSquares shape(n, dofs);
  detail::BandedLeastSquares timing(n, arc_phase ? 2 : 1);
  shape.reserve(k_count, kTypicalSpan);
  if (arc_phase) timing.reserve(k_count, kTypicalSpan);
  Eigen::VectorXd phi = Eigen::VectorXd::Zero(n);
  Eigen::VectorXd target(dofs);
  for (int k = 0; k < k_count; ++k) {
    const BasisSpan span = basis.evaluate(arc.phase[k], phi.data());
    for (int j = 0; j < dofs; ++j) {
      // Eq. (22): f_k = L^2 y''_k - alpha_z (beta_z (g - y_k) - L y'_k)
      const double f = length * length * arc.second(k, j) -
                       gains.alpha_z * (gains.beta_z * (data.goal[j] - demo.positions(k, j)) -
                                        length * arc.first(k, j));
      target[j] = f / scale[j];
    }
    shape.add_row(span, phi.data(), target.data(), arc_weights[k]);
    if (arc_phase) {
      // Eq. (26): ||ydot_k|| / v_ref - 1 = sum v^s phi(x_k);  Eq. (27) likewise for sddot.
      const double timing_target[2] = {arc.speed[k] / data.speed_reference - 1.0,
                                       speed_rate(k, 0) / data.accel_reference};
      timing.add_row(span, phi.data(), timing_target, time_weights[k]);
    }
  }
  if (n >= 3) {
    shape.penalize_second_differences(kShapeSmoothness, basis.centers(),
                                      smoothness_row_weights(shape.solve(), basis.centers()));
  }
  data.weights = shape.solve().transpose();
  if (arc_phase) *timing_weights = timing.solve();
}

// Time-phase: Eq. (26) over the clock (fit_time_phase) with N_t timing basis functions,
// options.timing_basis_count or automatic.
TimePhaseFit fit_timing(const Demonstration& demo, const ArcLengthSamples& arc, const Basis& basis,
                        const FitOptions& options, const Eigen::MatrixXd& speed_rate,
                        const PrimitiveData& data) {
  const int k_count = demo.samples();
  const int n = options.basis_count;
  const Gains& gains = options.gains;
  const auto timed_with = [&](int count) {
    return fit_time_phase(timing_basis_of(basis, count, gains.alpha_x), arc, demo.time, speed_rate,
                          gains.alpha_x, data.speed_reference, data.accel_reference,
                          options.start_ramp_time);
  };
  const bool automatic = options.timing_basis_count == 0;
  // Automatic: from N, but at least the default 30 (a speed profile needs that detail whatever
  // the path's shape needs), within the cap of the samples.
  const int cap = std::max(n, std::min(kMaxAutoTimingBasis, (k_count - 1) / 4));
  int count =
      automatic ? std::max(n, std::min(kDefaultTimingBasis, cap)) : options.timing_basis_count;
  if (!automatic) return timed_with(count);
  // Up the ladder M, 1.5 M, 2.25 M, ... until within the tolerance, the cap, or two steps in
  // a row that gain less than 10 % each (the noise of the recording, or a profile no basis of
  // this kind resolves better); then the smallest count within 10 % of the best seen.
  const auto excess = [](const TimePhaseFit& f) {
    return std::max({f.rms_error / kTimingTolerance, f.max_error / (4.0 * kTimingTolerance),
                     f.arrival_error / kArrivalTolerance});
  };
  std::vector<std::pair<int, TimePhaseFit>> tried;
  tried.emplace_back(count, timed_with(count));
  double best = excess(tried.back().second);
  int flat_steps = 0;
  while (best > 1.0 && count < cap && flat_steps < 2) {
    const double previous = excess(tried.back().second);
    count = std::min(cap, (3 * count + 1) / 2);
    tried.emplace_back(count, timed_with(count));
    const double now = excess(tried.back().second);
    flat_steps = now < 0.9 * previous ? 0 : flat_steps + 1;
    best = std::min(best, now);
  }
  for (auto& tried_pair : tried) {
    if (excess(tried_pair.second) <= std::max(1.0, 1.1 * best)) return std::move(tried_pair.second);
  }
  return std::move(tried.back().second);  // not reached: the best one qualifies
}

Primitive fit_al_dmp(const Demonstration& demo, const FitOptions& options) {
  const ArcLengthSamples arc = detail::arc_length_of(demo, options);
  const Gains& gains = options.gains;
  PrimitiveData data = common_fields(demo, options);
  const double length = arc.length;
  const double duration = data.duration;
  data.length = length;
  data.metric = metric_of(demo, options);
  data.start_tangent = arc.first.row(0).transpose();
  data.timing = options.timing;
  data.speed_reference = length / duration;
  data.accel_reference = data.speed_reference / duration;
  const Eigen::VectorXd scale = forcing_scale(demo, options);

  // d(speed)/dt, the data of Eq. (27).
  Eigen::MatrixXd speed_rate;
  time_derivatives(demo.time, arc.speed, speed_rate, nullptr);

  const Basis basis(data.centers, data.widths);
  const bool arc_phase = options.timing == Timing::kArcPhase;
  Eigen::MatrixXd timing_weights;
  fit_shape(demo, arc, basis, options, scale, speed_rate, data,
            arc_phase ? &timing_weights : nullptr);
  if (arc_phase) {
    data.speed_weights =
        refine_speed_weights(basis, arc, demo.time, gains.alpha_x, data.speed_reference,
                             options.start_ramp_time, timing_weights.col(0));
    data.accel_weights = timing_weights.col(1);
  } else {
    TimePhaseFit timed = fit_timing(demo, arc, basis, options, speed_rate, data);
    data.speed_weights = std::move(timed.speed);
    data.accel_weights = std::move(timed.accel);
  }
  return Primitive(std::move(data));
}

Primitive fit_dmp(const Demonstration& demo, const FitOptions& options) {
  const int k_count = demo.samples();
  const int dofs = demo.dofs();
  const int n = options.basis_count;
  const Gains& gains = options.gains;
  PrimitiveData data = common_fields(demo, options);
  const double tau = data.duration;
  const Eigen::VectorXd scale = forcing_scale(demo, options);
  Eigen::MatrixXd velocity;
  Eigen::MatrixXd acceleration;
  time_derivatives(demo.time, demo.positions, velocity, &acceleration);
  const Basis basis(data.centers, data.widths);
  const Eigen::VectorXd time_weights = trapezoid_weights(demo.time);
  detail::BandedLeastSquares shape(n, dofs);
  shape.reserve(k_count, kTypicalSpan);
  Eigen::VectorXd phi = Eigen::VectorXd::Zero(n);
  Eigen::VectorXd target(dofs);
  for (int k = 0; k < k_count; ++k) {
    const double x = std::exp(-gains.alpha_x * (demo.time[k] - demo.time[0]) / tau);  // Eq. (5)
    const BasisSpan span = basis.evaluate(x, phi.data());
    for (int j = 0; j < dofs; ++j) {
      // Eqs. (1)-(2): F = tau^2 yddot - alpha_z (beta_z (g - y) - tau ydot)
      const double f = tau * tau * acceleration(k, j) -
                       gains.alpha_z * (gains.beta_z * (data.goal[j] - demo.positions(k, j)) -
                                        tau * velocity(k, j));
      target[j] = f / scale[j];
    }
    shape.add_row(span, phi.data(), target.data(), time_weights[k]);
  }
  data.weights = shape.solve().transpose();
  return Primitive(std::move(data));
}

}  // namespace

ArcLengthSamples arc_length_samples(const Demonstration& input, const FitOptions& options) {
  FitOptions resolved;
  const Demonstration demo = prepared(input, options, resolved);
  return detail::arc_length_of(demo, resolved);
}

namespace detail {
namespace {

// Eqs. (14)-(17), (23): the speed, arc length and phase at every sample, checked.
void measure_arc_length(const Demonstration& demo, const Eigen::VectorXd& metric,
                        const FitOptions& options, ArcLengthSamples& arc) {
  const int k_count = demo.samples();
  const int dofs = demo.dofs();
  // Eq. (17) with second-order central differences on the real time stamps.
  Eigen::MatrixXd velocity;
  time_derivatives(demo.time, demo.positions, velocity, nullptr);
  arc.speed =
      (velocity.array().square().rowwise() * metric.transpose().array()).rowwise().sum().sqrt();
  // Eqs. (14)-(16): the trapezoidal rule on the real (possibly non-uniform) stamps.
  arc.arc_length.resize(k_count);
  arc.arc_length[0] = 0.0;
  for (int k = 1; k < k_count; ++k) {
    arc.arc_length[k] = arc.arc_length[k - 1] +
                        0.5 * (demo.time[k] - demo.time[k - 1]) * (arc.speed[k - 1] + arc.speed[k]);
  }
  arc.length = arc.arc_length[k_count - 1];
  if (!std::isfinite(arc.length)) {
    std::ostringstream message;
    message << where(demo) << ": the path length is not finite (L = " << arc.length
            << "): the speeds overflow; are the time stamps in seconds (time scale)?";
    throw Error(message.str());
  }
  double extent = 0.0;
  for (int j = 0; j < dofs; ++j) {
    extent = std::max(extent, std::sqrt(metric[j]) * demo.positions.col(j).cwiseAbs().maxCoeff());
  }
  if (!(arc.length > 1e-12 * std::max(1.0, extent))) {
    std::ostringstream message;
    message << where(demo) << ": the path length is zero (L = " << arc.length
            << "): the demonstration does not move";
    throw Error(message.str());
  }
  arc.min_arc_step = options.min_arc_step.value_or(1e-3 * arc.length);
  if (!(arc.min_arc_step <= 0.25 * arc.length)) {
    std::ostringstream message;
    message << where(demo) << ": min_arc_step " << arc.min_arc_step
            << " is larger than a quarter of the path length " << arc.length;
    throw Error(message.str());
  }
  arc.phase = (-options.gains.alpha_x / arc.length * arc.arc_length).array().exp();  // Eq. (23)
}

// Eq. (18): derivatives in s over steps of at least delta, so that slow and paused parts of
// the demonstration do not divide by ~0. Central (second order) where both neighbours exist,
// one-sided at the ends.
void arc_derivatives(const Demonstration& demo, ArcLengthSamples& arc) {
  const int k_count = demo.samples();
  const int dofs = demo.dofs();
  const Eigen::VectorXd& s = arc.arc_length;
  const double delta = arc.min_arc_step;
  std::vector<int> forward(k_count, -1);
  std::vector<int> backward(k_count, -1);
  for (int k = 0, f = 0; k < k_count; ++k) {
    f = std::max(f, k);
    while (f < k_count && s[f] - s[k] < delta) ++f;
    forward[k] = f < k_count ? f : -1;
  }
  for (int k = k_count - 1, b = k_count - 1; k >= 0; --k) {
    b = std::min(b, k);
    while (b >= 0 && s[k] - s[b] < delta) --b;
    backward[k] = b;
  }
  arc.first.resize(k_count, dofs);
  arc.second.resize(k_count, dofs);
  std::vector<Stencil> stencils(static_cast<std::size_t>(k_count));
  std::vector<Quadratic> weights(static_cast<std::size_t>(k_count));
  for (int k = 0; k < k_count; ++k) {
    Stencil stencil{};
    if (backward[k] >= 0 && forward[k] >= 0) {
      stencil = {{backward[k], k, forward[k]}};
    } else if (forward[k] >= 0 && forward[forward[k]] >= 0) {
      stencil = {{k, forward[k], forward[forward[k]]}};
    } else if (backward[k] >= 0 && backward[backward[k]] >= 0) {
      stencil = {{backward[backward[k]], backward[k], k}};
    } else {
      std::ostringstream message;
      message << where(demo) << ": sample " << k << ": no neighbours " << delta
              << " apart in arc length (min_arc_step too large for L = " << arc.length << ")";
      throw Error(message.str());
    }
    stencils[static_cast<std::size_t>(k)] = stencil;
    weights[static_cast<std::size_t>(k)] =
        quadratic(s[stencil.index[0]], s[stencil.index[1]], s[stencil.index[2]], s[k]);
  }
  // Column by column: the matrices are column-major.
  for (int j = 0; j < dofs; ++j) {
    const double* y = demo.positions.col(j).data();
    double* first = arc.first.col(j).data();
    double* second = arc.second.col(j).data();
    for (int k = 0; k < k_count; ++k) {
      const int* i = stencils[static_cast<std::size_t>(k)].index;
      const Quadratic& q = weights[static_cast<std::size_t>(k)];
      first[k] = q.first[0] * y[i[0]] + q.first[1] * y[i[1]] + q.first[2] * y[i[2]];
      second[k] = q.second[0] * y[i[0]] + q.second[1] * y[i[1]] + q.second[2] * y[i[2]];
    }
  }
}

}  // namespace

ArcLengthSamples arc_length_of(const Demonstration& demo, const FitOptions& options) {
  const Eigen::VectorXd metric = metric_of(demo, options);
  ArcLengthSamples arc;
  measure_arc_length(demo, metric, options, arc);
  arc_derivatives(demo, arc);
  return arc;
}
}  // namespace detail

Primitive fit(const Demonstration& input, const FitOptions& options) {
  FitOptions resolved;
  const Demonstration demo = prepared(input, options, resolved);
  if (options.kind == Kind::kAlDmp) return fit_al_dmp(demo, resolved);
  return fit_dmp(demo, resolved);
}

}  // namespace aldmp
