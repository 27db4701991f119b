#pragma once
// Fitting primitives to a demonstration: the AL-DMP estimation of Section III (Eqs. 14-27) and
// the standard DMP fit, for comparison.
#include <optional>
#include <string>

#include <Eigen/Core>

#include "aldmp/demonstration.hpp"
#include "aldmp/primitive.hpp"

namespace aldmp {

// Automatic timing basis (FitOptions::timing_basis_count = 0): the RMS arc-length error of the
// fitted s(t) that ends the search, as a fraction of L, and the largest count it tries.
inline constexpr double kTimingTolerance = 1.5e-5;
// ... and the largest difference [s] between the fitted and the demonstrated time at which s
// reaches (1 - 1e-3) L (the arrival within 1e-3 L of the goal; slow ends of long motions).
inline constexpr double kArrivalTolerance = 1e-3;
inline constexpr int kMaxAutoTimingBasis = 240;
inline constexpr int kDefaultTimingBasis = 30;  // where the automatic search starts (at least N)

struct FitOptions {
  Kind kind = Kind::kAlDmp;
  int basis_count = 30;  // N
  Gains gains;
  // The default by measurement over issue 25's goal grid (docs/design.md, "Spatial scaling").
  ForcingScaling scaling = ForcingScaling::kSimilarity;
  // delta of Eq. (18), the smallest arc-length step of a numerical derivative, in path units.
  // Unset: 1e-3 L (well above the round-off of clean data), raised to a few times the noise
  // left after smoothing for a noisy recording (preprocess() in demonstration.hpp).
  std::optional<double> min_arc_step;
  // sigma [s] of the smoothing of the demonstration before differentiation: unset = automatic
  // (from the estimated noise; clean data are not smoothed), 0 = off.
  std::optional<double> smoothing;
  // AL-DMP timing (see Timing in primitive.hpp); the shape weights do not depend on it.
  // Time-phase (the default) reproduces the demonstration's timing, starts, stops and dwells;
  // arc-phase is the paper's Eq. (25) (docs/design.md, "Timing").
  Timing timing = Timing::kTimePhase;
  // time-phase only: the number N_t of basis functions of the speed profile (2..kMaxBasisCount),
  // or 0 = automatic: the smallest of M, 1.5 M, 2.25 M, ... with M = max(N, kDefaultTimingBasis),
  // at most kMaxAutoTimingBasis and a quarter of the samples, whose fitted arc length s(t) is
  // within kTimingTolerance L of the demonstration's (RMS, and 4x that at worst) and reaches
  // (1 - 1e-3) L within kArrivalTolerance of the demonstration's time; the search
  // ends early where two steps in a row gain < 10 % each (noise). A dwell, a fast stop or a short
  // segment needs more functions than the path's shape; a smooth rest-to-rest motion keeps
  // N_t = M. The tick's cost does not depend on N_t.
  int timing_basis_count = 0;
  // arc-phase only: the Stepper's StepperOptions::start_ramp_time [s] that the timing fit
  // accounts for (the motion's clock lags the ramp's integral of 1 - k, half of it).
  double start_ramp_time = 0.01;
  // Per-DOF weights of the arc-length norm (Eq. 6); empty = all ones.
  Eigen::VectorXd metric;
  // Keep a recording's leading rest as its own start delay (PreprocessOptions); by default the
  // rests at both ends are trimmed.
  bool keep_start_delay = false;
  std::string name;
};

// Arc-length parametrization of a demonstration (Eqs. 14-18, 23), exposed for tests and plots.
struct ArcLengthSamples {
  Eigen::VectorXd speed;       // ||ydot_k|| in the metric (Eq. 17, central differences)
  Eigen::VectorXd arc_length;  // s_k, trapezoidal rule on the real time stamps (Eq. 14)
  Eigen::VectorXd phase;       // x_k = exp(-alpha_x s_k / L) (Eq. 23)
  Eigen::MatrixXd first;       // K x d, y'_k (Eq. 18)
  Eigen::MatrixXd second;      // K x d, y''_k (Eq. 18)
  double length = 0.0;         // L (Eq. 16)
  double min_arc_step = 0.0;   // the delta used
};

// Throws aldmp::Error for bad input (see validate()) and for a zero path length.
ArcLengthSamples arc_length_samples(const Demonstration& demo, const FitOptions& options);

// Fits the primitive of options.kind. Throws aldmp::Error naming the problem and where.
Primitive fit(const Demonstration& demo, const FitOptions& options = {});

}  // namespace aldmp
