#include "aldmp/executive/daemon_config.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <sstream>

#include <yaml-cpp/yaml.h>

#include "aldmp/envelope.hpp"
#include "aldmp/error.hpp"
#include "aldmp/pose_io.hpp"
#include "aldmp/primitive_io.hpp"
#include "yaml_values.hpp"

namespace aldmp {
namespace {

namespace fs = std::filesystem;

// One mapping of the document, strict: every key must be handled, unknown keys are errors.
class Section : public detail::YamlValues {
 public:
  Section(const YAML::Node& node, std::string path, const std::string& source,
          std::map<std::string, std::string>* origins)
      : YamlValues(source), node_(node), path_(std::move(path)), origins_(origins) {
    if (!path_.empty()) record(node_, path_);
    if (!node_.IsMap()) fail(node_, path_.empty() ? "document" : path_, "expected a mapping");
  }

  std::string key_path(const std::string& key) const {
    return path_.empty() ? key : path_ + "." + key;
  }

  // Calls `read(value node, key path)` for `key` if present (and not null).
  void with(const std::string& key,
            const std::function<void(const YAML::Node&, const std::string&)>& read) {
    known_.push_back(key);
    const YAML::Node child = node_[key];
    if (child.IsDefined() && !child.IsNull()) {
      record(child, key_path(key));
      read(child, key_path(key));
    }
  }

  // Where `node` is, for messages about its value that only loading can find.
  void record(const YAML::Node& node, const std::string& key) const {
    if (node.IsDefined() && node.Mark().line >= 0) {
      (*origins_)[key] = source() + ":" + std::to_string(node.Mark().line + 1);
    }
  }

  Section section(const std::string& key) {
    known_.push_back(key);
    const YAML::Node child = node_[key];
    if (!child.IsDefined() || child.IsNull()) {
      return Section(YAML::Node(YAML::NodeType::Map), key_path(key), source(), origins_);
    }
    return Section(child, key_path(key), source(), origins_);
  }

  // After all keys were declared: any other key is a typo or unsupported.
  void finish() const {
    for (const auto& item : node_) {
      if (!item.first.IsScalar())
        fail(item.first, path_.empty() ? "document" : path_, "a key must be a plain name");
      const std::string key = item.first.Scalar();
      if (std::find(known_.begin(), known_.end(), key) == known_.end()) {
        std::string known;
        for (const std::string& k : known_) known += (known.empty() ? "" : ", ") + k;
        fail(item.first, key_path(key), "unknown key (known here: " + known + ")");
      }
    }
  }

  double positive(const YAML::Node& node, const std::string& key) const {
    const double value = real(node, key);
    if (!(value > 0.0)) fail(node, key, "must be > 0, got " + node.Scalar());
    return value;
  }

  double non_negative(const YAML::Node& node, const std::string& key) const {
    const double value = real(node, key);
    if (!(value >= 0.0)) fail(node, key, "must be >= 0, got " + node.Scalar());
    return value;
  }

  bool boolean(const YAML::Node& node, const std::string& key) const {
    if (!node.IsScalar()) fail(node, key, "expected true or false");
    try {
      return node.as<bool>();
    } catch (const YAML::Exception&) {
      fail(node, key, "'" + node.Scalar() + "' is not true or false");
    }
  }

  std::string choice(const YAML::Node& node, const std::string& key,
                     const std::vector<std::string>& options) const {
    const std::string value = text(node, key);
    if (std::find(options.begin(), options.end(), value) == options.end()) {
      std::string known;
      for (const std::string& o : options) known += (known.empty() ? "" : ", ") + o;
      fail(node, key, "'" + value + "' is not one of " + known);
    }
    return value;
  }

  std::vector<std::string> texts(const YAML::Node& node, const std::string& key) const {
    std::vector<std::string> values;
    if (node.IsScalar()) return {node.Scalar()};
    if (!node.IsSequence()) fail(node, key, "expected a file name or a list of them");
    for (std::size_t i = 0; i < node.size(); ++i) {
      values.push_back(text(node[i], key + "[" + std::to_string(i) + "]"));
    }
    return values;
  }

 private:
  YAML::Node node_;
  std::string path_;
  std::vector<std::string> known_;
  std::map<std::string, std::string>* origins_;
};

std::string channel_name(const Section& section, const YAML::Node& node, const std::string& key) {
  const std::string name = section.text(node, key);
  if (name.empty() || name.find_first_of(" \t\n") != std::string::npos) {
    section.fail(node, key, "a channel name must be non-empty, without spaces");
  }
  return name;
}

// Command authentication (docs/daemon.md, "Authenticated commands"): the key file is read by
// aldmpd (its mode and format checked there), not here.
void read_auth(Section& top, DaemonConfig& config, const std::string& base_directory) {
  Section auth = top.section("auth");
  auth.with("key_file", [&](const YAML::Node& n, const std::string& k) {
    const fs::path p(auth.text(n, k));
    if (p.empty()) auth.fail(n, k, "an empty file name (leave the key out for no authentication)");
    config.auth.key_file = p.is_absolute() || base_directory.empty()
                               ? p.string()
                               : (fs::path(base_directory) / p).lexically_normal().string();
  });
  auth.with("require_for_halts", [&](const YAML::Node& n, const std::string& k) {
    config.auth.require_for_halts = auth.boolean(n, k);
  });
  auth.finish();
}

// The keys of the run: rate, files, timing, integrator.
void read_run(Section& top, DaemonConfig& config, const std::string& base_directory) {
  top.with("rate", [&](const YAML::Node& n, const std::string& k) {
    config.executive.rate = top.positive(n, k);
    if (config.executive.rate > 1e5) top.fail(n, k, "at most 100000 Hz, got " + n.Scalar());
  });
  top.with("lcm_url",
           [&](const YAML::Node& n, const std::string& k) { config.lcm_url = top.text(n, k); });
  top.with("status_rate", [&](const YAML::Node& n, const std::string& k) {
    config.status_rate = top.positive(n, k);
    if (config.status_rate > 1000.0) top.fail(n, k, "at most 1000 Hz, got " + n.Scalar());
  });
  top.with("primitives", [&](const YAML::Node& n, const std::string& k) {
    for (const std::string& path : top.texts(n, k)) {
      const std::string item = k + "[" + std::to_string(config.primitives.size()) + "]";
      top.record(n.IsSequence() ? n[config.primitives.size()] : n, item);
      const fs::path p(path);
      config.primitives.push_back(p.is_absolute() || base_directory.empty()
                                      ? path
                                      : (fs::path(base_directory) / p).lexically_normal().string());
    }
  });
  top.with("library", [&](const YAML::Node& n, const std::string& k) {
    const fs::path p(top.text(n, k));
    config.library = p.is_absolute() || base_directory.empty()
                         ? p.string()
                         : (fs::path(base_directory) / p).lexically_normal().string();
  });
  top.with("library_speed_from", [&](const YAML::Node& n, const std::string& k) {
    config.library_speed_from = top.integer(n, k, 0, 1000000);
  });
  top.with("initial_position", [&](const YAML::Node& n, const std::string& k) {
    config.executive.initial_position = top.reals(n, k);
  });
  top.with("max_catch_up_ticks", [&](const YAML::Node& n, const std::string& k) {
    config.executive.max_catch_up_ticks = top.integer(n, k, 1, 1000000);
  });
  top.with("timing_window", [&](const YAML::Node& n, const std::string& k) {
    config.executive.timing_window = top.integer(n, k, 1, 10000000);
  });
  top.with("driver", [&](const YAML::Node& n, const std::string& k) {
    const std::string name = top.choice(n, k, {"aldmp", "iiwa", "panda"});
    config.driver.kind = driver_from_string(name, k);
  });
  top.with("driver_clock", [&](const YAML::Node& n, const std::string& k) {
    config.driver.own_clock = top.choice(n, k, {"driver", "own"}) == "own";
  });
  top.with("integrator", [&](const YAML::Node& n, const std::string& k) {
    config.executive.stepper.integrator =
        top.choice(n, k, {"erk", "cvode"}) == "erk" ? Integrator::kErk : Integrator::kCvode;
  });
}

// Who the setpoints are for: the channel prefix, the robot id and the joint names.
void read_identity(Section& top, DaemonConfig& config) {
  top.with("channel_prefix", [&](const YAML::Node& n, const std::string& k) {
    config.channel_prefix = top.text(n, k);
    if (config.channel_prefix.find_first_of(" \t\n") != std::string::npos ||
        config.channel_prefix.size() > 64) {
      top.fail(n, k, "a prefix must be at most 64 characters, without spaces");
    }
  });
  top.with("robot_id", [&](const YAML::Node& n, const std::string& k) {
    config.identity.robot_id = top.text(n, k);
    if (config.identity.robot_id.size() > 64) top.fail(n, k, "at most 64 characters");
  });
  top.with("joint_names", [&](const YAML::Node& n, const std::string& k) {
    if (!n.IsSequence()) top.fail(n, k, "expected a list of names, one per degree of freedom");
    for (std::size_t i = 0; i < n.size(); ++i) {
      const std::string key = k + "[" + std::to_string(i) + "]";
      const std::string name = top.text(n[i], key);
      if (name.empty() || name.size() > 64) top.fail(n[i], key, "a name of 1 to 64 characters");
      config.identity.joint_names.push_back(name);
    }
  });
}

// Pose mode (docs/daemon.md, "Pose mode"): the frames and the pose limits.
void read_pose(Section& top, DaemonConfig& config) {
  const auto frame = [&](std::string& out, const YAML::Node& n, const std::string& k) {
    out = top.text(n, k);
    if (out.empty() || out.size() > 64) top.fail(n, k, "a frame name of 1 to 64 characters");
  };
  top.with("frame_id",
           [&](const YAML::Node& n, const std::string& k) { frame(config.frames.frame_id, n, k); });
  top.with("child_frame_id", [&](const YAML::Node& n, const std::string& k) {
    frame(config.frames.child_frame_id, n, k);
  });
  Section pose_limits = top.section("pose_limits");
  PoseLimits& pl = config.pose_limits;
  pose_limits.with("linear_velocity", [&](const YAML::Node& n, const std::string& k) {
    pl.linear_velocity = pose_limits.non_negative(n, k);
  });
  pose_limits.with("linear_acceleration", [&](const YAML::Node& n, const std::string& k) {
    pl.linear_acceleration = pose_limits.non_negative(n, k);
  });
  pose_limits.with("angular_velocity", [&](const YAML::Node& n, const std::string& k) {
    pl.angular_velocity = pose_limits.non_negative(n, k);
  });
  pose_limits.with("angular_acceleration", [&](const YAML::Node& n, const std::string& k) {
    pl.angular_acceleration = pose_limits.non_negative(n, k);
  });
  pose_limits.with("linear_jerk", [&](const YAML::Node& n, const std::string& k) {
    pl.linear_jerk = pose_limits.non_negative(n, k);
  });
  pose_limits.with("angular_jerk", [&](const YAML::Node& n, const std::string& k) {
    pl.angular_jerk = pose_limits.non_negative(n, k);
  });
  const auto corner = [&](std::array<double, 3>& out) {
    return [&](const YAML::Node& n, const std::string& k) {
      const Eigen::VectorXd values = pose_limits.reals(n, k);
      if (values.size() != 3) {
        throw Error(k + ": three values (x, y, z) [m], got " + std::to_string(values.size()));
      }
      for (int i = 0; i < 3; ++i) out[static_cast<std::size_t>(i)] = values[i];
    };
  };
  pose_limits.with("workspace_min", corner(pl.workspace_min));
  pose_limits.with("workspace_max", corner(pl.workspace_max));
  pose_limits.finish();
}

// The robot loop, checked as a whole; its errors name the line of `robot:`.
void read_robot(Section& top, const YAML::Node& document, DaemonConfig& config,
                const std::string& source) {
  Section robot = top.section("robot");
  RobotLoopOptions& rl = config.executive.robot;
  robot.with("state",
             [&](const YAML::Node& n, const std::string& k) { rl.enabled = robot.boolean(n, k); });
  robot.with("state_timeout", [&](const YAML::Node& n, const std::string& k) {
    rl.state_timeout = robot.non_negative(n, k);
  });
  robot.with("error_filter_time", [&](const YAML::Node& n, const std::string& k) {
    rl.error_filter_time = robot.non_negative(n, k);
  });
  robot.with("commander_timeout", [&](const YAML::Node& n, const std::string& k) {
    rl.commander_timeout = robot.non_negative(n, k);
  });
  robot.with("start_guard", [&](const YAML::Node& n, const std::string& k) {
    rl.start_guard = robot.non_negative(n, k);
  });
  Section torque = robot.section("torque");
  torque.with("slow_from", [&](const YAML::Node& n, const std::string& k) {
    rl.torque_slow_from = torque.non_negative(n, k);
  });
  torque.with("halt_at", [&](const YAML::Node& n, const std::string& k) {
    rl.torque_halt_at = torque.positive(n, k);
  });
  torque.finish();
  Section tracking = robot.section("tracking");
  tracking.with("slow_from", [&](const YAML::Node& n, const std::string& k) {
    rl.slow_from = tracking.non_negative(n, k);
  });
  tracking.with("halt_at", [&](const YAML::Node& n, const std::string& k) {
    rl.halt_at = tracking.positive(n, k);
  });
  tracking.with("pause_beyond", [&](const YAML::Node& n, const std::string& k) {
    rl.pause_beyond = tracking.positive(n, k);
  });
  tracking.with("stop_beyond", [&](const YAML::Node& n, const std::string& k) {
    rl.stop_beyond = tracking.positive(n, k);
  });
  tracking.finish();
  robot.finish();
  const YAML::Node robot_node = document["robot"];
  try {
    validate(rl, source);
  } catch (const Error& e) {
    const int line = robot_node.IsDefined() ? robot_node.Mark().line + 1 : 0;
    const std::string message = e.what();
    throw Error(line > 0 ? source + ":" + std::to_string(line) + message.substr(source.size())
                         : message);
  }
}

void read_channels(Section& top, DaemonConfig& config) {
  Section channels = top.section("channels");
  channels.with("setpoint", [&](const YAML::Node& n, const std::string& k) {
    config.channels.setpoint = channel_name(channels, n, k);
  });
  channels.with("status", [&](const YAML::Node& n, const std::string& k) {
    config.channels.status = channel_name(channels, n, k);
  });
  channels.with("target", [&](const YAML::Node& n, const std::string& k) {
    config.channels.target = channel_name(channels, n, k);
  });
  channels.with("phase", [&](const YAML::Node& n, const std::string& k) {
    config.channels.phase = channel_name(channels, n, k);
  });
  channels.with("robot_state", [&](const YAML::Node& n, const std::string& k) {
    config.channels.robot_state = channel_name(channels, n, k);
  });
  channels.with("pose_setpoint", [&](const YAML::Node& n, const std::string& k) {
    config.channels.pose_setpoint = channel_name(channels, n, k);
  });
  channels.with("pose_target", [&](const YAML::Node& n, const std::string& k) {
    config.channels.pose_target = channel_name(channels, n, k);
  });
  channels.with("driver_status", [&](const YAML::Node& n, const std::string& k) {
    config.channels.driver_status = channel_name(channels, n, k);
  });
  channels.with("driver_command", [&](const YAML::Node& n, const std::string& k) {
    config.channels.driver_command = channel_name(channels, n, k);
  });
  channels.finish();
}

void read_stepper(Section& top, DaemonConfig& config) {
  Section stepper = top.section("stepper");
  StepperOptions& so = config.executive.stepper;
  stepper.with("erk_order", [&](const YAML::Node& n, const std::string& k) {
    so.erk_order = stepper.integer(n, k, 2, 8);
  });
  stepper.with("cvode_relative_tolerance", [&](const YAML::Node& n, const std::string& k) {
    so.cvode_relative_tolerance = stepper.positive(n, k);
  });
  stepper.with("cvode_absolute_tolerance", [&](const YAML::Node& n, const std::string& k) {
    so.cvode_absolute_tolerance = stepper.positive(n, k);
  });
  stepper.with("acceleration", [&](const YAML::Node& n, const std::string& k) {
    so.acceleration = stepper.choice(n, k, {"chain_rule", "fitted_profile"}) == "chain_rule"
                          ? AccelerationSource::kChainRule
                          : AccelerationSource::kFittedProfile;
  });
  stepper.with("start_ramp_time", [&](const YAML::Node& n, const std::string& k) {
    so.start_ramp_time = stepper.non_negative(n, k);
  });
  stepper.with("speed_ramp_time", [&](const YAML::Node& n, const std::string& k) {
    so.speed_ramp_time = stepper.non_negative(n, k);
  });
  stepper.with("goal_time_constant", [&](const YAML::Node& n, const std::string& k) {
    so.goal_time_constant = stepper.non_negative(n, k);
  });
  stepper.with("finish_tolerance", [&](const YAML::Node& n, const std::string& k) {
    so.finish_tolerance = stepper.positive(n, k);
  });
  stepper.finish();
}

void read_realtime(Section& top, DaemonConfig& config) {
  Section realtime = top.section("realtime");
  RealtimeOptions& ro = config.realtime;
  realtime.with("scheduling", [&](const YAML::Node& n, const std::string& k) {
    ro.fifo = realtime.choice(n, k, {"fifo", "other"}) == "fifo";
  });
  realtime.with("priority", [&](const YAML::Node& n, const std::string& k) {
    ro.priority = realtime.integer(n, k, 1, 99);
  });
  realtime.with("cpu", [&](const YAML::Node& n, const std::string& k) {
    ro.cpu = realtime.integer(n, k, -1, 4095);
  });
  realtime.with("lock_memory", [&](const YAML::Node& n, const std::string& k) {
    ro.lock_memory = realtime.boolean(n, k);
  });
  realtime.with("enforce", [&](const YAML::Node& n, const std::string& k) {
    ro.enforce = realtime.boolean(n, k);
  });
  realtime.finish();
}

void read_limits(Section& top, DaemonConfig& config) {
  Section limits = top.section("limits");
  Limits& lo = config.executive.limits;
  limits.with("position_min", [&](const YAML::Node& n, const std::string& k) {
    lo.position_min = limits.reals(n, k);
  });
  limits.with("position_max", [&](const YAML::Node& n, const std::string& k) {
    lo.position_max = limits.reals(n, k);
  });
  limits.with("velocity",
              [&](const YAML::Node& n, const std::string& k) { lo.velocity = limits.reals(n, k); });
  limits.with("acceleration", [&](const YAML::Node& n, const std::string& k) {
    lo.acceleration = limits.reals(n, k);
  });
  limits.with("jerk",
              [&](const YAML::Node& n, const std::string& k) { lo.jerk = limits.reals(n, k); });
  limits.with("max_speed_scale", [&](const YAML::Node& n, const std::string& k) {
    lo.max_speed_scale = limits.positive(n, k);
    if (lo.max_speed_scale > 100.0) limits.fail(n, k, "at most 100, got " + n.Scalar());
  });
  limits.with("derived_factor", [&](const YAML::Node& n, const std::string& k) {
    lo.derived_factor = limits.positive(n, k);
    if (lo.derived_factor < 1.0 || lo.derived_factor > 100.0) {
      limits.fail(n, k, "must be in [1, 100], got " + n.Scalar());
    }
  });
  limits.with("margin", [&](const YAML::Node& n, const std::string& k) {
    lo.margin = limits.positive(n, k);
    if (lo.margin > 1.0) limits.fail(n, k, "must be in (0, 1], got " + n.Scalar());
  });
  limits.finish();
}

// The limits' sizes against each other here; against the primitives once they are loaded.
void check_limit_sizes(const DaemonConfig& config) {
  const Limits& lo = config.executive.limits;
  const std::vector<std::pair<const char*, const Eigen::VectorXd*>> vectors = {
      {"position_min", &lo.position_min},
      {"position_max", &lo.position_max},
      {"velocity", &lo.velocity},
      {"acceleration", &lo.acceleration},
      {"jerk", &lo.jerk}};
  Eigen::Index size = 0;
  for (const auto& [name, vector] : vectors) {
    if (vector->size() == 0) continue;
    if (size != 0 && vector->size() != size) {
      throw Error(config.at(std::string("limits.") + name) + ": limits." + name + ": has " +
                  std::to_string(vector->size()) + " values, the other limits " +
                  std::to_string(size));
    }
    size = vector->size();
  }
  validate(lo, static_cast<int>(size), config.at("limits"));
}

}  // namespace

DaemonConfig daemon_config_from_yaml(const std::string& text, const std::string& source,
                                     const std::string& base_directory) {
  DaemonConfig config;
  config.source = source;
  YAML::Node document;
  try {
    document = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw Error(source + ":" + std::to_string(e.mark.line + 1) + ": not valid YAML: " + e.msg);
  }
  if (document.IsNull()) return config;  // an empty file: the defaults
  Section top(document, "", config.source, &config.origins);
  read_run(top, config, base_directory);
  read_identity(top, config);
  read_pose(top, config);
  read_robot(top, document, config, source);
  read_channels(top, config);
  read_stepper(top, config);
  read_realtime(top, config);
  read_limits(top, config);
  read_auth(top, config, base_directory);
  check_limit_sizes(config);
  top.finish();
  return config;
}

DaemonConfig load_daemon_config(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw Error(path + ": cannot open the configuration file");
  std::stringstream text;
  text << in.rdbuf();
  const fs::path directory = fs::path(path).parent_path();
  return daemon_config_from_yaml(text.str(), path, directory.string());
}

namespace {
// Calls load(file) for each file of `paths` (folders: their *.yaml files in name order).
void for_each_primitive_file(const std::vector<std::string>& paths,
                             const std::vector<std::string>& origins,
                             const std::function<void(const std::string&)>& load) {
  for (std::size_t i = 0; i < paths.size(); ++i) try {
      const std::string& path = paths[i];
      std::error_code error;
      if (fs::is_directory(path, error)) {
        std::vector<std::string> files;
        for (const auto& entry : fs::directory_iterator(path)) {
          const std::string extension = entry.path().extension().string();
          if (entry.is_regular_file() && (extension == ".yaml" || extension == ".yml")) {
            files.push_back(entry.path().string());
          }
        }
        if (files.empty()) throw Error(path + ": no primitive files (*.yaml) in this folder");
        std::sort(files.begin(), files.end());
        for (const std::string& file : files) load(file);
      } else if (fs::exists(path, error)) {
        load(path);
      } else {
        throw Error(path + ": no such primitive file or folder");
      }
    } catch (const Error& e) {  // a path from the configuration: where it was written, first
      if (i >= origins.size() || origins[i].empty()) throw;
      throw Error(origins[i] + ": " + e.what());
    }
}
}  // namespace

std::vector<Primitive> load_primitives(const std::vector<std::string>& paths,
                                       const std::vector<std::string>& origins) {
  std::vector<Primitive> primitives;
  for_each_primitive_file(paths, origins, [&](const std::string& file) {
    primitives.push_back(load_primitive(file));
    check_plausible(primitives.back(), file);
  });
  return primitives;
}

LoadedPrimitives load_any_primitives(const std::vector<std::string>& paths,
                                     const std::vector<std::string>& origins) {
  LoadedPrimitives loaded;
  std::string first;
  for_each_primitive_file(paths, origins, [&](const std::string& file) {
    AnyPrimitive any = load_any_primitive(file);
    const bool pose = std::holds_alternative<PosePrimitive>(any);
    if (first.empty()) first = file;
    if ((pose && !loaded.joint.empty()) || (!pose && !loaded.pose.empty())) {
      throw Error(file + ": a " + std::string(pose ? "pose" : "joint-space") + " primitive, but " +
                  first + " is a " + (pose ? "joint-space" : "pose") +
                  " one (one daemon runs one kind)");
    }
    if (pose) {
      loaded.pose.push_back(std::get<PosePrimitive>(std::move(any)));
      check_plausible(loaded.pose.back().chart_primitive(), file);
    } else {
      loaded.joint.push_back(std::get<Primitive>(std::move(any)));
      check_plausible(loaded.joint.back(), file);
    }
  });
  return loaded;
}

void check_channel_names(const DaemonConfig& config) {
  const Channels& c = config.channels;
  const std::pair<const char*, const std::string*> named[] = {
      {"setpoint", &c.setpoint},
      {"status", &c.status},
      {"target", &c.target},
      {"phase", &c.phase},
      {"robot_state", &c.robot_state},
      {"pose_setpoint", &c.pose_setpoint},
      {"pose_target", &c.pose_target},
      {"driver_status", &c.driver_status},
      {"driver_command", &c.driver_command}};
  for (const auto& [key, name] : named) {
    if (name->size() <= kMaxChannelNameBytes) continue;
    const std::string channel_key = std::string("channels.") + key;
    const std::string where = config.origins.count(channel_key) != 0 ? config.at(channel_key) + ": "
                              : config.origins.count("channel_prefix") != 0
                                  ? config.at("channel_prefix") + ": "
                                  : std::string();
    throw LcmLimitError(where + channel_key + ": the channel name '" + *name + "' is " +
                        std::to_string(name->size()) + " bytes" +
                        (config.channel_prefix.empty()
                             ? std::string()
                             : " with channel_prefix '" + config.channel_prefix + "' (" +
                                   std::to_string(config.channel_prefix.size()) + " bytes)") +
                        "; LCM allows at most " + std::to_string(kMaxChannelNameBytes) + " bytes");
  }
}

Driver driver_from_string(const std::string& text, const std::string& where) {
  for (const Driver d : {Driver::kAldmp, Driver::kIiwa, Driver::kPanda}) {
    if (text == to_string(d)) return d;
  }
  throw Error(where + ": '" + text + "' is not a driver (aldmp, iiwa or panda)");
}

void apply_driver(DaemonConfig& config) {
  Channels& c = config.channels;
  const Driver kind = config.driver.kind;
  if (kind == Driver::kAldmp) {
    c.driver_status.clear();
    c.driver_command.clear();
    return;
  }
  RobotLoopOptions& robot = config.executive.robot;
  if (config.origins.count("robot.state") != 0 && !robot.enabled) {
    throw Error(config.at("robot.state") + ": robot.state: false, but driver " + to_string(kind) +
                " runs with the robot in the loop (its status is the measured state)");
  }
  robot.enabled = true;
  const bool iiwa = kind == Driver::kIiwa;
  if (config.origins.count("rate") == 0) config.executive.rate = iiwa ? kIiwaRate : kPandaRate;
  if (config.origins.count("robot.start_guard") == 0)
    robot.start_guard = iiwa ? kIiwaStartGuard : 0.0;
  if (config.origins.count("channels.driver_status") == 0)
    c.driver_status = iiwa ? "IIWA_STATUS" : "PANDA_STATUS";
  if (config.origins.count("channels.driver_command") == 0)
    c.driver_command = iiwa ? "IIWA_COMMAND" : "PANDA_COMMAND";
}

void check_driver_dofs(const DaemonConfig& config, bool pose, int dofs) {
  const Driver kind = config.driver.kind;
  if (kind == Driver::kAldmp) return;
  const std::string where =
      config.origins.count("driver") != 0 ? config.at("driver") + ": driver " : "driver ";
  if (pose) {
    throw Error(where + to_string(kind) +
                ": pose primitives are not supported with a joint-position driver");
  }
  if (kind == Driver::kPanda && dofs != 7) {
    throw Error(where + "panda: the Panda has 7 joints, the primitives have " +
                std::to_string(dofs) + " degrees of freedom");
  }
}

}  // namespace aldmp
