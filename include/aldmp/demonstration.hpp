#pragma once
// A recorded demonstration G = {y_k, t_k} (Eq. 13), and reading one from CSV.
#include <string>
#include <vector>

#include <Eigen/Core>

namespace aldmp {

struct Demonstration {
  Eigen::VectorXd time;        // K time stamps [s], strictly increasing (any spacing)
  Eigen::MatrixXd positions;   // K x d
  std::vector<std::string> names;  // d column names (may be empty)
  std::string source;          // where it came from, for messages (file name or "")

  int samples() const { return static_cast<int>(time.size()); }
  int dofs() const { return static_cast<int>(positions.cols()); }
};

// Throws aldmp::Error (naming the source, the sample and the column) unless: at least
// min_samples samples, as many rows of positions as time stamps, every value finite, and time
// strictly increasing.
void validate(const Demonstration& demo, int min_samples = 3);

struct CsvOptions {
  int time_column = 0;              // 0-based column of the time stamps
  double time_scale = 1.0;          // multiplies the time column (e.g. 1e-3 for milliseconds)
  std::vector<std::string> columns; // degrees of freedom to take, by header name; empty = all
};

// Reads a CSV file with a header row. Lines starting with '#' and blank lines are skipped.
// Throws aldmp::Error with file, line and column for: a missing file, no header, an unknown
// column, a non-numeric cell, a ragged row, NaN/Inf, non-increasing time, too few rows.
Demonstration read_csv(const std::string& path, const CsvOptions& options = {});

// Local-linear Gaussian smoothing of the positions in time (sigma in seconds, window +-3 sigma).
// Unlike a moving average it keeps linear trends and the end points unbiased.
Demonstration smooth(const Demonstration& demo, double sigma);

}  // namespace aldmp
