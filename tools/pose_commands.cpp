// The shell tool's pose support (pose_commands.hpp).
#include "pose_commands.hpp"

#include <cmath>
#include <fstream>
#include <iostream>
#include <sstream>

#include "aldmp/envelope.hpp"
#include "aldmp/error.hpp"
#include "aldmp/quaternion.hpp"
#include "cli_common.hpp"

namespace aldmp::cli {
namespace {

std::vector<std::string> header_of(const std::string& path) {
  std::ifstream file(path);
  std::string line;
  while (std::getline(file, line)) {
    const auto first = line.find_first_not_of(" \t\r");
    if (first == std::string::npos || line[first] == '#') continue;
    std::vector<std::string> cells;
    std::stringstream row(line);
    std::string cell;
    while (std::getline(row, cell, ',')) {
      const auto a = cell.find_first_not_of(" \t\r");
      const auto b = cell.find_last_not_of(" \t\r");
      cells.push_back(a == std::string::npos ? "" : cell.substr(a, b - a + 1));
    }
    return cells;
  }
  return {};
}

Pose pose_option(const Arguments& args, const char* name) {
  const auto values = args.reals(name, bounds::kMaxPosition);
  if (values->size() != 7) {
    throw UsageError(std::string("option ") + name +
                     ": a pose is 7 values x,y,z,qw,qx,qy,qz, got " +
                     std::to_string(values->size()));
  }
  Pose pose;
  pose.position = values->head<3>();
  pose.orientation = Eigen::Quaterniond((*values)[3], (*values)[4], (*values)[5], (*values)[6]);
  const double norm = pose.orientation.norm();
  if (!(std::abs(norm - 1.0) <= kQuaternionNormTolerance)) {
    throw UsageError(std::string("option ") + name + ": quaternion norm " + short_number(norm) +
                     " is not 1 (qw,qx,qy,qz)");
  }
  pose.orientation.coeffs() /= norm;
  return pose;
}

void append_row(std::string& out, std::initializer_list<double> values) {
  bool first = true;
  for (double v : values) {
    if (!first) out += ',';
    append_number(out, v);
    first = false;
  }
  out += '\n';
}

}  // namespace

bool has_pose_columns(const std::string& path) {
  const std::vector<std::string> header = header_of(path);
  for (const auto& name : default_pose_columns()) {
    if (std::find(header.begin(), header.end(), name) == header.end()) return false;
  }
  return true;
}

PoseDemonstration read_pose_input(const std::string& path, const Arguments& args) {
  std::vector<std::string> columns;
  if (auto names = args.names("--columns")) {
    if (names->size() != 8) {
      throw UsageError(
          "option --columns: a pose CSV takes 8 names (time, x, y, z, qw, qx, qy, qz), got " +
          std::to_string(names->size()));
    }
    columns = std::move(*names);
  }
  if (args.has("--time-column"))
    throw UsageError("option --time-column: with poses the time column is the first of --columns");
  double time_scale = 1.0;
  if (const auto scale = args.bounded("--time-scale", bounds::kMinTimeScale, bounds::kMaxTimeScale))
    time_scale = *scale;
  return read_pose_csv(path, columns, time_scale);
}

PoseRolloutOptions pose_rollout_options(const Arguments& args) {
  // The joint-space reader parses rate, speed scale, integrator and max time (and their bounds);
  // start and goal are poses here.
  PoseRolloutOptions options;
  if (args.has("--start")) options.start = pose_option(args, "--start");
  if (args.has("--goal")) options.goal = pose_option(args, "--goal");
  const RolloutOptions joint = rollout_options(args);
  options.stepper.stepper = joint.stepper;
  options.speed_scale = joint.speed_scale;
  options.max_time = joint.max_time;
  return options;
}

PoseRollout checked_pose_rollout(const PosePrimitive& primitive, const PoseRolloutOptions& options,
                                 const std::string& input) {
  check_plausible(primitive.chart_primitive(), input);
  const double max_time =
      options.max_time.value_or(3.0 * primitive.duration() / options.speed_scale + 1.0);
  if (max_time / options.stepper.stepper.period > bounds::kMaxRolloutSamples) {
    throw Error(input + ": the rollout would take " +
                short_number(max_time / options.stepper.stepper.period) + " samples (more than " +
                short_number(bounds::kMaxRolloutSamples) + "); lower --max-time or --rate");
  }
  PoseRollout run;
  try {
    run = rollout_pose(primitive, options);
  } catch (const Error& e) {
    throw Error(input + ": " + e.what());
  }
  for (int k = 0; k < run.samples(); ++k) {
    if (!run.position.row(k).allFinite() || !run.angular_velocity.row(k).allFinite() ||
        !run.orientation[static_cast<std::size_t>(k)].coeffs().allFinite()) {
      throw Error(input + ": the rollout is not finite at t = " + short_number(run.time[k]) + " s");
    }
  }
  return run;
}

std::string pose_trajectory_csv(const PoseRollout& run) {
  std::string out = "t,x,y,z,qw,qx,qy,qz,vx,vy,vz,wx,wy,wz,ax,ay,az,awx,awy,awz,phase,s,sdot\n";
  for (int k = 0; k < run.samples(); ++k) {
    const Eigen::Quaterniond& q = run.orientation[static_cast<std::size_t>(k)];
    const auto p = run.position.row(k), v = run.linear_velocity.row(k),
               w = run.angular_velocity.row(k);
    const auto a = run.linear_acceleration.row(k), aw = run.angular_acceleration.row(k);
    append_row(out, {run.time[k],
                     p[0],
                     p[1],
                     p[2],
                     q.w(),
                     q.x(),
                     q.y(),
                     q.z(),
                     v[0],
                     v[1],
                     v[2],
                     w[0],
                     w[1],
                     w[2],
                     a[0],
                     a[1],
                     a[2],
                     aw[0],
                     aw[1],
                     aw[2],
                     run.phase[k],
                     run.arc_length[k],
                     run.arc_speed[k]});
  }
  return out;
}

std::string pose_demonstration_csv(const PoseDemonstration& demo) {
  std::string out = "t,x,y,z,qw,qx,qy,qz\n";
  for (int k = 0; k < demo.samples(); ++k) {
    const Pose& pose = demo.poses[static_cast<std::size_t>(k)];
    const Eigen::Quaterniond& q = pose.orientation;
    append_row(out, {demo.time[k] - demo.time[0], pose.position.x(), pose.position.y(),
                     pose.position.z(), q.w(), q.x(), q.y(), q.z()});
  }
  return out;
}

int inspect_pose(const PosePrimitive& primitive, const std::string& input) {
  MotionEnvelope envelope;
  try {
    envelope = motion_envelope(primitive.chart_primitive());
  } catch (const Error& e) {
    throw Error(input + ": " + e.what());
  }
  check_plausible(primitive.chart_primitive(), envelope, input);
  const PosePrimitiveData& d = primitive.data();
  const auto pose_text = [](const Pose& pose) {
    const Eigen::Quaterniond& q = pose.orientation;
    return "position " + join_numbers(pose.position) + ", orientation (w, x, y, z) " +
           join_numbers(Eigen::Vector4d(q.w(), q.x(), q.y(), q.z()));
  };
  std::cout << "file:      " << input << " (valid)\n"
            << "space:     pose (position x, y, z; orientation a unit quaternion)\n"
            << "name:      " << d.name << "\n"
            << "kind:      " << to_string(d.kind) << "\n"
            << "basis:     N = " << primitive.basis_count() << "\n"
            << "gains:     alpha_z = " << short_number(d.gains.alpha_z)
            << ", beta_z = " << short_number(d.gains.beta_z)
            << ", alpha_x = " << short_number(d.gains.alpha_x) << "\n"
            << "duration:  T = " << short_number(d.duration) << " s\n";
  if (d.kind == Kind::kAlDmp) {
    std::cout << "length:    L = " << short_number(d.length)
              << " (angular scale rho = " << short_number(d.angular_scale) << " per rad), timing "
              << to_string(d.timing)
              << (d.timing == Timing::kTimePhase
                      ? " (N_t = " + std::to_string(d.speed_weights.size()) + ")"
                      : std::string())
              << "\n";
  }
  std::cout << "start:     " << pose_text(d.start) << "\n"
            << "goal:      " << pose_text(d.goal) << "\n"
            << "rotation:  "
            << short_number(angle_between(d.start.orientation, d.goal.orientation) * 180.0 / M_PI,
                            4)
            << " deg from start to goal\n"
            << "|w|:       position " << short_number(d.weights.topRows(3).norm())
            << ", orientation " << short_number(d.weights.bottomRows(3).norm()) << "\n";
  std::cout << "envelope:  rollout at speed 1, path completed at t = "
            << short_number(envelope.duration) << " s\n";
  const char* names[6] = {"x", "y", "z", "rx", "ry", "rz"};
  for (int j = 0; j < 6; ++j) {
    std::cout << "  " << names[j] << (j < 3 ? ":  " : ": ") << "["
              << short_number(envelope.position_min[j]) << ", "
              << short_number(envelope.position_max[j]) << "], peak |v| "
              << short_number(envelope.velocity_peak[j]) << " /s, peak |a| "
              << short_number(envelope.acceleration_peak[j]) << " /s^2"
              << (j >= 3 ? " (chart rotation vector, rad)" : "") << "\n";
  }
  return 0;
}

}  // namespace aldmp::cli
