#pragma once
// A fitted movement primitive: a standard DMP (Eqs. 1-5) or an AL-DMP (Eqs. 9-12, 25, 27).
// An immutable value, validated when it is made; the contract between fitting and execution.
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

#include <Eigen/Core>

#include "aldmp/basis.hpp"

namespace aldmp {

enum class Kind : std::uint8_t { kAlDmp, kDmp };

// How the forcing term follows the start and goal.
//   kFixed:      F(x) = sum w phi(x); independent of g - y0, so it never explodes when a
//                motion returns near its start. New goals move the attractor only.
//   kGoalOffset: F(x) = sum w phi(x) * (g - y0) per degree of freedom, the paper's Eq. (3):
//                the shape scales with a new start or goal; ill-posed where g ~ y0.
//   kSimilarity: F(x) = S sum w phi(x), S = s R: the whole shape turned by the minimal rotation
//                that takes the demonstrated start-to-goal direction to the new one and scaled
//                by the ratio of the offset norms (spatial_scaling.hpp); fitted as kFixed, so
//                it never refuses a small per-DOF offset; a closed loop falls back to kFixed.
enum class ForcingScaling : std::uint8_t { kFixed, kGoalOffset, kSimilarity };

// What the AL-DMP's arc-length speed is a function of (docs/design.md, "Timing").
//   kTimePhase: a timing phase x_t = exp(-alpha_x u_t), u_t = (int k dt) / T, with the speed
//               sdot = k v_ref clamp(sum v^s phi(x_t)) over the same basis layout; fitted
//               linearly to the demonstration's s(t). It reproduces the demonstration's timing,
//               its starts and stops at rest and its dwells. The default (format 2).
//   kArcPhase:  the paper's Eq. (25), sdot(x) over the arc-length phase, executed through a
//               floor and a terminal envelope and a start ramp of the speed scale; what every
//               format-1 file was fitted for.
enum class Timing : std::uint8_t { kTimePhase, kArcPhase };

std::string_view to_string(Kind kind);
std::string_view to_string(ForcingScaling scaling);
std::string_view to_string(Timing timing);
std::optional<Kind> parse_kind(std::string_view text);
std::optional<ForcingScaling> parse_scaling(std::string_view text);
std::optional<Timing> parse_timing(std::string_view text);

// Time-phase timing: the executed speed is clamp(fitted) with a C2 clamp that is 0 for
// fitted <= 0, the identity from `knee` on, and knee P(fitted / knee) between, P(t) = 6 t^3 -
// 8 t^4 + 3 t^5 (monotone; value, slope and curvature match at both ends): a fitted speed that
// dips below zero in a dwell or at the end holds the motion still, and acceleration and jerk
// stay continuous. knee = kSpeedClampFraction v_ref. *slope = d/d fitted.
// Where the fitted speed of a rest-to-rest motion crosses zero with a slope fdot (the linear fit
// does not know the clamp), the clamp decelerates over knee / fdot: with the earlier C1 cubic and
// a knee of 1e-3 v_ref the acceleration fell from 4 % of its peak to 0 within 4 ms (a jerk of 7
// times the motion's peak) and kinked at zero; 3e-3 v_ref and the C2 polynomial smooth that and
// change the timing by under 1e-5 L (docs/design.md, "Timing").
inline constexpr double kSpeedClampFraction = 3e-3;
double speed_clamp(double fitted, double knee, double* slope) noexcept;

// Time-phase timing uses the path's basis centers with widths scaled by this: neighbouring
// functions overlap more (Psi = exp(-0.5) at the next center instead of exp(-2)), so the
// normalized basis represents a smooth speed without the basis-scale ripple (~2 % of the speed,
// ~20 % of the acceleration with the path's widths) that the speed is executed with directly.
inline constexpr double kTimingWidthScale = 0.25;
// The time-phase basis of `count` functions: the path's centers with the widths scaled as above
// when count equals the path's basis count (the same layout), else the paper's layout of
// `count` functions over alpha_x with the widths scaled. The fit picks count (the timing basis
// count, FitOptions::timing_basis_count) for the speed profile's detail; a fast stop or a short
// segment between dwells needs more functions than the path's shape.
Basis timing_basis_of(const Basis& path_basis, int count, double alpha_x);

// Floor of the executed arc-length speed of an AL-DMP, as a fraction of the mean speed L / T:
// sdot_executed(x) = smooth_max(sdot(x), kSpeedFloorFraction * L / T). A demonstration that
// starts and ends at rest has sdot = 0 there, and Eq. (37) would never leave x = 1 nor reach
// the end of the path. Part of the model: the speed profile is fitted through the same floor.
inline constexpr double kSpeedFloorFraction = 3e-4;

// Smooth maximum of a and a positive floor b: >= b, smooth, ~a for a >> b; *slope = d/da.
double speed_floor_max(double a, double b, double* slope) noexcept;

// Terminal envelope of the executed AL-DMP speed over the last stretch w of the path:
// E(u) = (u (2 - u))^(2/3) with u = (L - s) / w in [0, 1], E = 1 before it. The motion then
// arrives at the end of the path at rest, like a minimum-jerk motion (L - s ~ (t_end - t)^3),
// even where the speed basis is too coarse to follow the demonstration's last deceleration;
// without it the motion reached s = L still moving and overshot g. C1 at u = 1.
// Returns E and, if slope is given, dE/du (0 at u <= 0 where it is unbounded but multiplied
// by a vanishing speed).
double terminal_envelope(double u, double* slope) noexcept;
// w / L for a basis of N functions: two basis spacings in arc length, at most L / 2.
double terminal_envelope_width(int basis_count) noexcept;

// The executed arc-length speed of an AL-DMP: smooth_max(sdot(x) E(s), floor), with
// sdot(x) = v_ref (1 + sum v^s phi(x)) from `fitted`, s = s(x) from Eq. (12). The derivative
// d/dx of the result goes to *slope_x when fitted_slope_x (d sdot / dx) is given.
struct ExecutedSpeed {
  double speed;
  double slope_x;
};
ExecutedSpeed executed_speed(double fitted, double fitted_slope_x, double x, double alpha_x,
                             double length, double envelope_width, double floor) noexcept;

// Gains of the transformation system and of the phase. Defaults are those of Ude, Gams, Asfour
// and Morimoto (T-RO 2010), the statistical-generalization work this paper builds on:
// alpha_z = 4 beta_z makes Eqs. (1)-(2) critically damped; alpha_x = 2 lets the phase end at
// exp(-2) = 0.135 on the path, so the forcing term is still well resolved at the goal.
struct Gains {
  double alpha_z = 48.0;
  double beta_z = 12.0;
  double alpha_x = 2.0;
  bool operator==(const Gains& o) const {
    return alpha_z == o.alpha_z && beta_z == o.beta_z && alpha_x == o.alpha_x;
  }
};

// The fields of a primitive. Sizes: d = dofs, N = basis count.
struct PrimitiveData {
  std::string name;
  Kind kind = Kind::kAlDmp;
  Gains gains;
  ForcingScaling scaling = ForcingScaling::kFixed;
  Eigen::VectorXd centers;  // N, basis centers c_i
  Eigen::VectorXd widths;   // N, basis widths h_i
  Eigen::VectorXd start;    // d, y0 of the demonstration
  Eigen::VectorXd goal;     // d, g of the demonstration
  double duration = 0.0;    // T [s]; tau of the standard DMP
  Eigen::MatrixXd weights;  // d x N, shape weights w (Eqs. 3, 24)
  // AL-DMP only (empty / zero for a standard DMP):
  double length = 0.0;            // L, Eq. (8), in the metric below
  Eigen::VectorXd metric;         // d, positive weights m of ||dy||^2 = sum m_j dy_j^2 (Eq. 6)
  Eigen::VectorXd start_tangent;  // d, y'(s = 0): the initial z is L y'(0) (Eq. 32)
  // What the speed profile is a function of (see Timing).
  Timing timing = Timing::kTimePhase;
  // Speed profile with a reference speed v_ref (L / T when fitted, so the weights are unitless):
  //   time-phase: sdot(x_t) = v_ref clamp(sum v^s phi(x_t)), x_t the timing phase;
  //   arc-phase:  sdot(x) = v_ref (1 + sum v^s phi(x)), Eq. (25); beyond the path sdot tends
  //               to the mean demonstrated speed; v_ref = 1 is the paper's Eq. (25) exactly.
  double speed_reference = 0.0;
  Eigen::VectorXd speed_weights;  // N (arc-phase); the timing basis count N_t (time-phase)
  // Arc-length acceleration, Eq. (27): sddot = a_ref * sum v^a phi, a_ref = v_ref / T, over
  // the timing phase (time-phase) or the arc-length phase (arc-phase).
  double accel_reference = 0.0;
  Eigen::VectorXd accel_weights;  // as many as speed_weights

  bool operator==(const PrimitiveData& o) const;
};

class Primitive {
 public:
  // Validates every field (sizes, finiteness, signs); throws aldmp::Error naming the field.
  explicit Primitive(PrimitiveData data);

  const PrimitiveData& data() const { return data_; }
  const Basis& basis() const { return basis_; }
  // The basis of the time-phase speed profile (timing_basis_of(basis(), N_t, alpha_x), N_t the
  // number of speed weights); the path's basis for arc-phase timing.
  const Basis& timing_basis() const { return timing_basis_; }
  int timing_basis_count() const { return timing_basis_.size(); }
  const std::string& name() const { return data_.name; }
  Kind kind() const { return data_.kind; }
  int dofs() const { return static_cast<int>(data_.start.size()); }
  int basis_count() const { return basis_.size(); }
  const Gains& gains() const { return data_.gains; }
  double duration() const { return data_.duration; }
  double length() const { return data_.length; }
  // Phase at the end of the demonstrated path: exp(-alpha_x) (Eq. 12 at s = L).
  double end_phase() const;

  Timing timing() const { return data_.timing; }

  // Evaluations for analysis and plots (not for the tick; allocate nothing but are not noexcept).
  // The speeds take the phase the profile is a function of: the timing phase x_t for
  // time-phase timing, the arc-length phase x for arc-phase timing (at speed scale 1).
  Eigen::VectorXd forcing_weights_at(double x) const;  // sum w phi(x) per DOF, unscaled
  double speed_at(double x) const;                     // fitted, without clamp or floor
  double executed_speed_at(double x) const;            // as executed (clamp; floor, envelope)
  double acceleration_at(double x) const;              // Eq. (27)

  bool operator==(const Primitive& other) const { return data_ == other.data_; }
  bool operator!=(const Primitive& other) const { return !(*this == other); }

 private:
  PrimitiveData data_;
  Basis basis_;
  Basis timing_basis_;
};

}  // namespace aldmp
