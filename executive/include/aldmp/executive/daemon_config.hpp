#pragma once
// The configuration of aldmpd (config/aldmpd.yaml documents every key), and loading the
// primitives it names. Errors name the file, the line and the key.
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "aldmp/error.hpp"
#include "aldmp/executive/drake_driver.hpp"
#include "aldmp/executive/executive.hpp"
#include "aldmp/executive/executive_node.hpp"
#include "aldmp/executive/pose_executive.hpp"
#include "aldmp/executive/pose_node.hpp"
#include "aldmp/executive/realtime.hpp"
#include "aldmp/primitive.hpp"
#include "aldmp/stepper.hpp"

namespace aldmp {

// The robot driver aldmpd runs beside (docs/daemon.md, "With a KUKA iiwa / Franka Panda
// driver"): aldmp's own protocol (lcmt_robot_state in, lcmt_setpoint out), or Drake's LCM
// driver protocol of drake-iiwa-driver or drake-franka-driver (lcmtypes/drake/).
// (Driver: drake_driver.hpp.) Throws aldmp::Error "<where>: 'x' is not a driver (aldmp, iiwa or
// panda)".
Driver driver_from_string(const std::string& text, const std::string& where);
struct DriverOptions {
  Driver kind = Driver::kAldmp;
  // A Drake driver: one tick per status, for the driver's next cycle (false), or aldmpd's own
  // fixed-rate clock (true: driver_clock: own) for a driver that takes a stream.
  bool own_clock = false;
};
// The driver's defaults of the iiwa's FRI (5 ms) and the Panda's libfranka (1 ms) period.
inline constexpr double kIiwaRate = 200.0;
inline constexpr double kPandaRate = 1000.0;
// drake-iiwa-driver aborts on a command within 0.25 s of its first status; aldmpd counts from
// the first status it receives, later than the driver's first publish, and adds 0.05 s.
inline constexpr double kIiwaStartGuard = 0.3;

// auth: in the configuration (aldmpd --auth-key wins over key_file).
struct AuthConfig {
  std::string key_file;            // "": commands are not authenticated
  bool require_for_halts = false;  // STOP and PAUSE need a MAC too
};

struct DaemonConfig {
  std::string source = "<defaults>";  // where it came from, for messages
  std::string lcm_url;                // empty: LCM's default (env LCM_DEFAULT_URL, else udpm)
  Channels channels;                  // as named (aldmpd puts channel_prefix in front)
  std::string channel_prefix;  // in front of every channel name (several robots, one network)
  RobotIdentity identity;      // robot_id, joint_names: carried by setpoints and statuses
  PoseFrames frames;           // pose mode: frame_id, child_frame_id of the pose setpoints
  PoseLimits pose_limits;      // pose mode: limits on |v|, |a|, |omega|, |omega_dot|
  std::vector<std::string> primitives;  // files, or folders of *.yaml files
  // A library (docs/generalization.md) to generalize from when a START carries a query; its
  // name in commands is the file's stem. Empty: none.
  std::string library;
  int library_speed_from = -1;  // AL-DMP: take the speed profile of this entry (-1: generalize)
  double status_rate = 10.0;    // [Hz]
  RealtimeOptions realtime;
  ExecutiveOptions executive;  // rate, stepper, limits, initial position, ...
  DriverOptions driver;
  AuthConfig auth;
  // "<source>:<line>" of each key read ("limits", "limits.velocity", "primitives[0]", ...), for
  // the errors found once the primitives are loaded; at(key) falls back to the source.
  std::map<std::string, std::string> origins;
  std::string at(const std::string& key) const {
    const auto found = origins.find(key);
    return found == origins.end() ? source : found->second;
  }
};

// Parses the YAML text; relative primitive paths are taken relative to `base_directory`.
// Throws aldmp::Error "<source>:<line>: <key>: <problem>" for unknown keys, wrong types and
// values out of range.
DaemonConfig daemon_config_from_yaml(const std::string& text, const std::string& source,
                                     const std::string& base_directory);
DaemonConfig load_daemon_config(const std::string& path);

// A Drake driver (config.driver.kind iiwa or panda), after every override and before
// with_prefix: the robot loop on (an error naming robot.state if it was configured false), the
// driver's rate and start-up guard unless configured, the default names of its status and
// command channels (IIWA_STATUS, IIWA_COMMAND; PANDA_STATUS, PANDA_COMMAND) unless
// configured. aldmp's own driver: the driver channels are cleared.
void apply_driver(DaemonConfig& config);
// The driver needs of the loaded primitives: joint space (pose primitives are refused) and,
// for the Panda, exactly its 7 joints. Throws aldmp::Error naming the driver and the count.
void check_driver_dofs(const DaemonConfig& config, bool pose, int dofs);

// A configuration LCM itself cannot run (aldmpd exits with status 2 before opening LCM).
class LcmLimitError : public Error {
 public:
  using Error::Error;
};
// LCM's limit on a channel name [bytes] (LCM_MAX_CHANNEL_NAME_LENGTH in lcm.h).
inline constexpr std::size_t kMaxChannelNameBytes = 63;
// Throws LcmLimitError naming the key ("channels.setpoint"), the full name and its length for
// the first of `config.channels` (the prefix already in front) longer than LCM allows.
void check_channel_names(const DaemonConfig& config);

// Files as given; folders contribute their *.yaml files in name order. Throws aldmp::Error
// naming the file for a missing path, an empty folder or a bad primitive file, after
// origins[i] ("config.yaml:12: primitives[0]") when given.
std::vector<Primitive> load_primitives(const std::vector<std::string>& paths,
                                       const std::vector<std::string>& origins = {});

// Joint-space or pose primitives (load_any_primitive tells the files apart): all of one kind,
// else aldmp::Error naming the file of the other kind.
struct LoadedPrimitives {
  std::vector<Primitive> joint;
  std::vector<PosePrimitive> pose;
  bool pose_mode() const { return !pose.empty(); }
};
LoadedPrimitives load_any_primitives(const std::vector<std::string>& paths,
                                     const std::vector<std::string>& origins = {});

}  // namespace aldmp
