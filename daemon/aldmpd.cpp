// aldmpd: the fixed-rate real-time executive of aldmp over LCM (docs/daemon.md).
// This file is the thin part: command line, configuration, LCM, threads and real-time setup.
// The tick is aldmp::Executive, the LCM side aldmp::ExecutiveNode.
#include <pthread.h>
#include <signal.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <future>
#include <iostream>
#include <memory>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include <lcm/lcm-cpp.hpp>

#include "aldmp/error.hpp"
#include "aldmp/executive/daemon_config.hpp"
#include "aldmp/executive/driver_clock.hpp"
#include "aldmp/executive/executive.hpp"
#include "aldmp/executive/executive_node.hpp"
#include "aldmp/executive/lcm_url.hpp"
#include "aldmp/executive/pose_executive.hpp"
#include "aldmp/executive/pose_node.hpp"
#include "aldmp/executive/realtime.hpp"
#include "aldmp/executive/systemd_notify.hpp"
#include "aldmp/generalize.hpp"

namespace {

// The signals received (SIGINT, SIGTERM) and the last one: the first brakes to rest, the
// second exits at once.
std::atomic<int> g_signals{0};
std::atomic<int> g_last_signal{0};
static_assert(std::atomic<int>::is_always_lock_free, "set from a signal handler");

// A stalled transport can block the LCM loop that ends the run: after a second signal the
// process exits within 2 s whatever it waits for (async-signal-safe: write and _exit).
extern "C" void on_alarm(int) {
  static const char message[] =
      "aldmpd: second signal: the final status did not get out within 2 s; exiting now\n";
  const ssize_t written = write(2, message, sizeof message - 1);
  (void)written;
  _exit(0);
}

extern "C" void on_signal(int number) {
  g_last_signal.store(number);
  if (g_signals.fetch_add(1) == 1) alarm(2);
}

constexpr const char* kUsage =
    "usage: aldmpd [--config FILE] [--lcm-url URL] [--primitive FILE_OR_DIR]... [--library FILE]\n"
    "              [--robot-state] [--driver aldmp|iiwa|panda] [--channel-prefix PREFIX]\n"
    "              [--robot-id ID] [--auth-key FILE] [--check]\n"
    "\n"
    "The fixed-rate real-time executive of aldmp: loads fitted primitives, takes commands\n"
    "over LCM and publishes a position/velocity/acceleration setpoint every tick.\n"
    "\n"
    "  --config FILE          YAML configuration (config/aldmpd.yaml documents the keys)\n"
    "  --lcm-url URL          LCM URL, over the configuration (default: LCM's own,\n"
    "                         env LCM_DEFAULT_URL or udpm://239.255.76.67:7667?ttl=0)\n"
    "  --primitive FILE|DIR   a primitive file or a folder of them; repeatable; replaces\n"
    "                         the configuration's list. Pose primitives (space: pose) run\n"
    "                         in pose mode: lcmt_pose_setpoint on ALDMP_POSE_SETPOINT,\n"
    "                         lcmt_pose_target on ALDMP_POSE_TARGET (docs/daemon.md)\n"
    "  --library FILE         a library (docs/generalization.md): 'aldmp send start NAME\n"
    "                         --query Q' (NAME: the file's stem) generalizes it at Q\n"
    "  --robot-state          the robot in the loop (robot.state: true): no setpoint until a\n"
    "                         valid lcmt_robot_state arrives on ALDMP_ROBOT_STATE, then hold\n"
    "                         there; phase stopping, tracking tolerances, a stale-state stop\n"
    "                         (docs/daemon.md, \"Robot in the loop\")\n"
    "  --driver NAME          the robot driver beside aldmpd (driver): aldmp (lcmt_robot_state\n"
    "                         in, lcmt_setpoint out), or Drake's iiwa (drake-iiwa-driver:\n"
    "                         lcmt_iiwa_status on IIWA_STATUS, lcmt_iiwa_command on\n"
    "                         IIWA_COMMAND) or panda (drake-franka-driver: PANDA_STATUS,\n"
    "                         PANDA_COMMAND); the robot in the loop, one tick per status\n"
    "                         (docs/daemon.md, \"With a KUKA iiwa / Franka Panda driver\")\n"
    "  --channel-prefix P     P in front of every channel name (channel_prefix), e.g. ROBOT1_\n"
    "  --robot-id ID          carried by setpoints and statuses (robot_id); robot states\n"
    "                         that name another robot are refused\n"
    "  --auth-key FILE        authenticate commands with the keys of FILE (auth.key_file;\n"
    "                         aldmp keygen -o FILE; mode 0600): commands that can move the\n"
    "                         robot need a valid MAC (docs/daemon.md, \"Authenticated\n"
    "                         commands\"); without a key, commands are not authenticated\n"
    "  --check                load the configuration and primitives (no network), print a\n"
    "                         summary and exit\n"
    "  -h, --help             this help\n"
    "\n"
    "SIGINT/SIGTERM: STOP (braking along the path within the limits), statuses go on until at\n"
    "rest (at most the braking time + 0.5 s), then a final status; a second signal exits at once.\n"
    "\n"
    "Exit status: 0 after SIGINT/SIGTERM or --check, 1 on a bad configuration or an LCM\n"
    "failure, 2 on a usage error or a configuration beyond LCM's limits (channel names).\n";

struct CommandLine {
  std::string config;
  std::string lcm_url;
  bool has_lcm_url = false;
  std::vector<std::string> primitives;
  std::string library;
  bool check = false;
  bool robot_state = false;
  bool has_prefix = false;
  std::string channel_prefix;
  bool has_robot_id = false;
  std::string robot_id;
  std::optional<aldmp::Driver> driver;
  std::string auth_key;
};

class NullSink final : public aldmp::SetpointSink {
 public:
  void publish(const aldmp::Setpoint&, const aldmp::SetpointInfo&) noexcept override {}
};

class NullPoseSink final : public aldmp::PoseSetpointSink {
 public:
  void publish(const aldmp::PoseSetpoint&, const aldmp::SetpointInfo&) noexcept override {}
};

class UsageError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

CommandLine parse_command_line(int argc, char** argv) {
  CommandLine line;
  for (int i = 1; i < argc; ++i) {
    std::string word = argv[i];
    std::string value;
    bool inline_value = false;
    if (const auto equals = word.find('=');
        word.rfind("--", 0) == 0 && equals != std::string::npos) {
      value = word.substr(equals + 1);
      word = word.substr(0, equals);
      inline_value = true;
    }
    const auto take = [&]() {
      if (inline_value) return value;
      if (i + 1 >= argc) throw UsageError(word + " needs a value");
      return std::string(argv[++i]);
    };
    if (word == "-h" || word == "--help") {
      std::cout << kUsage;
      std::exit(0);
    } else if (word == "--config") {
      line.config = take();
    } else if (word == "--lcm-url") {
      line.lcm_url = take();
      line.has_lcm_url = true;
    } else if (word == "--primitive") {
      line.primitives.push_back(take());
    } else if (word == "--library") {
      line.library = take();
    } else if (word == "--auth-key") {
      line.auth_key = take();
      if (line.auth_key.empty()) throw UsageError("--auth-key needs a file name");
    } else if (word == "--check") {
      line.check = true;
    } else if (word == "--robot-state") {
      line.robot_state = true;
    } else if (word == "--channel-prefix") {
      line.channel_prefix = take();
      line.has_prefix = true;
      if (line.channel_prefix.size() > 64 ||
          line.channel_prefix.find_first_of(" \t\n") != std::string::npos) {
        throw UsageError("--channel-prefix: at most 64 characters, without spaces: '" +
                         line.channel_prefix + "'");
      }
    } else if (word == "--driver") {
      const std::string name = take();
      try {
        line.driver = aldmp::driver_from_string(name, "--driver");
      } catch (const aldmp::Error& e) {
        throw UsageError(e.what());
      }
    } else if (word == "--robot-id") {
      line.robot_id = take();
      line.has_robot_id = true;
      if (line.robot_id.size() > 64) throw UsageError("--robot-id: at most 64 characters");
    } else {
      throw UsageError("unknown argument '" + word + "'");
    }
  }
  return line;
}

void log_line(const std::string& text) { std::cerr << "aldmpd: " << text << std::endl; }

std::string summary(const char* what, const aldmp::TimingSummary& t) {
  char buffer[160];
  std::snprintf(buffer, sizeof buffer, "%s p50 %.1f us, p99 %.1f us, max %.1f us (%llu ticks)",
                what, t.p50_us, t.p99_us, t.max_us, static_cast<unsigned long long>(t.samples));
  return buffer;
}

// Pose primitives loaded (docs/daemon.md, "Pose mode"): refuses what pose mode does not support,
// naming the key (or the option) and where it was set.
void check_pose_config(const aldmp::DaemonConfig& config, const CommandLine& line) {
  const auto refuse = [&](const std::string& key, const std::string& option,
                          const std::string& why) {
    const std::string where =
        config.origins.count(key) != 0 ? config.at(key) + ": " : std::string();
    throw aldmp::Error(where + key + (option.empty() ? "" : " (" + option + ")") + ": " + why +
                       " is not supported with pose primitives (docs/daemon.md, \"Pose mode\")");
  };
  if (config.executive.robot.enabled) {
    refuse("robot.state", line.robot_state ? "--robot-state" : "", "the robot in the loop");
  }
  if (!config.library.empty() || !line.library.empty())
    refuse("library", line.library.empty() ? "" : "--library", "a library");
  const aldmp::Limits& limits = config.executive.limits;
  if (limits.position_min.size() != 0 || limits.position_max.size() != 0 ||
      limits.velocity.size() != 0 || limits.acceleration.size() != 0) {
    refuse("limits", "",
           "per-DOF joint limits (position_min/max, velocity, acceleration; use pose_limits)");
  }
  if (config.executive.initial_position.size() != 0)
    refuse("initial_position", "", "an initial joint position");
  if (!config.identity.joint_names.empty()) refuse("joint_names", "", "joint names");
}

// The configuration with the command line's overrides, channels prefixed and checked.
// `origins`: where each configured primitive file was written ("aldmpd.yaml:12: primitives[0]").
aldmp::DaemonConfig configure(const CommandLine& line, std::vector<std::string>& origins) {
  aldmp::DaemonConfig config =
      line.config.empty() ? aldmp::DaemonConfig{} : aldmp::load_daemon_config(line.config);
  if (line.has_lcm_url) config.lcm_url = line.lcm_url;
  if (line.robot_state) config.executive.robot.enabled = true;
  if (line.has_prefix) config.channel_prefix = line.channel_prefix;
  if (line.has_robot_id) config.identity.robot_id = line.robot_id;
  if (line.driver) config.driver.kind = *line.driver;
  if (!line.auth_key.empty()) config.auth.key_file = line.auth_key;
  aldmp::apply_driver(config);
  config.channels = aldmp::with_prefix(config.channels, config.channel_prefix);
  aldmp::check_channel_names(config);  // before any LCM is opened, and by --check
  if (!line.primitives.empty()) {
    config.primitives = line.primitives;
  } else {
    for (std::size_t i = 0; i < config.primitives.size(); ++i) {
      const std::string key = "primitives[" + std::to_string(i) + "]";
      origins.push_back(config.at(key) + ": " + key);
    }
  }
  if (config.primitives.empty()) {
    throw aldmp::Error(
        "no primitives: give --primitive FILE or 'primitives:' in the configuration");
  }
  return config;
}

// Joint mode: the limits and the initial position against the primitives' degrees of freedom.
void check_joint_config(const aldmp::DaemonConfig& config, int dofs) {
  const Eigen::VectorXd& initial = config.executive.initial_position;
  aldmp::validate(config.executive.limits, dofs, config.at("limits"));
  if (initial.size() != 0 && initial.size() != dofs) {
    throw aldmp::Error(config.at("initial_position") + ": initial_position: has " +
                       std::to_string(initial.size()) + " values, the primitives have " +
                       std::to_string(dofs) + " degrees of freedom");
  }
}

// What the daemon runs: the configuration, the primitives and the library.
struct Loaded {
  aldmp::DaemonConfig config;
  bool pose = false;
  std::vector<aldmp::Primitive> primitives;           // joint mode
  std::vector<aldmp::PosePrimitive> pose_primitives;  // pose mode
  std::unique_ptr<aldmp::Generalizer> generalizer;    // null without a library
  std::string library_name;
  std::vector<std::string> names;  // of every primitive loaded
  aldmp::AuthOptions auth;         // no keys: commands are not authenticated
};

// The library is loaded and checked before anything runs; queries are generalized on the
// LCM thread, never on the tick.
void load_library(const CommandLine& line, Loaded& loaded) {
  aldmp::DaemonConfig& config = loaded.config;
  const std::string library_origin =
      line.library.empty() && !config.library.empty() ? config.at("library") + ": library: " : "";
  if (!line.library.empty()) config.library = line.library;
  if (config.library.empty()) return;
  aldmp::GeneralizerOptions options;
  if (config.library_speed_from >= 0) options.speed_from = config.library_speed_from;
  try {
    loaded.generalizer =
        std::make_unique<aldmp::Generalizer>(aldmp::load_library(config.library), options);
  } catch (const aldmp::Error& e) {
    throw aldmp::Error(library_origin + e.what());
  }
  const aldmp::Generalizer& generalizer = *loaded.generalizer;
  const int dofs = loaded.primitives.front().dofs();
  if (generalizer.entries().front().primitive.dofs() != dofs) {
    throw aldmp::Error(library_origin + config.library + ": its primitives have " +
                       std::to_string(generalizer.entries().front().primitive.dofs()) +
                       " degrees of freedom, the loaded ones " + std::to_string(dofs));
  }
  loaded.library_name = std::filesystem::path(config.library).stem().string();
  log_line("library " + config.library + " ('" + loaded.library_name +
           "'): " + std::to_string(generalizer.entries().size()) +
           " primitives, queries of dimension " + std::to_string(generalizer.query_dimension()));
}

// The keys, read and checked before anything runs (also by --check); never logged.
void load_auth(Loaded& loaded) {
  const aldmp::AuthConfig& auth = loaded.config.auth;
  loaded.auth.require_for_halts = auth.require_for_halts;
  if (auth.key_file.empty()) return;
  const std::string origin = loaded.config.origins.count("auth.key_file") != 0
                                 ? loaded.config.at("auth.key_file") + ": auth.key_file: "
                                 : "";
  try {
    loaded.auth.keys = aldmp::load_auth_keys(auth.key_file);
  } catch (const aldmp::Error& e) {
    throw aldmp::Error(origin + e.what());
  }
}

// Whether commands are authenticated, and how (the key ids, never the keys).
void log_auth(const Loaded& loaded) {
  const aldmp::AuthOptions& auth = loaded.auth;
  if (auth.keys.empty()) {
    log_line(
        "commands are not authenticated: anything that reaches the LCM group can command the "
        "robot (--auth-key FILE, auth.key_file; docs/daemon.md, \"Authenticated commands\")");
    return;
  }
  std::string ids;
  for (const aldmp::AuthKey& key : auth.keys)
    ids += (ids.empty() ? "" : ", ") + std::to_string(key.id);
  log_line("commands authenticated (HMAC-SHA-256): " + std::to_string(auth.keys.size()) +
           " key(s), id(s) " + ids + ", from " + loaded.config.auth.key_file + "; STOP and PAUSE " +
           (auth.require_for_halts ? "need a MAC too (auth.require_for_halts)"
                                   : "accepted unsigned (auth.require_for_halts: false)"));
}

Loaded load(const CommandLine& line) {
  Loaded loaded;
  std::vector<std::string> origins;
  loaded.config = configure(line, origins);
  aldmp::DaemonConfig& config = loaded.config;
  aldmp::LoadedPrimitives files = aldmp::load_any_primitives(config.primitives, origins);
  loaded.pose = files.pose_mode();
  loaded.primitives = std::move(files.joint);
  loaded.pose_primitives = std::move(files.pose);
  const bool pose = loaded.pose;
  aldmp::check_driver_dofs(config, pose,
                           pose ? aldmp::kPoseValues : loaded.primitives.front().dofs());
  if (pose) check_pose_config(config, line);
  if (!pose) check_joint_config(config, loaded.primitives.front().dofs());
  if (pose) config.identity.joint_names = aldmp::pose_value_names();
  try {
    aldmp::joint_names(config.identity,
                       pose ? aldmp::kPoseValues : loaded.primitives.front().dofs());
  } catch (const aldmp::Error& e) {
    throw aldmp::Error(config.at("joint_names") + ": " + e.what());
  }
  load_library(line, loaded);
  load_auth(loaded);
  for (const aldmp::Primitive& p : loaded.primitives) loaded.names.push_back(p.name());
  for (const aldmp::PosePrimitive& p : loaded.pose_primitives) loaded.names.push_back(p.name());
  return loaded;
}

// The limits in force, one line per kind, with where they came from.
void log_limits(const aldmp::Limits& limits) {
  const auto vector = [](const Eigen::VectorXd& values) {
    std::string text = "[";
    char buffer[32];
    for (Eigen::Index j = 0; j < values.size(); ++j) {
      std::snprintf(buffer, sizeof buffer, "%s%.4g", j ? ", " : "", values[j]);
      text += buffer;
    }
    return text + "]";
  };
  char speed[64];
  std::snprintf(speed, sizeof speed, "%g", limits.max_speed_scale);
  log_line("limits: position " + vector(limits.position_min) + " .. " +
           vector(limits.position_max) + " (" + limits.position_source + ")");
  log_line("limits: velocity " + vector(limits.velocity) + " (" + limits.velocity_source + ")");
  log_line("limits: acceleration " + vector(limits.acceleration) + " (" +
           limits.acceleration_source + ")");
  log_line("limits: jerk " + vector(limits.jerk) + " (" + limits.jerk_source + ")");
  log_line(std::string("limits: speed scale at most ") + speed);
}

void log_loaded(const Loaded& loaded, int dofs) {
  std::string list;
  for (const std::string& name : loaded.names) list += (list.empty() ? "" : ", ") + name;
  log_line("loaded " + std::to_string(loaded.names.size()) +
           (loaded.pose ? " pose primitive(s): "
                        : " primitive(s) with " + std::to_string(dofs) + " degrees of freedom: ") +
           list);
}

void log_robot(const Loaded& loaded) {
  const aldmp::DaemonConfig& config = loaded.config;
  const aldmp::RobotLoopOptions& r = config.executive.robot;
  if (!r.enabled) {
    log_line(std::string(loaded.pose ? "robot loop off (not supported in pose mode)"
                                     : "robot loop off: setpoints from the start, no measured "
                                       "state (--robot-state)") +
             (r.commander_timeout > 0.0 ? "; commander watched" : ""));
    return;
  }
  char text[320];
  std::snprintf(text, sizeof text,
                "robot loop on: states on %s, stale after %g s; phase stopping from %g to %g, "
                "pause beyond %g, stop beyond %g%s",
                config.driver.kind == aldmp::Driver::kAldmp ? config.channels.robot_state.c_str()
                                                            : config.channels.driver_status.c_str(),
                r.state_timeout > 0.0 ? r.state_timeout : 5.0 / config.executive.rate, r.slow_from,
                r.halt_at, r.pause_beyond, r.stop_beyond,
                r.commander_timeout > 0.0 ? "; commander watched" : "");
  log_line(text);
}

// The executive of either mode, made once its sink exists.
struct Executives {
  std::optional<aldmp::Executive> joint;
  std::optional<aldmp::PoseExecutive> pose;
};

// The one configuration error only the executive finds, a configured initial position
// outside the limits (derived from the primitives), names where it was configured.
aldmp::Executive& make_executive(Loaded& loaded, Executives& storage, aldmp::SetpointSink& sink) {
  const aldmp::DaemonConfig& config = loaded.config;
  try {
    return storage.joint.emplace(std::move(loaded.primitives), config.executive, sink);
  } catch (const aldmp::Error& e) {
    if (config.origins.count("initial_position") == 0 ||
        std::string(e.what()).find("initial position") == std::string::npos) {
      throw;
    }
    throw aldmp::Error(config.at("initial_position") + ": initial_position: " + e.what());
  }
}

aldmp::PoseExecutive& make_pose_executive(Loaded& loaded, Executives& storage,
                                          aldmp::PoseSetpointSink& sink) {
  const aldmp::DaemonConfig& config = loaded.config;
  aldmp::PoseExecutiveOptions options;
  options.executive = config.executive;
  options.limits = config.pose_limits;
  aldmp::PoseExecutive& made =
      storage.pose.emplace(std::move(loaded.pose_primitives), options, sink);
  const aldmp::PoseLimits& l = made.pose_limits();
  char text[256];
  std::snprintf(text, sizeof text,
                "pose limits: |v| <= %.4g m/s, |a| <= %.4g m/s^2, |omega| <= %.4g rad/s, "
                "|omega_dot| <= %.4g rad/s^2",
                l.linear_velocity, l.linear_acceleration, l.angular_velocity,
                l.angular_acceleration);
  log_line(text + std::string(" (") + made.pose_limits_source() + ")");
  log_line("pose mode: setpoints (lcmt_pose_setpoint) on " + config.channels.pose_setpoint +
           ", frame '" + config.frames.child_frame_id + "' in '" + config.frames.frame_id +
           "'; pose targets on " + config.channels.pose_target);
  return made;
}

// --check: everything but the network, usable before it is up (ExecStartPre).
int check(Loaded& loaded) {
  Executives storage;
  if (loaded.pose) {
    NullPoseSink sink;
    log_loaded(loaded, make_pose_executive(loaded, storage, sink).dofs());
    storage.pose.reset();  // before its sink
  } else {
    NullSink sink;
    const aldmp::Executive& executive = make_executive(loaded, storage, sink);
    log_loaded(loaded, executive.dofs());
    log_limits(executive.limits());
    storage.joint.reset();  // before its sink
  }
  log_robot(loaded);
  log_auth(loaded);
  log_line("configuration " + loaded.config.source + " is valid");
  return 0;
}

std::unique_ptr<lcm::LCM> open_lcm(const std::string& url, const char* role) {
  auto instance = std::make_unique<lcm::LCM>(url);
  if (!instance->good()) {
    throw aldmp::Error(aldmp::lcm_open_failure(url) + " (" + role + " instance)");
  }
  return instance;
}

// Two LCM instances: the tick publishes its setpoints alone on one (no lock or connection
// shared with the LCM thread: LCM's transmit mutex has no priority inheritance, and two
// threads publishing on one tcpq connection interleave their frames); the LCM thread
// receives commands and publishes statuses on the other.
// A Drake driver's commands go out on a third instance: each instance has one publishing
// thread (a SetpointSender's), so that no tcpq connection carries the frames of two.
struct Transport {
  std::unique_ptr<lcm::LCM> tick_lcm;
  std::unique_ptr<lcm::LCM> command_lcm;
  std::unique_ptr<lcm::LCM> driver_lcm;
  std::optional<aldmp::LcmSetpointPublisher> publisher;
  std::optional<aldmp::DriverCommandPublisher> driver_publisher;  // a Drake driver's commands
  std::optional<aldmp::LcmPoseSetpointPublisher> pose_publisher;
  const aldmp::SetpointSender* setpoint_sender = nullptr;
};

// The executive of the loaded mode, publishing on `transport`'s tick instance.
aldmp::ExecutiveBase& make_running_executive(Loaded& loaded, Executives& storage,
                                             Transport& transport) {
  const aldmp::DaemonConfig& config = loaded.config;
  aldmp::ExecutiveBase* made = nullptr;
  if (loaded.pose) {
    transport.pose_publisher.emplace(*transport.tick_lcm, config.channels.pose_setpoint,
                                     loaded.names, config.identity.robot_id, config.frames);
    made = &make_pose_executive(loaded, storage, *transport.pose_publisher);
    transport.setpoint_sender = &transport.pose_publisher->sender();
  } else {
    const int dofs = loaded.primitives.front().dofs();
    transport.publisher.emplace(*transport.tick_lcm, config.channels.setpoint, loaded.names, dofs,
                                config.identity);
    aldmp::SetpointSink* sink = &*transport.publisher;
    transport.setpoint_sender = &transport.publisher->sender();
    if (config.driver.kind != aldmp::Driver::kAldmp) {
      transport.driver_lcm = open_lcm(config.lcm_url, "driver commands");
      transport.driver_publisher.emplace(*transport.driver_lcm, config.driver.kind,
                                         config.channels.driver_command, dofs,
                                         *transport.publisher);
      sink = &*transport.driver_publisher;
      transport.setpoint_sender = &transport.driver_publisher->sender();
    }
    made = &make_executive(loaded, storage, *sink);
    log_limits(made->limits());
  }
  log_loaded(loaded, made->dofs());
  log_robot(loaded);
  return *made;
}

// The handlers only set a flag the LCM loop polls; returns the signals the tick thread blocks.
sigset_t install_signal_handlers() {
  struct sigaction action {};
  action.sa_handler = on_signal;
  sigemptyset(&action.sa_mask);
  sigaction(SIGINT, &action, nullptr);
  sigaction(SIGTERM, &action, nullptr);
  struct sigaction alarm_action {};
  alarm_action.sa_handler = on_alarm;
  sigemptyset(&alarm_action.sa_mask);
  sigaction(SIGALRM, &alarm_action, nullptr);
  sigset_t blocked;
  sigemptyset(&blocked);
  sigaddset(&blocked, SIGINT);
  sigaddset(&blocked, SIGTERM);
  sigaddset(&blocked, SIGALRM);
  return blocked;
}

// The tick thread, started with SIGINT/SIGTERM blocked; returns once it has prepared its real
// time (SCHED_FIFO, CPU, memory) and `realtime` says what it got. Refused and enforced: the
// thread is joined and the error thrown.
std::thread start_tick_thread(const aldmp::DaemonConfig& config, aldmp::ExecutiveBase& executive,
                              aldmp::MonotonicClock& clock, aldmp::DriverClock* driver,
                              std::atomic<bool>& stop, aldmp::RealtimeReport& realtime) {
  const sigset_t blocked = install_signal_handlers();
  std::promise<aldmp::RealtimeReport> prepared;
  std::future<aldmp::RealtimeReport> ready = prepared.get_future();
  pthread_sigmask(SIG_BLOCK, &blocked, nullptr);
  std::thread tick_thread([&, report = realtime]() mutable {
    aldmp::prepare_realtime_thread(config.realtime, report);
    prepared.set_value(report);
    if (config.realtime.enforce && !aldmp::complete(config.realtime, report)) {
      return;  // the main thread reports and exits
    }
    const std::int64_t origin = clock.now();
    executive.begin(origin, aldmp::epoch_microseconds());
    if (driver != nullptr) {
      executive.run_on_driver(clock, *driver, stop);
    } else {
      executive.run(clock, stop);
    }
  });
  pthread_sigmask(SIG_UNBLOCK, &blocked, nullptr);
  realtime = ready.get();
  try {
    aldmp::enforce(config.realtime, realtime);
  } catch (...) {
    stop.store(true);
    tick_thread.join();
    throw;
  }
  return tick_thread;
}

void log_running(const aldmp::DaemonConfig& config, const aldmp::RealtimeReport& realtime) {
  char rate[64];
  std::snprintf(rate, sizeof rate, "%g Hz", config.executive.rate);
  if (config.driver.kind != aldmp::Driver::kAldmp) {
    log_line(std::string("driver ") + aldmp::to_string(config.driver.kind) + ": status on " +
             config.channels.driver_status + ", commands on " + config.channels.driver_command +
             (config.driver.own_clock ? ", on aldmpd's own clock"
                                      : ", one tick per status (the driver's clock)") +
             "; no command before its first status" +
             (config.executive.robot.start_guard > 0.0
                  ? " and " + std::to_string(config.executive.robot.start_guard).substr(0, 5) +
                        " s after it"
                  : std::string()));
  }
  log_line(std::string("running at ") + rate + " on " + aldmp::effective_lcm_url(config.lcm_url) +
           (config.lcm_url.empty() ? " (LCM's default)" : "") + "; setpoints on " +
           config.channels.setpoint + ", status on " + config.channels.status + ", commands on " +
           config.channels.target + " and " + config.channels.phase +
           (config.executive.robot.enabled
                ? ", robot state on " + (config.driver.kind == aldmp::Driver::kAldmp
                                             ? config.channels.robot_state
                                             : config.channels.driver_status)
                : std::string()));
  log_line(std::string("real time: ") +
           (realtime.fifo ? "SCHED_FIFO priority " + std::to_string(realtime.priority)
                          : std::string("SCHED_OTHER")) +
           (realtime.memory_locked ? ", memory locked" : ", memory not locked") +
           (realtime.pinned ? ", pinned to CPU " + std::to_string(config.realtime.cpu) : "") +
           (realtime.note.empty() ? "" : " (" + realtime.note + ")"));
}

double seconds_since(std::chrono::steady_clock::time_point from) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - from).count();
}

std::chrono::steady_clock::time_point after(double seconds) {
  return std::chrono::steady_clock::now() +
         std::chrono::duration_cast<std::chrono::steady_clock::duration>(
             std::chrono::duration<double>(seconds));
}

const char* signal_name(int number) { return number == SIGINT ? "SIGINT" : "SIGTERM"; }

// A signal brakes to rest: a STOP (sender 0) as any commander's, along the path within the
// limits; the tick and the statuses go on until the executive reports rest, for at most the
// braking time it gave right after the STOP plus 0.5 s. A second signal ends at once.
class ShutdownBrake {
 public:
  ShutdownBrake(aldmp::ExecutiveNode& node, aldmp::ExecutiveBase& executive)
      : node_(node), executive_(executive) {}
  bool braking() const { return braking_; }

  // After the signals so far: true when the loop is to end.
  bool done(int signals) {
    if (signals >= 2) {
      std::snprintf(text_, sizeof text_, "%s again: exiting at once (%.3f s into braking)",
                    signal_name(g_last_signal.load()), seconds_since(started_));
      log_line(text_);
      return true;
    }
    if (signals == 1 && !braking_) begin();
    return braking_ && at_rest_or_late();
  }

 private:
  void begin() {
    braking_ = true;
    node_
        .set_braking_for_shutdown();  // a STOP through the intake; later commands but halts refused
    const double stop_time = executive_.counters().stop_time;
    started_ = std::chrono::steady_clock::now();
    deadline_ = after(stop_time + 0.5);
    std::snprintf(text_, sizeof text_,
                  "%s: braking to rest along the path (at most %.3f s), then exiting",
                  signal_name(g_last_signal.load()), stop_time + 0.5);
    log_line(text_);
  }

  bool at_rest_or_late() {
    const aldmp::ExecutiveCounters c = executive_.counters();
    const bool moving =
        c.state == aldmp::MotionState::kRunning || c.state == aldmp::MotionState::kSettling ||
        c.state == aldmp::MotionState::kStopping || c.state == aldmp::MotionState::kApproaching;
    if (c.at_rest && !moving) {
      std::snprintf(text_, sizeof text_, "at rest (%s) after %.3f s of braking",
                    aldmp::to_string(c.state), seconds_since(started_));
      log_line(text_);
      return true;
    }
    if (std::chrono::steady_clock::now() >= deadline_ && !at_limits_) {
      // Along the path took longer than its bound: the supervisor's brake at the limits,
      // which reaches rest within brake_time.
      executive_.request_brake();
      at_limits_ = true;
      deadline_ = after(c.brake_time + 0.5);
      std::snprintf(text_, sizeof text_,
                    "not at rest (%s) after %.3f s along the path: braking at the limits (%.3f s)",
                    aldmp::to_string(c.state), seconds_since(started_), c.brake_time);
      log_line(text_);
    } else if (std::chrono::steady_clock::now() >= deadline_) {
      std::snprintf(text_, sizeof text_,
                    "not at rest (%s) within the braking bound (%.3f s): exiting anyway",
                    aldmp::to_string(c.state), seconds_since(started_));
      log_line(text_);
      return true;
    }
    return false;
  }

  aldmp::ExecutiveNode& node_;
  aldmp::ExecutiveBase& executive_;
  bool braking_ = false;
  bool at_limits_ = false;
  std::chrono::steady_clock::time_point started_ = std::chrono::steady_clock::now();
  std::chrono::steady_clock::time_point deadline_ = started_;
  char text_[256] = {};
};

// The LCM loop until a signal's braking ends or LCM fails: the exit status.
int serve(aldmp::ExecutiveNode& node, aldmp::ExecutiveBase& executive) {
  // systemd (Type=notify): ready now; the watchdog is fed only while the tick advances.
  aldmp::SystemdNotifier systemd;
  systemd.notify("READY=1");
  const auto watchdog_period = std::chrono::microseconds(systemd.watchdog_usec() / 2);
  auto next_watchdog = std::chrono::steady_clock::now();
  std::int64_t watched_ticks = -1;
  ShutdownBrake brake(node, executive);
  int status = 0;
  for (;;) {
    if (brake.done(g_signals.load())) break;
    // Wakes for commands at once; otherwise every 20 ms (acknowledgements, status, signals),
    // every 2 ms while braking.
    if (node.spin_once(brake.braking() ? 2 : 20) < 0 && g_signals.load() == 0) {
      log_line("LCM failed while handling messages; stopping");
      status = 1;
      break;
    }
    if (systemd.watchdog_usec() > 0 && std::chrono::steady_clock::now() >= next_watchdog) {
      // The tick counts even while waiting for the robot (last_tick advances).
      const std::int64_t ticks = executive.counters().last_tick;
      if (ticks != watched_ticks) systemd.notify("WATCHDOG=1");
      watched_ticks = ticks;
      next_watchdog += watchdog_period;
    }
  }
  systemd.notify("STOPPING=1");
  return status;
}

void log_stopped(const aldmp::ExecutiveBase& executive, const aldmp::SetpointSender& sender) {
  const aldmp::ExecutiveCounters c = executive.counters();
  log_line("stopped after " + std::to_string(c.ticks) + " ticks in state " +
           aldmp::to_string(c.state) + ": " + std::to_string(c.deadline_misses) +
           " deadline misses, " + std::to_string(c.skipped_ticks) + " skipped ticks, " +
           std::to_string(sender.failures()) + " publish failures, " +
           std::to_string(sender.dropped()) + " setpoints dropped (sender behind), " +
           std::to_string(c.lost_outcomes) + " lost outcomes");
  log_line(summary("wake-up latency over the run:", executive.latency_histogram().summarize()));
  log_line(summary("tick compute time over the run:", executive.compute_histogram().summarize()));
}

int run(const CommandLine& line) {
  Loaded loaded = load(line);
  if (line.check) return check(loaded);
  const aldmp::DaemonConfig& config = loaded.config;
  Executives storage;  // outlives its sinks' publishers, as it did
  Transport transport;
  transport.tick_lcm = open_lcm(config.lcm_url, "setpoints");
  transport.command_lcm = open_lcm(config.lcm_url, "commands and status");
  aldmp::ExecutiveBase& executive = make_running_executive(loaded, storage, transport);

  aldmp::RealtimeReport realtime;
  aldmp::lock_memory(config.realtime, realtime);
  std::atomic<bool> stop{false};
  aldmp::MonotonicClock clock;
  // A Drake driver's clock: one tick per status (unless driver_clock: own).
  aldmp::DriverClock driver_clock;
  const bool on_driver = config.driver.kind != aldmp::Driver::kAldmp && !config.driver.own_clock;
  std::thread tick_thread = start_tick_thread(config, executive, clock,
                                              on_driver ? &driver_clock : nullptr, stop, realtime);

  aldmp::ExecutiveNode node(*transport.command_lcm, executive, config.channels, config.status_rate,
                            realtime);
  node.set_authentication(loaded.auth);  // before the first message is handled
  node.use_driver(config.driver.kind, on_driver ? &driver_clock : nullptr);
  node.set_setpoint_sender(transport.setpoint_sender);
  node.set_identity(config.identity);
  if (loaded.generalizer) node.set_library(loaded.generalizer.get(), loaded.library_name);
  log_running(config, realtime);
  log_auth(loaded);
  log_line("session " + std::to_string(node.intake().session()) +
           " (signed commands name it; lcmt_status.session)");

  const int status = serve(node, executive);
  stop.store(true);
  tick_thread.join();
  // The last setpoints out before the final status (bounded: a stalled transport keeps them).
  transport.setpoint_sender->flush(std::chrono::milliseconds(500));
  node.spin_once(0);
  node.publish_status(true);
  log_stopped(executive, *transport.setpoint_sender);
  return status;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    return run(parse_command_line(argc, argv));
  } catch (const UsageError& e) {
    std::cerr << "aldmpd: " << e.what() << "\n\n" << kUsage;
    return 2;
  } catch (const aldmp::LcmLimitError& e) {
    std::cerr << "aldmpd: " << e.what() << "\n";
    return 2;
  } catch (const aldmp::Error& e) {
    std::cerr << "aldmpd: " << e.what() << "\n";
    return 1;
  } catch (const std::exception& e) {
    std::cerr << "aldmpd: " << e.what() << "\n";
    return 1;
  }
}
