#include "aldmp/demonstration.hpp"

#include <charconv>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>
#include <string_view>

#include "aldmp/error.hpp"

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
    cells.push_back(trim(line.substr(begin, comma == std::string::npos ? std::string::npos : comma - begin)));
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
    std::string_view cell = line.substr(begin, comma == std::string_view::npos ? std::string_view::npos : comma - begin);
    while (!cell.empty() && (cell.front() == ' ' || cell.front() == '\t')) cell.remove_prefix(1);
    while (!cell.empty() && (cell.back() == ' ' || cell.back() == '\t' || cell.back() == '\r')) cell.remove_suffix(1);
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
}

Demonstration read_csv(const std::string& path, const CsvOptions& options) {
  if (!(options.time_scale > 0.0) || !std::isfinite(options.time_scale)) {
    throw Error(path + ": time scale must be positive and finite, got " + shortest(options.time_scale));
  }
  std::ifstream file(path);
  if (!file) throw Error(path + ": cannot open (" + std::string(std::strerror(errno)) + ")");
  std::string line;
  int line_number = 0;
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
                  ": the first row must be a header of column names, found the number '" +
                  name + "'");
    }
  }
  const int header_line = line_number;
  const int columns = static_cast<int>(header.size());
  for (int a = 0; a < columns; ++a) {
    for (int b = a + 1; b < columns; ++b) {
      if (header[a] == header[b]) {
        throw Error(path + ":" + std::to_string(header_line) + ": columns " + std::to_string(a + 1) +
                    " and " + std::to_string(b + 1) + " are both named '" + header[a] + "'");
      }
    }
  }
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

  std::vector<double> times;
  std::vector<double> values;
  std::vector<int> lines;
  std::vector<std::string_view> cells;
  while (std::getline(file, line)) {
    ++line_number;
    std::string_view content(line);
    while (!content.empty() && (content.front() == ' ' || content.front() == '\t')) content.remove_prefix(1);
    while (!content.empty() && (content.back() == '\r' || content.back() == ' ')) content.remove_suffix(1);
    if (content.empty() || content[0] == '#') continue;
    split_views(content, cells);
    if (static_cast<int>(cells.size()) != columns) {
      throw Error(path + ":" + std::to_string(line_number) + ": " + std::to_string(cells.size()) +
                  " columns, the header has " + std::to_string(columns));
    }
    const auto number = [&](int c) {
      const std::string_view cell = cells[c];
      double value = 0.0;
      const char* first = cell.data();
      if (!cell.empty() && cell.front() == '+') ++first;  // from_chars takes no '+'
      const auto parsed = std::from_chars(first, cell.data() + cell.size(), value);
      if (cell.empty() || parsed.ec == std::errc::invalid_argument ||
          parsed.ptr != cell.data() + cell.size()) {
        throw Error(path + ":" + std::to_string(line_number) + ": column " +
                    std::to_string(c + 1) + " (" + header[c] + "): '" + std::string(cell) +
                    "' is not a number");
      }
      if (parsed.ec == std::errc::result_out_of_range) {
        throw Error(path + ":" + std::to_string(line_number) + ": column " +
                    std::to_string(c + 1) + " (" + header[c] + "): '" + std::string(cell) +
                    "' is out of the range of a double");
      }
      if (!std::isfinite(value)) {
        throw Error(path + ":" + std::to_string(line_number) + ": column " +
                    std::to_string(c + 1) + " (" + header[c] + "): '" + std::string(cell) +
                    "' is not finite");
      }
      return value;
    };
    const double t = number(options.time_column) * options.time_scale;
    if (!times.empty() && !(t > times.back())) {
      throw Error(path + ":" + std::to_string(line_number) + ": column " +
                  std::to_string(options.time_column + 1) + " (" + header[options.time_column] +
                  "): time " + shortest(t) + " does not increase (line " +
                  std::to_string(lines.back()) + ": " + shortest(times.back()) + ")");
    }
    times.push_back(t);
    lines.push_back(line_number);
    for (int c : picked) values.push_back(number(c));
  }
  Demonstration demo;
  demo.source = path;
  const int samples = static_cast<int>(times.size());
  const int dofs = static_cast<int>(picked.size());
  demo.time = Eigen::Map<const Eigen::VectorXd>(times.data(), samples);
  demo.positions =
      Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(
          values.data(), samples, dofs);
  for (int c : picked) demo.names.push_back(header[c]);
  if (samples < 3) {
    throw Error(path + ": " + std::to_string(samples) +
                " data rows, at least 3 are needed to fit a primitive");
  }
  validate(demo);
  return demo;
}

Demonstration smooth(const Demonstration& demo, double sigma) {
  validate(demo);
  if (!(sigma >= 0.0) || !std::isfinite(sigma)) {
    throw Error(where(demo) + ": smoothing sigma must be >= 0 and finite, got " +
                std::to_string(sigma));
  }
  if (sigma == 0.0) return demo;
  Demonstration out = demo;
  const int samples = demo.samples();
  const double reach = 3.0 * sigma;
  int lo = 0;
  int hi = 0;
  for (int k = 0; k < samples; ++k) {
    const double t = demo.time[k];
    while (demo.time[lo] < t - reach) ++lo;
    while (hi + 1 < samples && demo.time[hi + 1] <= t + reach) ++hi;
    // Weighted linear least squares in (u = t_i - t): the value of the fit at u = 0.
    double s0 = 0, s1 = 0, s2 = 0;
    Eigen::RowVectorXd b0 = Eigen::RowVectorXd::Zero(demo.dofs());
    Eigen::RowVectorXd b1 = Eigen::RowVectorXd::Zero(demo.dofs());
    for (int i = lo; i <= hi; ++i) {
      const double u = demo.time[i] - t;
      const double w = std::exp(-0.5 * u * u / (sigma * sigma));
      s0 += w;
      s1 += w * u;
      s2 += w * u * u;
      b0 += w * demo.positions.row(i);
      b1 += (w * u) * demo.positions.row(i);
    }
    const double det = s0 * s2 - s1 * s1;
    if (det > 1e-12 * s0 * s2 && hi > lo) {
      out.positions.row(k) = (s2 * b0 - s1 * b1) / det;
    } else {
      out.positions.row(k) = b0 / s0;
    }
  }
  return out;
}

}  // namespace aldmp
