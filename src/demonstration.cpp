#include "aldmp/demonstration.hpp"

#include <algorithm>
#include <array>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <limits>
#include <sstream>
#include <string_view>

#include <Eigen/QR>

#include "aldmp/error.hpp"
#include "aldmp/plausibility.hpp"

namespace aldmp {
namespace {

std::string where(const Demonstration& demo) {
  return demo.source.empty() ? std::string("demonstration") : demo.source;
}

std::string trim(const std::string& text) {
  const auto first = text.find_first_not_of(" \t\r");
  if (first == std::string::npos) return {};
  const auto last = text.find_last_not_of(" \t\r");
  return text.substr(first, last - first + 1);
}

// The shortest text that reads back as the same double (0.1, not 0.10000000000000001).
std::string shortest(double value) {
  char buffer[32];
  const auto result = std::to_chars(buffer, buffer + sizeof buffer, value);
  return std::string(buffer, result.ptr);
}

std::vector<std::string> split(const std::string& line) {
  std::vector<std::string> cells;
  std::size_t begin = 0;
  while (true) {
    const std::size_t comma = line.find(',', begin);
    cells.push_back(
        trim(line.substr(begin, comma == std::string::npos ? std::string::npos : comma - begin)));
    if (comma == std::string::npos) break;
    begin = comma + 1;
  }
  return cells;
}

// The cells of a data row as views into `line` (no copies), trimmed of blanks.
void split_views(std::string_view line, std::vector<std::string_view>& cells) {
  cells.clear();
  std::size_t begin = 0;
  while (true) {
    const std::size_t comma = line.find(',', begin);
    std::string_view cell = line.substr(
        begin, comma == std::string_view::npos ? std::string_view::npos : comma - begin);
    while (!cell.empty() && (cell.front() == ' ' || cell.front() == '\t')) cell.remove_prefix(1);
    while (!cell.empty() && (cell.back() == ' ' || cell.back() == '\t' || cell.back() == '\r'))
      cell.remove_suffix(1);
    cells.push_back(cell);
    if (comma == std::string_view::npos) break;
    begin = comma + 1;
  }
}

}  // namespace

void validate(const Demonstration& demo, int min_samples) {
  const int samples = demo.samples();
  if (demo.positions.rows() != samples) {
    throw Error(where(demo) + ": " + std::to_string(samples) + " time stamps but " +
                std::to_string(demo.positions.rows()) + " rows of positions");
  }
  if (demo.dofs() < 1) throw Error(where(demo) + ": no degree of freedom (no position column)");
  if (samples < min_samples) {
    throw Error(where(demo) + ": " + std::to_string(samples) + " samples, at least " +
                std::to_string(min_samples) + " are needed");
  }
  for (int k = 0; k < samples; ++k) {
    if (!std::isfinite(demo.time[k])) {
      throw Error(where(demo) + ": sample " + std::to_string(k) + ": time is not finite");
    }
    for (int j = 0; j < demo.dofs(); ++j) {
      if (!std::isfinite(demo.positions(k, j))) {
        std::ostringstream message;
        message << where(demo) << ": sample " << k << ", degree of freedom " << j
                << (static_cast<int>(demo.names.size()) > j ? " (" + demo.names[j] + ")" : "")
                << ": value " << demo.positions(k, j) << " is not finite";
        throw Error(message.str());
      }
    }
    if (k > 0 && !(demo.time[k] > demo.time[k - 1])) {
      throw Error(where(demo) + ": sample " + std::to_string(k) + ": time " +
                  shortest(demo.time[k]) + " does not increase (previous " +
                  shortest(demo.time[k - 1]) + ")");
    }
  }
  // Time stamps spanning more than this are no unit of time (the preprocessing squares time
  // differences; a stamp of 1.7e174 made its estimates infinite, found by the fuzz target).
  constexpr double kMaxSpan = 1e12;
  const double span = samples >= 2 ? demo.time[samples - 1] - demo.time[0] : 0.0;
  if (!(span <= kMaxSpan)) {
    throw Error(where(demo) + ": the time stamps span " + shortest(span) +
                " s (more than 1e12): they are not seconds; --time-scale converts them");
  }
}

namespace {

// Where sample k (and DOF j, or the time stamps for j < 0) is: the file's line and column when
// read_csv() knows them, else the sample and the degree of freedom.
struct Locator {
  const Demonstration& demo;
  const std::vector<int>* lines = nullptr;    // per sample
  const std::vector<int>* columns = nullptr;  // 0-based, per DOF
  int time_column = 0;
  std::string time_name;

  std::string name(int j) const {
    return j < static_cast<int>(demo.names.size()) ? demo.names[static_cast<std::size_t>(j)]
                                                   : std::string();
  }
  std::string at(int k, int j) const {
    if (lines == nullptr) {
      std::string text = where(demo) + ": sample " + std::to_string(k);
      if (j >= 0) {
        text += ", degree of freedom " + std::to_string(j);
        if (!name(j).empty()) text += " (" + name(j) + ")";
      }
      return text;
    }
    const int column = j >= 0 ? (*columns)[static_cast<std::size_t>(j)] : time_column;
    return where(demo) + ":" + std::to_string((*lines)[static_cast<std::size_t>(k)]) + ": column " +
           std::to_string(column + 1) + " (" + (j >= 0 ? name(j) : time_name) + ")";
  }
};

std::string dof_count_error(const std::string& at, int dofs) {
  return at + ": " + std::to_string(dofs) + " degrees of freedom (position columns), at most " +
         std::to_string(kMaxDofs) +
         " (the bound of a primitive's dofs, plausibility.hpp); pick columns with --columns";
}

std::string bound_text(double value) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.6g", value);
  return buffer;
}

// The time scale that takes the span into the bounds with a mean step of a sampling rate of
// 1 Hz to 10 kHz, as a hint ("" when none does).
std::string time_scale_hint(double span, int samples) {
  const double step = span / std::max(1, samples - 1);
  for (const auto& [scale, unit] :
       {std::pair{1e-3, "milliseconds"}, std::pair{1e-6, "microseconds"},
        std::pair{1e-9, "nanoseconds"}}) {
    if (span * scale <= kMaxDuration && step * scale >= 1e-4 && step * scale <= 1.0) {
      return std::string("; if they are ") + unit + ", give --time-scale " + bound_text(scale);
    }
  }
  return "";
}

void check_bounds_at(const Locator& locate) {
  const Demonstration& demo = locate.demo;
  if (demo.dofs() > kMaxDofs) throw Error(dof_count_error(where(demo), demo.dofs()));
  for (int k = 0; k < demo.samples(); ++k) {
    for (int j = 0; j < demo.dofs(); ++j) {
      const double value = demo.positions(k, j);
      if (!(std::abs(value) <= kMaxPositionMagnitude)) {
        throw Error(locate.at(k, j) + ": " + shortest(value) + " is beyond +-" +
                    bound_text(kMaxPositionMagnitude) +
                    ", the bound of a primitive's positions (start, goal and setpoints, m or rad)");
      }
    }
  }
  const int last = demo.samples() - 1;
  const double span = last >= 1 ? demo.time[last] - demo.time[0] : 0.0;
  if (last >= 1 && !(span >= kMinDuration && span <= kMaxDuration)) {
    throw Error(locate.at(last, -1) + ": the time stamps span " + shortest(span) + " s (from " +
                shortest(demo.time[0]) + " to " + shortest(demo.time[last]) + "), outside [" +
                bound_text(kMinDuration) + ", " + bound_text(kMaxDuration) +
                "] s, the bound of a primitive's duration" + time_scale_hint(span, demo.samples()));
  }
}

// The header row: the first line that is neither blank nor a comment, column names that are
// not numbers, each name once. `line_number` ends at its line.
std::vector<std::string> read_header(std::istream& file, const std::string& path,
                                     int& line_number) {
  std::string line;
  std::vector<std::string> header;
  while (std::getline(file, line)) {
    ++line_number;
    const std::string content = trim(line);
    if (content.empty() || content[0] == '#') continue;
    header = split(content);
    break;
  }
  if (header.empty()) throw Error(path + ": no header row (the file has no data)");
  for (const auto& name : header) {
    char* end = nullptr;
    const std::string text = name;
    std::strtod(text.c_str(), &end);
    if (!text.empty() && end == text.c_str() + text.size()) {
      throw Error(path + ":" + std::to_string(line_number) +
                  ": the first row must be a header of column names, found the number '" + name +
                  "'");
    }
  }
  const int columns = static_cast<int>(header.size());
  for (int a = 0; a < columns; ++a) {
    for (int b = a + 1; b < columns; ++b) {
      if (header[a] == header[b]) {
        throw Error(path + ":" + std::to_string(line_number) + ": columns " +
                    std::to_string(a + 1) + " and " + std::to_string(b + 1) + " are both named '" +
                    header[a] + "'");
      }
    }
  }
  return header;
}

// The position columns: options.columns by name, else all but the time column.
std::vector<int> pick_columns(const std::vector<std::string>& header, const CsvOptions& options,
                              const std::string& path, int header_line) {
  const int columns = static_cast<int>(header.size());
  if (options.time_column < 0 || options.time_column >= columns) {
    throw Error(path + ":" + std::to_string(header_line) + ": time column " +
                std::to_string(options.time_column) + " does not exist (" +
                std::to_string(columns) + " columns)");
  }
  std::vector<int> picked;
  if (options.columns.empty()) {
    for (int c = 0; c < columns; ++c) {
      if (c != options.time_column) picked.push_back(c);
    }
  } else {
    for (const auto& wanted : options.columns) {
      int found = -1;
      for (int c = 0; c < columns; ++c) {
        if (header[c] == wanted) found = c;
      }
      if (found < 0) {
        throw Error(path + ":" + std::to_string(header_line) + ": no column named '" + wanted +
                    "' in the header");
      }
      picked.push_back(found);
    }
  }
  if (picked.empty()) throw Error(path + ": no position column beside the time column");
  return picked;
}

// The rows of numbers: the time stamps and the picked columns, row by row.
struct CsvRows {
  std::vector<double> times;
  std::vector<double> values;
  std::vector<int> lines;  // of each row in the file
};

// A data row without its leading blanks and its trailing blanks or carriage return.
std::string_view trim_row(std::string_view content) {
  while (!content.empty() && (content.front() == ' ' || content.front() == '\t'))
    content.remove_prefix(1);
  while (!content.empty() && (content.back() == '\r' || content.back() == ' '))
    content.remove_suffix(1);
  return content;
}

// Cell `c` of a row at `line_number`: a finite number in the range of a double.
double cell_number(std::string_view cell, int c, const std::vector<std::string>& header,
                   const std::string& path, int line_number) {
  double value = 0.0;
  const char* first = cell.data();
  if (!cell.empty() && cell.front() == '+') ++first;  // from_chars takes no '+'
  const auto parsed = std::from_chars(first, cell.data() + cell.size(), value);
  if (cell.empty() || parsed.ec == std::errc::invalid_argument ||
      parsed.ptr != cell.data() + cell.size()) {
    throw Error(path + ":" + std::to_string(line_number) + ": column " + std::to_string(c + 1) +
                " (" + header[c] + "): '" + std::string(cell) + "' is not a number");
  }
  if (parsed.ec == std::errc::result_out_of_range) {
    throw Error(path + ":" + std::to_string(line_number) + ": column " + std::to_string(c + 1) +
                " (" + header[c] + "): '" + std::string(cell) +
                "' is out of the range of a double");
  }
  if (!std::isfinite(value)) {
    throw Error(path + ":" + std::to_string(line_number) + ": column " + std::to_string(c + 1) +
                " (" + header[c] + "): '" + std::string(cell) + "' is not finite");
  }
  return value;
}

CsvRows read_rows(std::istream& file, const std::vector<std::string>& header,
                  const std::vector<int>& picked, const CsvOptions& options,
                  const std::string& path, int line_number) {
  const int columns = static_cast<int>(header.size());
  CsvRows rows;
  std::string line;
  std::vector<std::string_view> cells;
  while (std::getline(file, line)) {
    ++line_number;
    const std::string_view content = trim_row(line);
    if (content.empty() || content[0] == '#') continue;
    split_views(content, cells);
    if (static_cast<int>(cells.size()) != columns) {
      throw Error(path + ":" + std::to_string(line_number) + ": " + std::to_string(cells.size()) +
                  " columns, the header has " + std::to_string(columns));
    }
    const auto number = [&](int c) { return cell_number(cells[c], c, header, path, line_number); };
    const double t = number(options.time_column) * options.time_scale;
    if (!rows.times.empty() && !(t > rows.times.back())) {
      throw Error(path + ":" + std::to_string(line_number) + ": column " +
                  std::to_string(options.time_column + 1) + " (" + header[options.time_column] +
                  "): time " + shortest(t) + " does not increase (line " +
                  std::to_string(rows.lines.back()) + ": " + shortest(rows.times.back()) + ")");
    }
    rows.times.push_back(t);
    rows.lines.push_back(line_number);
    for (int c : picked) rows.values.push_back(number(c));
  }
  return rows;
}

}  // namespace

Demonstration read_csv(const std::string& path, const CsvOptions& options) {
  if (!(options.time_scale > 0.0) || !std::isfinite(options.time_scale)) {
    throw Error(path + ": time scale must be positive and finite, got " +
                shortest(options.time_scale));
  }
  std::ifstream file(path);
  if (!file) throw Error(path + ": cannot open (" + std::string(std::strerror(errno)) + ")");
  int line_number = 0;
  const std::vector<std::string> header = read_header(file, path, line_number);
  const std::vector<int> picked = pick_columns(header, options, path, line_number);
  if (static_cast<int>(picked.size()) > kMaxDofs) {  // before a row is read
    throw Error(
        dof_count_error(path + ":" + std::to_string(line_number), static_cast<int>(picked.size())));
  }
  const CsvRows rows = read_rows(file, header, picked, options, path, line_number);
  Demonstration demo;
  demo.source = path;
  const int samples = static_cast<int>(rows.times.size());
  const int dofs = static_cast<int>(picked.size());
  demo.time = Eigen::Map<const Eigen::VectorXd>(rows.times.data(), samples);
  demo.positions =
      Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(
          rows.values.data(), samples, dofs);
  for (int c : picked) demo.names.push_back(header[c]);
  if (samples < 3) {
    throw Error(path + ": " + std::to_string(samples) +
                " data rows, at least 3 are needed to fit a primitive");
  }
  validate(demo);
  check_bounds_at({demo, &rows.lines, &picked, options.time_column, header[options.time_column]});
  return demo;
}

void check_bounds(const Demonstration& demo) {
  validate(demo, 1);
  check_bounds_at({demo, nullptr, nullptr, 0, ""});
}

namespace {

// The local-linear Gaussian estimate at sample k (weighted linear least squares in
// u = t_i - t_k, its value at u = 0; the weighted mean if !linear) written to `out`. `lo`/`hi` is
// the window of samples within 3 sigma, advanced for increasing k. Returns the weight of sample k
// itself and the sum of the squared weights (the variance gain for white noise).
struct LocalWeights {
  double self = 0.0;
  double squared = 0.0;
};
LocalWeights local_linear(const Eigen::VectorXd& abscissa, const Eigen::MatrixXd& positions, int k,
                          double sigma, int& lo, int& hi,
                          Eigen::Ref<Eigen::RowVectorXd, 0, Eigen::InnerStride<>> out,
                          bool linear_fit = true) {
  const int samples = static_cast<int>(abscissa.size());
  const double t = abscissa[k];
  const double reach = 3.0 * sigma;
  while (abscissa[lo] < t - reach) ++lo;
  hi = std::max(hi, k);
  while (hi + 1 < samples && abscissa[hi + 1] <= t + reach) ++hi;
  // The kernel weights once (exp dominates the cost), in a buffer reused across calls.
  thread_local std::vector<double> kernel;
  kernel.resize(static_cast<std::size_t>(hi - lo + 1));
  double s0 = 0, s1 = 0, s2 = 0;
  for (int i = lo; i <= hi; ++i) {
    const double u = abscissa[i] - t;
    const double w = std::exp(-0.5 * u * u / (sigma * sigma));
    kernel[static_cast<std::size_t>(i - lo)] = w;
    s0 += w;
    s1 += w * u;
    s2 += w * u * u;
  }
  const double det = s0 * s2 - s1 * s1;
  const bool linear = linear_fit && det > 1e-12 * s0 * s2 && hi > lo;
  LocalWeights result;
  out.setZero();
  for (int i = lo; i <= hi; ++i) {
    const double u = abscissa[i] - t;
    const double w = kernel[static_cast<std::size_t>(i - lo)];
    const double l = linear ? w * (s2 - s1 * u) / det : w / s0;
    out += l * positions.row(i);
    result.squared += l * l;
    if (i == k) result.self = l;
  }
  return result;
}

double median_of(std::vector<double> values) {
  if (values.empty()) return 0.0;
  const auto middle = values.begin() + static_cast<std::ptrdiff_t>(values.size() / 2);
  std::nth_element(values.begin(), middle, values.end());
  return *middle;
}

double median_step(const Demonstration& demo) {
  std::vector<double> steps;
  steps.reserve(static_cast<std::size_t>(demo.samples()));
  for (int k = 1; k < demo.samples(); ++k) steps.push_back(demo.time[k] - demo.time[k - 1]);
  return median_of(std::move(steps));
}

// |a - b| in the metric (scale = sqrt(metric)): the plain norm, and stableNorm only where
// that overflows or underflows (positions near the largest double, steps near the smallest).
template <typename Row>
double step_norm(const Row& a, const Row& b, const Eigen::RowVectorXd& scale) {
  const auto step = (a - b).cwiseProduct(scale);
  const double squared = step.squaredNorm();
  if (squared < 1e280 &&
      (squared > 1e-280 || (squared == 0.0 && step.cwiseAbs().maxCoeff() == 0.0))) {
    return std::sqrt(squared);
  }
  return step.stableNorm();
}

// In the metric; no overflow for positions near the largest double.
double polyline_length_in(const Demonstration& demo, const Eigen::VectorXd& metric) {
  const Eigen::RowVectorXd scale = metric.cwiseSqrt().transpose();
  double length = 0.0;
  for (int k = 1; k < demo.samples(); ++k) {
    length += step_norm(demo.positions.row(k), demo.positions.row(k - 1), scale);
  }
  return length;
}

// Mallows' C_p of the smoothing at `sigma`, summed over DOFs in the metric: the unbiased
// estimate of the mean squared error of the smoothed positions, RSS/n - s^2 + 2 s^2 tr(S)/n per
// DOF (s: its noise). Evaluated on every stride-th sample (sums over k, so a subset estimates
// them without bias) to bound the cost on long recordings.
double mallows_cp(const Demonstration& demo, double sigma, const Eigen::VectorXd& noise,
                  const Eigen::VectorXd& metric, int stride, const std::vector<char>& at_rest) {
  int lo = 0;
  int hi = 0;
  Eigen::RowVectorXd fitted(demo.dofs());
  Eigen::VectorXd rss = Eigen::VectorXd::Zero(demo.dofs());
  double trace = 0.0;
  int count = 0;
  for (int k = 0; k < demo.samples(); k += stride) {
    if (!at_rest.empty() && at_rest[static_cast<std::size_t>(k)]) continue;  // flattened later
    const LocalWeights weights = local_linear(demo.time, demo.positions, k, sigma, lo, hi, fitted);
    rss += (demo.positions.row(k) - fitted).array().square().matrix().transpose();
    trace += weights.self;
    ++count;
  }
  double cp = 0.0;
  if (count == 0) return 0.0;
  for (int j = 0; j < demo.dofs(); ++j) {
    const double variance = noise[j] * noise[j];
    cp += metric[j] * (rss[j] / count - variance + 2.0 * variance * trace / count);
  }
  return cp;
}

std::string short_text(double value) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.3g", value);
  return buffer;
}

std::string percent(double value) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.3g %%", 100.0 * value);
  return buffer;
}

}  // namespace

Demonstration smooth(const Demonstration& demo, double sigma) {
  validate(demo);
  if (!(sigma >= 0.0) || !std::isfinite(sigma)) {
    throw Error(where(demo) + ": smoothing sigma must be >= 0 and finite, got " + shortest(sigma));
  }
  if (sigma == 0.0) return demo;
  Demonstration out = demo;
  int lo = 0;
  int hi = 0;
  for (int k = 0; k < demo.samples(); ++k)
    local_linear(demo.time, demo.positions, k, sigma, lo, hi, out.positions.row(k));
  return out;
}

namespace {

// The robust noise of estimate_noise() over the third differences whose four samples all have
// `mask[k] == want` (all of them if `mask` is null); 0 where fewer than kMinNoiseDifferences.
constexpr int kMinNoiseDifferences = 50;

Eigen::VectorXd robust_noise(const Demonstration& demo, const std::vector<char>* mask, char want) {
  const int samples = demo.samples();
  Eigen::VectorXd noise = Eigen::VectorXd::Zero(demo.dofs());
  if (samples < 4) return noise;
  // The third divided difference over four consecutive stamps (any spacing) annihilates
  // quadratics; scaled to unit gain for white noise (sum of squared coefficients 1), it is
  // (1, -3, 3, -1) / sqrt(20) on a uniform grid.
  std::vector<int> used;
  used.reserve(static_cast<std::size_t>(samples - 3));
  for (int k = 3; k < samples; ++k) {
    if (mask == nullptr || ((*mask)[k] == want && (*mask)[k - 1] == want &&
                            (*mask)[k - 2] == want && (*mask)[k - 3] == want)) {
      used.push_back(k);
    }
  }
  if (mask != nullptr && static_cast<int>(used.size()) < kMinNoiseDifferences) return noise;
  std::vector<double> magnitudes(used.size());
  std::vector<std::array<double, 4>> coefficients(used.size());
  for (std::size_t m = 0; m < used.size(); ++m) {
    std::array<double, 4>& c = coefficients[m];
    // c_i = 1 / prod_{m != i} (t_i - t_m) / T, T = t_k - t_{k-3} (each factor within [-1, 1]).
    const double* t = demo.time.data() + (used[m] - 3);
    const double inverse_span = 1.0 / (t[3] - t[0]);
    double gain = 0.0;
    for (int i = 0; i < 4; ++i) {
      double product = 1.0;
      for (int n = 0; n < 4; ++n) {
        if (n != i) product *= (t[i] - t[n]) * inverse_span;
      }
      c[static_cast<std::size_t>(i)] = 1.0 / product;
      gain += c[static_cast<std::size_t>(i)] * c[static_cast<std::size_t>(i)];
    }
    const double unit = 1.0 / std::sqrt(gain);
    for (double& value : c) value *= unit;
  }
  for (int j = 0; j < demo.dofs(); ++j) {
    const auto y = demo.positions.col(j);
    for (std::size_t m = 0; m < used.size(); ++m) {
      const std::array<double, 4>& c = coefficients[m];
      const int k = used[m];
      magnitudes[m] = std::abs(c[0] * y[k - 3] + c[1] * y[k - 2] + c[2] * y[k - 1] + c[3] * y[k]);
    }
    noise[j] = 1.4826 * median_of(magnitudes);
  }
  return noise;
}

}  // namespace

Eigen::VectorXd estimate_noise(const Demonstration& demo) {
  validate(demo, 1);
  return robust_noise(demo, nullptr, 0);
}

namespace {

// A single sample far off its neighbours (a glitch of the recording, e.g. 1e6 in one cell) is
// refused: every fit would reproduce it, and no smoothing removes it. Inside the recording a
// spike is the pattern of second differences d[k-1] ~ -d[k] / 2 ~ d[k+1] (a corner, a turn
// within one sample, has d[k] alone); at either end the sample's distance from the straight
// extrapolation of its two neighbours. Either must exceed kSpikeOfRange of the DOF's range and
// kSpikeOfTypical times the median |d| (floored at 1e-9 of the range).
constexpr double kSpikeOfRange = 0.25;
constexpr double kSpikeOfTypical = 1e3;

void refuse_spikes(const Demonstration& demo) {
  const int k_count = demo.samples();
  if (k_count < 8) return;  // a few waypoints, not a recording
  std::vector<double> second(static_cast<std::size_t>(k_count));
  std::vector<double> sorted(static_cast<std::size_t>(k_count - 2));
  for (int j = 0; j < demo.dofs(); ++j) {
    const Eigen::VectorXd column = demo.positions.col(j);
    const double range = column.maxCoeff() - column.minCoeff();
    if (!(range > 0.0) || !std::isfinite(range)) continue;
    const auto d = [&](int k) { return column[k + 1] - 2.0 * column[k] + column[k - 1]; };
    for (int k = 1; k + 1 < k_count; ++k) sorted[static_cast<std::size_t>(k - 1)] = std::abs(d(k));
    const double typical = std::max(median_of(sorted), 1e-9 * range);
    const double threshold = std::max(kSpikeOfRange * range, kSpikeOfTypical * typical);
    // Score per sample: how far it is off its neighbours where the pattern says "spike".
    int worst = -1;
    double worst_score = threshold;
    const auto consider = [&](int k, double score) {
      if (score > worst_score) {
        worst_score = score;
        worst = k;
      }
    };
    // An end sample: off the extrapolation of its two neighbours, which agree with the next
    // one (a spike one further in shows in both of the first two second differences).
    if (std::abs(d(2)) < 0.25 * std::abs(d(1))) consider(0, std::abs(d(1)));
    if (std::abs(d(k_count - 3)) < 0.25 * std::abs(d(k_count - 2)))
      consider(k_count - 1, std::abs(d(k_count - 2)));
    for (int k = 1; k + 1 < k_count; ++k) {
      const double centre = d(k);
      const auto opposite = [&](int m) {  // a neighbouring second difference of the spike's pattern
        const double value = d(m);
        return value * centre < 0.0 && std::abs(value) >= 0.25 * std::abs(centre);
      };
      const bool pattern = (k == 1 || opposite(k - 1)) && (k + 2 == k_count || opposite(k + 1));
      if (pattern)
        consider(k, 0.5 * std::abs(centre));  // = the sample's offset from its neighbours' mean
    }
    if (worst >= 0) {
      const std::string column_name = j < static_cast<int>(demo.names.size())
                                          ? demo.names[static_cast<std::size_t>(j)]
                                          : "dof " + std::to_string(j);
      const int a = worst == 0 ? 1 : (worst == k_count - 1 ? k_count - 3 : worst - 1);
      const int b = worst == 0 ? 2 : (worst == k_count - 1 ? k_count - 2 : worst + 1);
      throw Error(where(demo) + ": sample " + std::to_string(worst) +
                  " (t = " + shortest(demo.time[worst]) + "), " + column_name + " = " +
                  shortest(column[worst]) + ": a spike against its neighbours (" +
                  shortest(column[a]) + ", " + shortest(column[b]) +
                  "), an outlier of the recording; remove or repair it");
    }
  }
}

}  // namespace

namespace {

void check_preprocess_options(const Demonstration& demo, const PreprocessOptions& options) {
  if (options.smoothing && (!(*options.smoothing >= 0.0) || !std::isfinite(*options.smoothing))) {
    throw Error(where(demo) + ": smoothing sigma must be >= 0 and finite, got " +
                shortest(*options.smoothing));
  }
  if (options.min_arc_step &&
      (!(*options.min_arc_step > 0.0) || !std::isfinite(*options.min_arc_step))) {
    throw Error(where(demo) + ": min_arc_step must be positive and finite, got " +
                shortest(*options.min_arc_step));
  }
}

// The automatic sigma: the minimum of C_p over a geometric grid of widths from half a sample to
// 64 samples (at most an eighth of the duration).
double automatic_smoothing(const Demonstration& demo, const Eigen::VectorXd& noise,
                           const Eigen::VectorXd& metric, double step, double duration,
                           const std::vector<char>& at_rest) {
  double automatic = 0.0;
  // C_p falls while the smoothing removes more noise than it adds bias and then rises; the
  // search stops after two widths in a row above the best (the widest ones cost the most).
  const int stride = std::max(1, demo.samples() / 1000);
  double best = std::numeric_limits<double>::infinity();
  int worse = 0;
  for (double samples_wide = 0.5; samples_wide <= 64.0 * 1.0001 && worse < 2;
       samples_wide *= std::sqrt(2.0)) {
    const double sigma = samples_wide * step;
    if (sigma > duration / 8.0) break;
    const double cp = mallows_cp(demo, sigma, noise, metric, stride, at_rest);
    if (cp < best) {
      best = cp;
      automatic = sigma;
      worse = 0;
    } else {
      ++worse;
    }
  }
  return automatic;
}

// Smooth and measure the noise left (the white-noise variance gain of the local weights).
void smooth_in_time(const Demonstration& demo, Preprocessed& out) {
  if (out.smoothing > 0.0) {
    int lo = 0;
    int hi = 0;
    double gain = 0.0;
    for (int k = 0; k < demo.samples(); ++k) {
      gain += local_linear(demo.time, demo.positions, k, out.smoothing, lo, hi,
                           out.demo.positions.row(k))
                  .squared;
    }
    out.residual_noise = out.noise_in_motion_norm * std::sqrt(gain / demo.samples());
    if (!out.demo.positions.allFinite()) {
      throw Error(where(demo) + ": smoothing overflowed (positions near the largest double)");
    }
  } else {
    out.residual_noise = out.noise_in_motion_norm;
  }
}

// Second pass, in arc length: the time-domain pass leaves noise where the motion is slow (at
// rest every sample adds its noise to the arc length, and a rest-to-rest motion spends its
// first and last ~10 % of the time there). A Gaussian weighted mean over the arc length of
// the first pass, of width kArcLengthBandwidthFactor times the residual noise, averages many
// samples where the motion is slow and few where it is fast. A mean, not a local line: at rest
// the samples pile up at one abscissa, where a line is ill-conditioned and extrapolates.
void smooth_in_arc_length(const Demonstration& demo, const Eigen::VectorXd& metric,
                          Preprocessed& out) {
  const int samples = demo.samples();
  Eigen::VectorXd arc(samples);
  arc[0] = 0.0;
  const Eigen::RowVectorXd scale = metric.cwiseSqrt().transpose();
  for (int k = 1; k < samples; ++k) {
    arc[k] =
        arc[k - 1] + step_norm(out.demo.positions.row(k), out.demo.positions.row(k - 1), scale);
  }
  const Eigen::MatrixXd first = out.demo.positions;
  // The slow stretches this pass acts on have the noise at rest (as much as in motion when no
  // rest was found).
  const double at_rest =
      out.noise_in_motion_norm > 0.0 ? out.noise_at_rest_norm / out.noise_in_motion_norm : 1.0;
  const double width = kArcLengthBandwidthFactor * out.residual_noise * std::max(1.0, at_rest);
  int lo = 0;
  int hi = 0;
  for (int k = 0; k < samples; ++k) {
    local_linear(arc, first, k, width, lo, hi, out.demo.positions.row(k), false);
  }
  out.length = polyline_length_in(out.demo, metric);
}

// Rests and pauses (docs/design.md, "Recorded data: rests and pauses"): runs of at least
// kMinRestDuration where the speed of the recording smoothed at kRestSmoothing (in the metric)
// is below the rest speed, kRestSpeedFraction of the peak (99th percentile) speed, raised to
// 4 standard deviations of that smoothed speed's noise for white noise of `noise` (the noise
// at rest, metric norm): sigma / sqrt(4 sqrt(pi) rate sigma_t^3) for the local-linear slope.
struct Rests {
  std::vector<char> mask;                 // 1 for a sample in a run
  std::vector<std::pair<int, int>> runs;  // first and last sample of each run
};

Rests find_rests(const Demonstration& demo, const Eigen::VectorXd& metric, double noise,
                 double step, bool first_pass) {
  const int samples = demo.samples();
  Rests rests;
  rests.mask.assign(static_cast<std::size_t>(samples), 0);
  const Demonstration smoothed = smooth(demo, kRestSmoothing);
  const Eigen::RowVectorXd scale = metric.cwiseSqrt().transpose();
  std::vector<double> speed(static_cast<std::size_t>(samples));
  for (int k = 0; k < samples; ++k) {
    const int a = std::max(0, k - 1);
    const int b = std::min(samples - 1, k + 1);
    speed[static_cast<std::size_t>(k)] =
        step_norm(smoothed.positions.row(b), smoothed.positions.row(a), scale) /
        (demo.time[b] - demo.time[a]);
  }
  std::vector<double> sorted = speed;
  const auto p99 = sorted.begin() + static_cast<std::ptrdiff_t>(0.99 * (samples - 1));
  std::nth_element(sorted.begin(), p99, sorted.end());
  const double noise_speed =
      noise / std::sqrt(4.0 * std::sqrt(M_PI) / step * std::pow(kRestSmoothing, 3.0));
  // Where the recording's noise (the first pass) moves faster than twice the rest speed, a rest
  // cannot be told from a slow motion (white noise of 0.1-0.5 % of L on the bundled strokes):
  // none is found. The second pass, with the noise at rest, only sets the threshold.
  if (first_pass && 4.0 * noise_speed > 2.0 * kRestSpeedFraction * *p99) return rests;
  const double threshold = std::max(kRestSpeedFraction * *p99, 4.0 * noise_speed);
  for (int k = 0; k < samples;) {
    if (!(speed[static_cast<std::size_t>(k)] < threshold)) {
      ++k;
      continue;
    }
    int last = k;
    while (last + 1 < samples && speed[static_cast<std::size_t>(last + 1)] < threshold) ++last;
    // The smoother's slope is noisiest within its reach of the ends: a run that starts (ends)
    // there is a rest from the first (to the last) sample.
    if (demo.time[k] - demo.time[0] <= 3.0 * kRestSmoothing) k = 0;
    if (demo.time[samples - 1] - demo.time[last] <= 3.0 * kRestSmoothing) last = samples - 1;
    if (demo.time[last] - demo.time[k] >= kMinRestDuration) {
      rests.runs.emplace_back(k, last);
      std::fill(rests.mask.begin() + k, rests.mask.begin() + last + 1, char{1});
    }
    k = last + 1;
  }
  return rests;
}

// Noise per DOF at rest and in motion (robust_noise() over each kind of sample); where one kind
// has too few samples, the estimate over all of them.
void noise_by_speed(const Demonstration& demo, const Eigen::VectorXd& metric, const Rests& rests,
                    Preprocessed& out) {
  out.noise_at_rest = robust_noise(demo, &rests.mask, 1);
  out.noise_in_motion = robust_noise(demo, &rests.mask, 0);
  if (rests.runs.empty() || !(out.noise_at_rest.maxCoeff() > 0.0)) out.noise_at_rest = out.noise;
  if (rests.runs.empty() || !(out.noise_in_motion.maxCoeff() > 0.0))
    out.noise_in_motion = out.noise;
  out.noise_at_rest_norm = out.noise_at_rest.cwiseProduct(metric.cwiseSqrt()).stableNorm();
  out.noise_in_motion_norm = out.noise_in_motion.cwiseProduct(metric.cwiseSqrt()).stableNorm();
}

// A pause holds the position: its samples are set on the straight line between the pause's
// first and last (the drift becomes a segment of that length, the jitter nothing), the leading
// and trailing rests at the position where the motion starts or ends.
void flatten_rests(const Rests& rests, Eigen::MatrixXd& positions) {
  const int last_sample = static_cast<int>(positions.rows()) - 1;
  for (const auto& [first, last] : rests.runs) {
    const Eigen::RowVectorXd from = positions.row(first == 0 ? last : first);
    const Eigen::RowVectorXd to = positions.row(last == last_sample ? first : last);
    for (int k = first; k <= last; ++k) {
      const double w = last > first ? double(k - first) / (last - first) : 0.0;
      positions.row(k) = (1.0 - w) * from + w * to;
    }
  }
}

// The motion enters the trailing rest (at sample `begin`) at the rest speed, not at 0: a speed
// that steps to 0 there makes the timing basis ring (and the clamp of the fitted speed at 0
// turns the ringing into arc length: the path then ends early and at speed). So the first
// kMinRestDuration D of the rest becomes a C2 stop from the velocity v at `begin`,
// p = p_begin + v D h(u), h(u) = u - u^3 + u^4 / 2 (h' from 1 to 0, h'' 0 at both ends), which
// adds v D / 2 to the path (40 um for 0.8 mm/s); returns the last sample of the stop.
int stop_smoothly(int begin, Demonstration& demo) {
  const int samples = demo.samples();
  const int before = std::max(0, begin - 10);
  if (before == begin) return begin;
  const Eigen::RowVectorXd velocity = (demo.positions.row(begin) - demo.positions.row(before)) /
                                      (demo.time[begin] - demo.time[before]);
  const Eigen::RowVectorXd from = demo.positions.row(begin);
  int last = begin;
  while (last + 1 < samples && demo.time[last] - demo.time[begin] < kMinRestDuration) ++last;
  const double span = demo.time[last] - demo.time[begin];
  for (int k = begin; k <= last; ++k) {
    const double u = span > 0.0 ? (demo.time[k] - demo.time[begin]) / span : 1.0;
    demo.positions.row(k) = from + velocity * (span * (u - u * u * u + 0.5 * u * u * u * u));
  }
  return last;
}

// Where a rest at an end of the recording really begins (or ends): the speed it was found with
// is smoothed over +-3 kRestSmoothing, which at the edge of a rest sees half the window at rest
// and calls a motion still at several times the rest speed a rest. The edge is moved to the
// sample nearest the rest, within kRestSmoothing * 6 of it, from which on (back to which) the
// positions stay within `radius` of the rest's position (their mean over its first or last
// 0.2 s, away from the edge).
int refine_rest_edge(const Demonstration& demo, int edge, bool trailing, double radius) {
  const int samples = demo.samples();
  const double reach = 6.0 * kRestSmoothing;
  const int direction = trailing ? 1 : -1;
  Eigen::RowVectorXd rest = Eigen::RowVectorXd::Zero(demo.dofs());
  int count = 0;
  for (int k = edge; k >= 0 && k < samples && std::abs(demo.time[k] - demo.time[edge]) <= 0.2;
       k += direction) {
    rest += demo.positions.row(k);
    ++count;
  }
  rest /= count;
  // From inside the rest outwards, the first sample farther than `radius` from it.
  int k = edge;
  while (k - direction >= 0 && k - direction < samples &&
         std::abs(demo.time[k - direction] - demo.time[edge]) <= reach &&
         (demo.positions.row(k - direction) - rest).norm() <= radius) {
    k -= direction;
  }
  // Into the rest while the motion has not yet come within `radius`.
  while (k >= 0 && k < samples && std::abs(demo.time[k] - demo.time[edge]) <= reach &&
         (demo.positions.row(k) - rest).norm() > radius) {
    k += direction;
  }
  return std::clamp(k, 0, samples - 1);
}

// The leading rest (unless kept as the start delay) and the trailing rest cut off; a rest is
// a run that starts at the first sample or ends at the last.
void refine_end_rests(const Demonstration& demo, double radius, Rests& rests) {
  const int samples = demo.samples();
  for (auto& [begin, end] : rests.runs) {
    const int old_begin = begin;
    const int old_end = end;
    if (begin == 0 && end < samples - 1) end = refine_rest_edge(demo, end, false, radius);
    if (end == samples - 1 && begin > 0) begin = refine_rest_edge(demo, begin, true, radius);
    std::fill(rests.mask.begin() + std::min(begin, old_begin),
              rests.mask.begin() + std::max(end, old_end) + 1, char{0});
    std::fill(rests.mask.begin() + begin, rests.mask.begin() + end + 1, char{1});
  }
}

void trim_rests(const Rests& rests, bool keep_start_delay, Preprocessed& out) {
  const int samples = out.demo.samples();
  int first = 0;
  int last = samples - 1;
  for (const auto& [begin, end] : rests.runs) {
    if (begin == 0 && end < samples - 1 && !keep_start_delay) first = end;
    if (end == samples - 1 && begin > 0) last = stop_smoothly(begin, out.demo);
    if (begin > 0 && end < samples - 1) ++out.pauses;
  }
  out.leading_rest = out.demo.time[first] - out.demo.time[0];
  out.trailing_rest = out.demo.time[samples - 1] - out.demo.time[last];
  out.first_sample = first;
  if (first == 0 && last == samples - 1) return;
  const int count = last - first + 1;
  out.demo.time = out.demo.time.segment(first, count).eval();
  out.demo.positions = out.demo.positions.middleRows(first, count).eval();
}

// The arc step from the noise left, and a warning when the noise still inflates the path.
void finish_noisy(const Demonstration& demo, const Eigen::VectorXd& metric, double automatic,
                  Preprocessed& out) {
  if (!out.min_arc_step && out.smoothing > 0.0) {
    out.min_arc_step = std::max(1e-3 * out.length, kArcStepNoiseFactor * out.residual_noise);
  }
  const double reference_sigma = 2.0 * std::max(out.smoothing, automatic);
  if (reference_sigma > 0.0) {
    out.path_inflation =
        out.length / polyline_length_in(smooth(demo, reference_sigma), metric) - 1.0;
  }
  if (out.path_inflation > kInflationWarning) {
    const double reference_length = out.length / (1.0 + out.path_inflation);
    out.warnings.push_back(
        where(demo) + ": noise of " + short_text(out.noise_norm) + " (" +
        percent(out.noise_norm / reference_length) +
        " of the path length) still inflates the path by about " + percent(out.path_inflation) +
        " with " +
        (out.smoothing > 0.0 ? "smoothing sigma " + short_text(out.smoothing) + " s"
                             : std::string("no smoothing")) +
        ": the fit will follow the noise; use --smooth auto (the default) or a larger --smooth");
  }
}

}  // namespace

Preprocessed preprocess(const Demonstration& demo, const PreprocessOptions& options) {
  validate(demo);
  refuse_spikes(demo);
  const Eigen::VectorXd metric =
      options.metric.size() == demo.dofs() ? options.metric : Eigen::VectorXd::Ones(demo.dofs());
  check_preprocess_options(demo, options);
  Preprocessed out;
  out.noise = estimate_noise(demo);
  out.noise_norm = out.noise.cwiseProduct(metric.cwiseSqrt()).stableNorm();
  out.noise_at_rest = out.noise_in_motion = out.noise;
  out.noise_at_rest_norm = out.noise_in_motion_norm = out.noise_norm;
  out.min_arc_step = options.min_arc_step;
  const double raw_length = polyline_length_in(demo, metric);
  if (!std::isfinite(raw_length)) {
    throw Error(where(demo) + ": the path length overflows (positions near the largest double)");
  }
  // Values near the overflow threshold (differences of 1e308) make the estimate infinite: such
  // a recording is passed through (the fit then names the overflow).
  const bool noisy = std::isfinite(out.noise_norm) && out.noise_norm > kNoiseFloor * raw_length &&
                     demo.samples() >= 8;
  const double step = median_step(demo);
  const double duration = demo.time[demo.samples() - 1] - demo.time[0];
  // Rests: found with the noise of the whole recording, then again with the noise at rest.
  Rests rests;
  if (noisy && options.smoothing.value_or(1.0) > 0.0) {
    rests = find_rests(demo, metric, out.noise_norm, step, true);
    noise_by_speed(demo, metric, rests, out);
    if (!rests.runs.empty()) {
      rests = find_rests(demo, metric, out.noise_at_rest_norm, step, false);
      noise_by_speed(demo, metric, rests, out);
    }
  }
  const double automatic =
      noisy ? automatic_smoothing(demo, out.noise_in_motion, metric, step, duration, rests.mask)
            : 0.0;
  out.automatic = !options.smoothing.has_value();
  out.smoothing = options.smoothing.value_or(automatic);
  out.demo = demo;
  smooth_in_time(demo, out);
  out.length = polyline_length_in(out.demo, metric);
  if (!noisy) return out;
  if (out.smoothing > 0.0) {
    // The rest's radius: 3 times the noise the time pass leaves at rest.
    const double at_rest =
        out.noise_in_motion_norm > 0.0 ? out.noise_at_rest_norm / out.noise_in_motion_norm : 1.0;
    refine_end_rests(out.demo, 3.0 * out.residual_noise * std::max(1.0, at_rest), rests);
    flatten_rests(rests, out.demo.positions);
    smooth_in_arc_length(demo, metric, out);
    trim_rests(rests, options.keep_start_delay, out);
    out.length = polyline_length_in(out.demo, metric);
  }
  finish_noisy(demo, metric, automatic, out);
  return out;
}

namespace {

// The part of DOF n's motion that no tilt explains: the RMS residual of the affine
// least-squares fit y_n ~ c + sum_j a_j y_j over the DOFs j wider than n (columns scaled by
// their ranges; at most ~2000 evenly spaced samples). Only the wider ones: in a planar motion
// every coordinate is affine in the other two, but a tilt makes the narrow one follow the wide.
double off_plane_rms(const Demonstration& demo, int n, const Eigen::VectorXd& range) {
  const int stride = std::max(1, demo.samples() / 2000);
  const int rows = (demo.samples() + stride - 1) / stride;
  std::vector<int> wider;
  for (int j = 0; j < demo.dofs(); ++j) {
    if (range[j] > range[n]) wider.push_back(j);
  }
  Eigen::MatrixXd design(rows, 1 + static_cast<int>(wider.size()));
  Eigen::VectorXd target(rows);
  for (int r = 0; r < rows; ++r) {
    const int k = r * stride;
    design(r, 0) = 1.0;
    for (std::size_t c = 0; c < wider.size(); ++c) {
      const int j = wider[c];
      design(r, static_cast<int>(c) + 1) = (demo.positions(k, j) - demo.positions(0, j)) / range[j];
    }
    target[r] = (demo.positions(k, n) - demo.positions(0, n)) / range[n];
  }
  const Eigen::VectorXd coefficients = design.colPivHouseholderQr().solve(target);
  return range[n] * (design * coefficients - target).norm() / std::sqrt(double(rows));
}

double standard_deviation(const Eigen::VectorXd& values) {
  return std::sqrt((values.array() - values.mean()).square().mean());
}

struct UnitsSuspect {
  int wide = -1;
  int narrow = -1;
  double noise_ratio = 0.0;  // sigma_wide / sigma_narrow, 0 when not measurable
};

// docs/design.md, "Units": a pair of DOFs whose ranges differ by kUnitsRangeRatio or more is a
// units mismatch unless one unit explains it: the narrow DOF's motion is a plane's (a tilt of
// the others, within kUnitsPlaneFraction of its spread or 3 times its noise), or both DOFs'
// noise is measurable and agrees within kUnitsNoiseRatio (one sensor, one unit). The largest
// range ratio among the suspects is reported.
UnitsSuspect units_suspect(const Demonstration& demo, const Eigen::VectorXd& range) {
  const int dofs = demo.dofs();
  const Eigen::VectorXd noise = estimate_noise(demo);
  std::vector<int> own_motion(static_cast<std::size_t>(dofs), -1);  // -1: not computed yet
  UnitsSuspect suspect;
  double worst = 0.0;
  for (int n = 0; n < dofs; ++n) {
    for (int w = 0; w < dofs; ++w) {
      const double ratio = range[w] / range[n];
      if (w == n || !(range[n] > 0.0) || !(ratio >= kUnitsRangeRatio) || ratio <= worst) continue;
      int& own = own_motion[static_cast<std::size_t>(n)];
      if (own < 0) {
        const double off_plane = off_plane_rms(demo, n, range);
        own = off_plane > std::max(kUnitsPlaneFraction * standard_deviation(demo.positions.col(n)),
                                   3.0 * noise[n])
                  ? 1
                  : 0;
      }
      if (own == 0) continue;
      const bool measurable =
          noise[w] >= kNoiseFloor * range[w] && noise[n] >= kNoiseFloor * range[n];
      const double noise_ratio = measurable ? noise[w] / noise[n] : 0.0;
      if (measurable && noise_ratio < kUnitsNoiseRatio) continue;
      worst = ratio;
      suspect = {w, n, noise_ratio};
    }
  }
  return suspect;
}

}  // namespace

std::vector<std::string> units_warnings(const Demonstration& demo, bool metric_given) {
  validate(demo);
  std::vector<std::string> warnings;
  const double step = median_step(demo);
  const double duration = demo.time[demo.samples() - 1] - demo.time[0];
  if (duration > 1e5) {
    warnings.push_back(
        where(demo) + ": time stamps look like microseconds (T = " + shortest(duration) +
        " s, median step " + shortest(step) + " s): give --time-scale 1e-6 if they are");
  } else if (duration > 100.0 && step >= 0.5) {
    warnings.push_back(
        where(demo) + ": time stamps look like milliseconds (T = " + shortest(duration) +
        " s, median step " + shortest(step) + " s): give --time-scale 1e-3 if they are");
  }
  if (metric_given || demo.dofs() < 2) return warnings;
  Eigen::VectorXd range(demo.dofs());
  for (int j = 0; j < demo.dofs(); ++j) {
    range[j] = demo.positions.col(j).maxCoeff() - demo.positions.col(j).minCoeff();
  }
  const UnitsSuspect suspect = units_suspect(demo, range);
  if (suspect.wide < 0) return warnings;
  const auto name = [&](int j) {
    return static_cast<int>(demo.names.size()) > j ? demo.names[static_cast<std::size_t>(j)]
                                                   : "dof " + std::to_string(j);
  };
  std::string suggestion;
  for (int j = 0; j < demo.dofs(); ++j) {
    // Only the DOFs as wide as the suspect's are scaled down; narrower ones keep 1.
    const double ratio = range[j] / range[suspect.narrow];
    const double decades = ratio >= kUnitsRangeRatio ? std::round(-std::log10(ratio)) : 0.0;
    suggestion += (j > 0 ? "," : "") + shortest(std::pow(10.0, 2.0 * decades));
  }
  const std::string evidence =
      suspect.noise_ratio > 0.0
          ? "their noise by a factor " + short_text(suspect.noise_ratio)
          : "no plane through the others explains " + name(suspect.narrow) + "'s motion";
  warnings.push_back(
      where(demo) + ": the ranges of the degrees of freedom differ by a factor " +
      shortest(std::round(range[suspect.wide] / range[suspect.narrow])) + " (" +
      name(suspect.wide) + " " + short_text(range[suspect.wide]) + ", " + name(suspect.narrow) +
      " " + short_text(range[suspect.narrow]) + ") and " + evidence +
      ": if their units differ, weigh them with --metric (e.g. --metric " + suggestion + ")");
  return warnings;
}

}  // namespace aldmp
