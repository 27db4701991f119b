// Poses: the chart, pose CSV reading, the pose primitive and its fit (pose.hpp).
#include "aldmp/pose.hpp"

#include <cmath>
#include <fstream>
#include <limits>
#include <sstream>

#include "aldmp/error.hpp"
#include "aldmp/fit.hpp"
#include "aldmp/quaternion.hpp"
#include "profile_fields.hpp"

namespace aldmp {
namespace {

using Vector6d = Eigen::Matrix<double, 6, 1>;

std::string trimmed(const std::string& text) {
  const auto first = text.find_first_not_of(" \t\r");
  if (first == std::string::npos) return "";
  const auto last = text.find_last_not_of(" \t\r");
  return text.substr(first, last - first + 1);
}

// The header cells and the line numbers of the data rows (as read_csv() skips lines).
struct CsvLayout {
  std::vector<std::string> header;
  std::vector<int> data_lines;
};

CsvLayout csv_layout(const std::string& path) {
  std::ifstream file(path);
  if (!file) throw Error(path + ": cannot open");
  CsvLayout layout;
  std::string line;
  int number = 0;
  while (std::getline(file, line)) {
    ++number;
    const std::string content = trimmed(line);
    if (content.empty() || content[0] == '#') continue;
    if (layout.header.empty()) {
      std::stringstream cells(content);
      std::string cell;
      while (std::getline(cells, cell, ',')) layout.header.push_back(trimmed(cell));
    } else {
      layout.data_lines.push_back(number);
    }
  }
  return layout;
}

std::string number_text(double value) {
  std::ostringstream text;
  text.precision(17);
  text << value;
  return text.str();
}

void require(bool condition, const std::string& message) {
  if (!condition) throw Error("pose primitive: " + message);
}

Eigen::Quaterniond checked_unit(const Eigen::Quaterniond& q, const char* field) {
  const double norm = q.norm();
  require(q.coeffs().allFinite(), std::string(field) + " is not finite");
  require(std::abs(norm - 1.0) <= 1e-9,
          std::string(field) + " is not a unit quaternion (norm " + number_text(norm) + ")");
  // Idempotent, so that a file round-trips bit for bit: a quaternion within a few ulp of unit
  // norm (what a division by the norm leaves) is kept as it is.
  if (std::abs(norm - 1.0) <= 8.0 * std::numeric_limits<double>::epsilon()) return q;
  return Eigen::Quaterniond(q.coeffs() / norm);
}

PosePrimitiveData validated(PosePrimitiveData d) {
  require(d.scaling != ForcingScaling::kGoalOffset,
          "scaling goal-offset is not for poses (fixed or similarity)");
  require(d.start.position.allFinite(), "start position is not finite");
  require(d.goal.position.allFinite(), "goal position is not finite");
  d.start.orientation = checked_unit(d.start.orientation, "start orientation");
  d.goal.orientation = checked_unit(d.goal.orientation, "goal orientation");
  require(d.weights.rows() == 6, "weights has " + std::to_string(d.weights.rows()) +
                                     " rows, expected 6 (x, y, z, rx, ry, rz)");
  if (d.kind == Kind::kAlDmp) {
    require(d.angular_scale > 0.0 && std::isfinite(d.angular_scale),
            "angular_scale must be positive and finite, got " + number_text(d.angular_scale));
    require(d.start_tangent.size() == 6,
            "start_tangent has " + std::to_string(d.start_tangent.size()) + " values, expected 6");
  }
  // The chart of the goal covers all but -goal: the start must be inside it.
  const Vector6d start = pose_to_chart(d.start, d.goal.orientation);
  require(
      start.tail<3>().norm() < 2.0 * M_PI - 1e-3,
      "start orientation is (nearly) a full turn from the goal on the double cover; flip its sign");
  return d;
}

PrimitiveData chart_data(const PosePrimitiveData& d) {
  PrimitiveData c;
  c.name = d.name;
  c.kind = d.kind;
  c.gains = d.gains;
  c.scaling = d.scaling;  // similarity: of the position only (PoseStepper's spatial_dofs)
  c.centers = d.centers;
  c.widths = d.widths;
  c.start = pose_to_chart(d.start, d.goal.orientation);
  c.goal = pose_to_chart(d.goal, d.goal.orientation);
  c.goal.tail<3>().setZero();
  c.duration = d.duration;
  c.weights = d.weights;
  c.timing = d.timing;
  if (d.kind == Kind::kAlDmp) {
    detail::copy_al_dmp_fields(d, c);
    c.metric = Eigen::VectorXd::Ones(6);
    c.metric.tail<3>().setConstant(d.angular_scale * d.angular_scale);
  }
  return c;
}

}  // namespace

Eigen::Matrix<double, 6, 1> pose_to_chart(const Pose& pose,
                                          const Eigen::Quaterniond& reference) noexcept {
  Vector6d chart;
  chart.head<3>() = pose.position;
  chart.tail<3>() = 2.0 * quaternion_log(pose.orientation * reference.conjugate());
  return chart;
}

Pose pose_from_chart(const Eigen::Matrix<double, 6, 1>& chart,
                     const Eigen::Quaterniond& reference) noexcept {
  Pose pose;
  pose.position = chart.head<3>();
  pose.orientation = quaternion_exp(0.5 * chart.tail<3>()) * reference;
  pose.orientation.coeffs() /= pose.orientation.norm();  // round-off guard
  return pose;
}

PoseDemonstration read_pose_csv(const std::string& path, const std::vector<std::string>& columns,
                                double time_scale) {
  const std::vector<std::string>& names = columns.empty() ? default_pose_columns() : columns;
  if (names.size() != 8) {
    throw Error(path + ": --columns needs 8 names (time, x, y, z, qw, qx, qy, qz), got " +
                std::to_string(names.size()));
  }
  const CsvLayout layout = csv_layout(path);
  int time_column = -1;
  for (std::size_t c = 0; c < layout.header.size(); ++c) {
    if (layout.header[c] == names[0]) time_column = static_cast<int>(c);
  }
  if (time_column < 0)
    throw Error(path + ": no time column named '" + names[0] + "' in the header");
  CsvOptions csv;
  csv.time_column = time_column;
  csv.time_scale = time_scale;
  csv.columns.assign(names.begin() + 1, names.end());
  const Demonstration raw = read_csv(path, csv);

  PoseDemonstration demo;
  demo.source = path;
  demo.time = raw.time;
  demo.poses.resize(static_cast<std::size_t>(raw.samples()));
  int normalized = 0;
  for (int k = 0; k < raw.samples(); ++k) {
    Pose& pose = demo.poses[static_cast<std::size_t>(k)];
    pose.position = raw.positions.row(k).head<3>().transpose();
    const auto q = raw.positions.row(k).tail<4>();
    pose.orientation = Eigen::Quaterniond(q[0], q[1], q[2], q[3]);
    const double norm = pose.orientation.norm();
    const double deviation = std::abs(norm - 1.0);
    if (deviation > kQuaternionNormTolerance) {
      const int line = k < static_cast<int>(layout.data_lines.size()) ? layout.data_lines[k] : -1;
      throw Error(path + ":" + std::to_string(line) + ": columns " + names[4] + ".." + names[7] +
                  ": quaternion norm " + number_text(norm) + " is not 1 (tolerance " +
                  number_text(kQuaternionNormTolerance) + ")");
    }
    if (deviation > 1e-9) ++normalized;
    pose.orientation.coeffs() /= norm;
  }
  if (normalized > 0) {
    demo.warnings.push_back(path + ": " + std::to_string(normalized) +
                            " quaternion(s) with a norm off 1 by more than 1e-9 normalized");
  }
  std::vector<Eigen::Quaterniond> orientations(demo.poses.size());
  for (std::size_t k = 0; k < demo.poses.size(); ++k) orientations[k] = demo.poses[k].orientation;
  make_sign_continuous(orientations);
  for (std::size_t k = 0; k < demo.poses.size(); ++k) demo.poses[k].orientation = orientations[k];
  return demo;
}

void validate(const PoseDemonstration& demo, int min_samples) {
  const std::string where = demo.source.empty() ? std::string("pose demonstration") : demo.source;
  if (demo.samples() < min_samples) {
    throw Error(where + ": " + std::to_string(demo.samples()) + " samples, at least " +
                std::to_string(min_samples) + " needed");
  }
  if (demo.poses.size() != static_cast<std::size_t>(demo.samples())) {
    throw Error(where + ": " + std::to_string(demo.poses.size()) + " poses for " +
                std::to_string(demo.samples()) + " time stamps");
  }
  for (int k = 0; k < demo.samples(); ++k) {
    const Pose& pose = demo.poses[static_cast<std::size_t>(k)];
    const std::string sample = where + ": sample " + std::to_string(k);
    if (!std::isfinite(demo.time[k])) throw Error(sample + ": time is not finite");
    if (k > 0 && !(demo.time[k] > demo.time[k - 1])) {
      throw Error(sample + ": time " + number_text(demo.time[k]) + " does not increase");
    }
    if (!pose.position.allFinite() || !pose.orientation.coeffs().allFinite()) {
      throw Error(sample + ": pose is not finite");
    }
    if (std::abs(pose.orientation.norm() - 1.0) > 1e-9) {
      throw Error(sample + ": quaternion norm " + number_text(pose.orientation.norm()) +
                  " is not 1");
    }
  }
}

Demonstration chart_demonstration(const PoseDemonstration& demo,
                                  const Eigen::Quaterniond& reference) {
  Demonstration chart;
  chart.source = demo.source;
  chart.time = demo.time;
  chart.names = {"x", "y", "z", "rx", "ry", "rz"};
  chart.positions.resize(demo.samples(), 6);
  Eigen::Quaterniond previous = reference;
  for (int k = 0; k < demo.samples(); ++k) {
    Pose pose = demo.poses[static_cast<std::size_t>(k)];
    // Sign continuity from the first sample on (taken as given).
    if (k > 0 && pose.orientation.dot(previous) < 0.0) pose.orientation.coeffs() *= -1.0;
    previous = pose.orientation;
    chart.positions.row(k) = pose_to_chart(pose, reference).transpose();
  }
  return chart;
}

bool PosePrimitiveData::operator==(const PosePrimitiveData& o) const {
  const auto same = [](const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
    return a.rows() == b.rows() && a.cols() == b.cols() && a == b;
  };
  return name == o.name && kind == o.kind && gains == o.gains && scaling == o.scaling &&
         same(centers, o.centers) && same(widths, o.widths) && start.position == o.start.position &&
         start.orientation.coeffs() == o.start.orientation.coeffs() &&
         goal.position == o.goal.position &&
         goal.orientation.coeffs() == o.goal.orientation.coeffs() && duration == o.duration &&
         same(weights, o.weights) && length == o.length && angular_scale == o.angular_scale &&
         same(start_tangent, o.start_tangent) && timing == o.timing &&
         speed_reference == o.speed_reference && same(speed_weights, o.speed_weights) &&
         accel_reference == o.accel_reference && same(accel_weights, o.accel_weights);
}

PosePrimitive::PosePrimitive(PosePrimitiveData data)
    : data_(validated(std::move(data))), chart_(chart_data(data_)) {}

PosePrimitive fit_pose(const PoseDemonstration& input, const PoseFitOptions& options) {
  validate(input, 3);
  const std::string where = input.source.empty() ? std::string("pose demonstration") : input.source;
  if (!(options.angular_scale > 0.0) || !std::isfinite(options.angular_scale)) {
    throw Error(where + ": angular scale must be positive and finite, got " +
                number_text(options.angular_scale));
  }
  PoseDemonstration demo = input;
  std::vector<Eigen::Quaterniond> orientations(demo.poses.size());
  for (std::size_t k = 0; k < demo.poses.size(); ++k) orientations[k] = demo.poses[k].orientation;
  make_sign_continuous(orientations);
  for (std::size_t k = 0; k < demo.poses.size(); ++k) demo.poses[k].orientation = orientations[k];

  FitOptions fit_options;
  copy_shared_fit_options(options, fit_options);
  fit_options.scaling = ForcingScaling::kFixed;
  fit_options.metric = Eigen::VectorXd::Ones(6);
  fit_options.metric.tail<3>().setConstant(options.angular_scale * options.angular_scale);

  // Noise: preprocess() (estimate, smoothing in time and in arc length) on the chart of the
  // recording's last orientation, then the smoothed poses in the chart of their own goal, so
  // that the goal is the chart's origin exactly.
  Eigen::Quaterniond reference = demo.poses.back().orientation;
  if (options.smoothing != 0.0) {
    const Preprocessed pre =
        preprocess(chart_demonstration(demo, reference),
                   {options.smoothing, options.min_arc_step, fit_options.metric});
    for (int k = 0; k < demo.samples(); ++k) {
      demo.poses[static_cast<std::size_t>(k)] =
          pose_from_chart(pre.demo.positions.row(k).transpose(), reference);
    }
    reference = demo.poses.back().orientation;
    fit_options.min_arc_step = pre.min_arc_step;
  }
  fit_options.smoothing = 0.0;
  const Primitive chart = fit(chart_demonstration(demo, reference), fit_options);
  const PrimitiveData& c = chart.data();

  PosePrimitiveData data;
  data.name = c.name;
  data.kind = c.kind;
  data.gains = c.gains;
  data.scaling = options.scaling;
  data.centers = c.centers;
  data.widths = c.widths;
  data.start = pose_from_chart(c.start, reference);
  data.start.orientation = demo.poses.front().orientation;  // exactly, as the chart's start
  data.goal = {c.goal.head<3>(), reference};
  data.duration = c.duration;
  data.weights = c.weights;
  data.timing = c.timing;
  if (c.kind == Kind::kAlDmp) {
    detail::copy_al_dmp_fields(c, data);
    data.angular_scale = options.angular_scale;
  }
  return PosePrimitive(std::move(data));
}

}  // namespace aldmp
