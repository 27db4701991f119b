#include "cli_common.hpp"

#include <charconv>
#include <cstdio>

namespace aldmp::cli {

std::vector<OptionSpec> csv_option_specs() {
  return {
      {"--time-column", "", "INDEX", "0-based column of the time stamps (default 0)"},
      {"--time-scale", "", "K", "multiply the time column by K, e.g. 1e-3 for ms (default 1)"},
      {"--columns", "", "A,B,..", "degrees of freedom to take, by header name (default: all)"},
  };
}

CsvOptions csv_options(const Arguments& args) {
  CsvOptions options;
  if (const auto column = args.integer("--time-column", 0)) options.time_column = *column;
  if (const auto scale = args.real("--time-scale", Arguments::Range::kPositive)) {
    options.time_scale = *scale;
  }
  if (auto columns = args.names("--columns")) options.columns = std::move(*columns);
  return options;
}

std::vector<OptionSpec> rollout_option_specs() {
  return {
      {"--rate", "", "HZ", "control rate of the stepper (default 1000)"},
      {"--start", "", "A,B,..", "start position (default: the primitive's)"},
      {"--goal", "", "A,B,..", "goal position (default: the primitive's)"},
      {"--speed-scale", "", "K", "multiply the speed along the path by K > 0 (default 1)"},
      {"--integrator", "", "erk|cvode", "ARKODE ERK fixed step or CVODE Adams (default erk)"},
      {"--max-time", "", "SEC", "stop at this time if not finished (default 3 T / K + 1 s)"},
  };
}

RolloutOptions rollout_options(const Arguments& args) {
  RolloutOptions options;
  if (const auto rate = args.real("--rate", Arguments::Range::kPositive)) {
    options.stepper.period = 1.0 / *rate;
  }
  if (const auto start = args.reals("--start")) options.start = *start;
  if (const auto goal = args.reals("--goal")) options.goal = *goal;
  if (const auto scale = args.real("--speed-scale", Arguments::Range::kPositive)) {
    options.speed_scale = *scale;
  }
  if (const auto integrator = args.text("--integrator")) {
    if (*integrator == "erk") {
      options.stepper.integrator = Integrator::kErk;
    } else if (*integrator == "cvode") {
      options.stepper.integrator = Integrator::kCvode;
    } else {
      throw UsageError("option --integrator: '" + *integrator + "' is not erk or cvode");
    }
  }
  if (const auto max_time = args.real("--max-time", Arguments::Range::kPositive)) {
    options.max_time = *max_time;
  }
  return options;
}

void check_rollout_dofs(const RolloutOptions& options, const Primitive& primitive) {
  for (const auto& [name, values] : {std::pair{"--start", &options.start}, {"--goal", &options.goal}}) {
    if (values->size() != 0 && values->size() != primitive.dofs()) {
      throw UsageError(std::string("option ") + name + ": " + std::to_string(values->size()) +
                       " values, the primitive has " + std::to_string(primitive.dofs()) +
                       " degrees of freedom");
    }
  }
}

void append(std::vector<OptionSpec>& to, const std::vector<OptionSpec>& more) {
  to.insert(to.end(), more.begin(), more.end());
}

void append_number(std::string& out, double value) {
  char buffer[32];
  const auto result =
      std::to_chars(buffer, buffer + sizeof buffer, value, std::chars_format::general, 17);
  out.append(buffer, result.ptr);
}

std::string format_number(double value) {
  std::string out;
  append_number(out, value);
  return out;
}

std::string short_number(double value, int digits) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.*g", digits, value);
  return buffer;
}

std::string join_numbers(const Eigen::VectorXd& values, const char* separator) {
  std::string out;
  for (Eigen::Index i = 0; i < values.size(); ++i) {
    if (i > 0) out += separator;
    out += short_number(values[i]);
  }
  return out;
}

std::string trajectory_csv(const Trajectory& trajectory) {
  const Eigen::Index dofs = trajectory.position.cols();
  std::string out = "t,phase,s,sdot";
  for (const char* prefix : {"pos_", "vel_", "acc_"}) {
    for (Eigen::Index j = 1; j <= dofs; ++j) out += "," + std::string(prefix) + std::to_string(j);
  }
  out += "\n";
  out.reserve(out.size() + static_cast<std::size_t>(trajectory.samples()) *
                               static_cast<std::size_t>(4 + 3 * dofs) * 24);
  for (int k = 0; k < trajectory.samples(); ++k) {
    append_number(out, trajectory.time[k]);
    for (const double value : {trajectory.phase[k], trajectory.arc_length[k],
                               trajectory.arc_speed[k]}) {
      out += ',';
      append_number(out, value);
    }
    for (const Eigen::MatrixXd* block :
         {&trajectory.position, &trajectory.velocity, &trajectory.acceleration}) {
      for (Eigen::Index j = 0; j < dofs; ++j) {
        out += ',';
        append_number(out, (*block)(k, j));
      }
    }
    out += '\n';
  }
  return out;
}

std::string file_stem(const std::string& path) {
  const auto slash = path.find_last_of('/');
  std::string base = slash == std::string::npos ? path : path.substr(slash + 1);
  const auto dot = base.find_last_of('.');
  if (dot != std::string::npos && dot > 0) base.erase(dot);
  return base;
}

double polyline_length(const Demonstration& demo) {
  double length = 0.0;
  for (int k = 1; k < demo.samples(); ++k) {
    length += (demo.positions.row(k) - demo.positions.row(k - 1)).norm();
  }
  return length;
}

}  // namespace aldmp::cli
