#pragma once
// A recorded demonstration G = {y_k, t_k} (Eq. 13), and reading one from CSV.
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace aldmp {

struct Demonstration {
  Eigen::VectorXd time;            // K time stamps [s], strictly increasing (any spacing)
  Eigen::MatrixXd positions;       // K x d
  std::vector<std::string> names;  // d column names (may be empty)
  std::string source;              // where it came from, for messages (file name or "")

  int samples() const { return static_cast<int>(time.size()); }
  int dofs() const { return static_cast<int>(positions.cols()); }
};

// Throws aldmp::Error (naming the source, the sample and the column) unless: at least
// min_samples samples, as many rows of positions as time stamps, every value finite, and time
// strictly increasing.
void validate(const Demonstration& demo, int min_samples = 3);

// The plausibility bounds of plausibility.hpp that a demonstration must meet to be fitted, so
// that the fit writes only what loading accepts: at most kMaxDofs degrees of freedom, every
// position within +-kMaxPositionMagnitude, a duration (last minus first time stamp) within
// [kMinDuration, kMaxDuration]. Throws aldmp::Error naming the source, the sample and the degree
// of freedom, the value and the bound. fit() runs it first; read_csv() runs it with the file's
// line and column numbers (the DOF count before it reads a row).
void check_bounds(const Demonstration& demo);

struct CsvOptions {
  int time_column = 0;               // 0-based column of the time stamps
  double time_scale = 1.0;           // multiplies the time column (e.g. 1e-3 for milliseconds)
  std::vector<std::string> columns;  // degrees of freedom to take, by header name; empty = all
};

// Reads a CSV file with a header row. Lines starting with '#' and blank lines are skipped.
// Throws aldmp::Error with file, line and column for: a missing file, no header, an unknown
// column, a non-numeric cell, a ragged row, NaN/Inf, non-increasing time, too few rows, and
// what check_bounds() refuses.
Demonstration read_csv(const std::string& path, const CsvOptions& options = {});

// Local-linear Gaussian smoothing of the positions in time (sigma in seconds, window +-3 sigma).
// Unlike a moving average it keeps linear trends and the end points unbiased.
Demonstration smooth(const Demonstration& demo, double sigma);

// The white-noise level of a recording, per DOF (same units as the positions): the robust scale
// (1.4826 MAD, the standard deviation of a Gaussian) of the third divided differences over four
// consecutive samples, scaled to unit gain for white noise; on a uniform grid that is
// (y[k] - 3 y[k-1] + 3 y[k-2] - y[k-3]) / sqrt(20). They annihilate quadratics: a smooth motion
// sampled densely contributes only ~dt^3 times its third derivative, far below sensor noise,
// and the median ignores the few differences at corners. Throws like validate(); 0 below 4
// samples.
Eigen::VectorXd estimate_noise(const Demonstration& demo);

// How a demonstration is prepared for differentiation (docs/design.md, "Noise").
struct PreprocessOptions {
  // sigma [s] of the smoothing (smooth()); unset = automatic, 0 = off.
  std::optional<double> smoothing;
  // delta of Eq. (18) [path units]; unset = automatic (the fit's 1e-3 L, raised to
  // kArcStepNoiseFactor times the noise left after smoothing when noise was found).
  std::optional<double> min_arc_step;
  // Per-DOF weights of the arc-length norm; empty = all ones.
  Eigen::VectorXd metric;
  // Keep the leading rest (flattened: no arc length) as the demonstration's own start delay;
  // by default it is trimmed like the trailing rest.
  bool keep_start_delay = false;
};

struct Preprocessed {
  Demonstration demo;                  // the demonstration as the fit differentiates it
  double smoothing = 0.0;              // sigma used [s] (0: none)
  bool automatic = false;              // sigma was chosen by preprocess()
  std::optional<double> min_arc_step;  // delta to use (unset: the fit's default, 1e-3 L)
  Eigen::VectorXd noise;               // estimate_noise() of the input, per DOF
  double noise_norm = 0.0;             // the same in the metric norm (sqrt(sum m_j sigma_j^2))
  double residual_noise = 0.0;         // noise left after the smoothing, metric norm
  double length = 0.0;                 // polyline length of `demo` in the metric
  // Estimated relative excess of `length` due to noise (0.02: the path is 2 % too long): the
  // length over that of the input smoothed in time at twice the larger of the chosen and the
  // automatic sigma, minus 1; 0 when no noise was found.
  double path_inflation = 0.0;
  std::vector<std::string> warnings;  // noise that still inflates the path
  // The noise at rest and in motion (docs/design.md, "Rests and pauses"), per DOF and in the
  // metric norm; both equal `noise` when no rest was found. The smoothing and delta use the
  // noise in motion, the rest detection the noise at rest.
  Eigen::VectorXd noise_at_rest;
  Eigen::VectorXd noise_in_motion;
  double noise_at_rest_norm = 0.0;
  double noise_in_motion_norm = 0.0;
  // Rests at the ends that were trimmed [s] (0: none found, or kept as the start delay), and
  // the input's sample that `demo` starts with.
  double leading_rest = 0.0;
  double trailing_rest = 0.0;
  int first_sample = 0;
  int pauses = 0;  // rests found mid-path (held, with no arc length)
};

// Estimates the noise and smooths in two passes (docs/design.md, "Noise"): in time, the
// local-linear smooth() with an explicit sigma or the automatic one, the sigma that minimizes
// Mallows' C_p (the unbiased estimate of the mean squared error of the smoothed positions,
// given the estimated noise; over the moving samples, with the noise in motion); then, when noise
// was found and sigma > 0, a Gaussian mean over the arc length of width kArcLengthBandwidthFactor
// times the residual noise (times the ratio of the noise at rest to the noise in motion, when above
// 1), which removes the noise left where the motion is slow. With sigma > 0 it also finds the rests
// (docs/design.md, "Rests and pauses"): pauses mid-path are held (no arc length), the rests at the
// ends trimmed (the leading one kept, held, with keep_start_delay), the trailing one after a 0.1 s
// C2 stop. Nothing is changed when the noise is below kNoiseFloor of the path length (clean data
// pass unchanged) or sigma is 0. Throws aldmp::Error like validate() and for a negative or
// non-finite sigma or delta, or a path length that overflows.
Preprocessed preprocess(const Demonstration& demo, const PreprocessOptions& options = {});

// Below this noise (relative to the path length) a recording counts as clean.
inline constexpr double kNoiseFloor = 1e-5;
// Width of the arc-length pass in residual noise (measured: 5 of {2, 5, 10, 15, 20}).
inline constexpr double kArcLengthBandwidthFactor = 5.0;
// Automatic delta = this times the residual noise (when noise was found).
inline constexpr double kArcStepNoiseFactor = 4.0;
// Rests: the smoothing of the speed they are found with [s], their speed (a fraction of the
// 99th-percentile speed) and their shortest duration [s].
inline constexpr double kRestSmoothing = 0.05;
inline constexpr double kRestSpeedFraction = 0.01;
inline constexpr double kMinRestDuration = 0.1;
// Warn when the estimated path inflation exceeds this.
inline constexpr double kInflationWarning = 0.02;

// The units rule (docs/design.md, "Units"): DOF ranges that differ by this factor or more (half
// of degrees / radians, 57.3: a degree joint that moved half as far as a radian one still shows)
// ...
inline constexpr double kUnitsRangeRatio = 30.0;
// ... are one unit when the narrow DOF's residual from a plane through the others is within
// this fraction of its standard deviation (the plane explains 99 % of its variance) or 3 times
// its noise (a planar or tilted motion, jitter and drift on it) ...
inline constexpr double kUnitsPlaneFraction = 0.1;
// ... or, when both DOFs' noise is measurable (kNoiseFloor of their ranges), their noise
// agrees within this factor: the geometric mean of 1 (one sensor, one unit) and 57.3 (degrees
// beside radians, the smallest common unit factor; mm beside m is 1000).
inline constexpr double kUnitsNoiseRatio = 7.57;

// Units warnings for a demonstration read from a file, each naming the option that fixes it:
// time stamps that look like milliseconds or microseconds (--time-scale), DOF ranges that
// differ by kUnitsRangeRatio or more where one unit does not explain it (the rule above),
// without a metric (--metric).
std::vector<std::string> units_warnings(const Demonstration& demo, bool metric_given);

}  // namespace aldmp
