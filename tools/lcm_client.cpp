#include "lcm_client.hpp"

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <climits>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <iostream>
#include <iterator>
#include <optional>
#include <string>
#include <vector>

#include <lcm/lcm-cpp.hpp>

#include "aldmp/error.hpp"
#include "aldmp/executive/auth.hpp"
#include "aldmp/executive/command.hpp"
#include "aldmp/executive/lcm_url.hpp"
#include "aldmp/lcmt_ack.hpp"
#include "aldmp/lcmt_phase_command.hpp"
#include "aldmp/lcmt_pose_setpoint.hpp"
#include "aldmp/lcmt_pose_target.hpp"
#include "aldmp/lcmt_robot_state.hpp"
#include "aldmp/lcmt_setpoint.hpp"
#include "aldmp/lcmt_status.hpp"
#include "aldmp/lcmt_target_command.hpp"
#include "aldmp/pose.hpp"
#include "aldmp/wire_names.hpp"
#include "cli_args.hpp"

namespace {

using aldmp::cli::Arguments;
using aldmp::cli::CommandSpec;
using aldmp::cli::UsageError;
using Clock = std::chrono::steady_clock;

namespace wire = aldmp::wire;

std::int64_t epoch_microseconds() {
  return std::chrono::duration_cast<std::chrono::microseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

std::string lcm_url(const Arguments& args) { return args.text("--lcm-url").value_or(""); }

void check_lcm(const lcm::LCM& lcm, const std::string& url) {
  if (!lcm.good()) {
    throw aldmp::Error(aldmp::lcm_open_failure(url));
  }
}

double positive_seconds(const Arguments& args, const char* name, double fallback) {
  const auto value = args.real(name, Arguments::Range::kPositive);
  return value ? *value : fallback;
}

// Handles LCM until `done()` or the deadline; false on timeout.
template <typename Done>
bool handle_until(lcm::LCM& lcm, Clock::time_point deadline, Done done) {
  while (!done()) {
    const auto left =
        std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now());
    if (left.count() <= 0) return false;
    if (lcm.handleTimeout(static_cast<int>(std::min<long long>(left.count(), 100))) < 0) {
      throw aldmp::Error("LCM failed while waiting for messages");
    }
  }
  return true;
}

// ------------------------------------------------------------------------------------- JSON
class Json {
 public:
  Json& key(const char* name) {
    text_ += first_ ? "{\"" : ",\"";
    text_ += name;
    text_ += "\":";
    first_ = false;
    return *this;
  }
  Json& number(double value) {
    if (!std::isfinite(value)) {
      text_ += "null";  // JSON has no NaN or Inf
      return *this;
    }
    char buffer[32];
    std::snprintf(buffer, sizeof buffer, "%.17g", value);
    text_ += buffer;
    return *this;
  }
  Json& integer(long long value) {
    text_ += std::to_string(value);
    return *this;
  }
  Json& boolean(bool value) {
    text_ += value ? "true" : "false";
    return *this;
  }
  Json& string(const std::string& value) {
    text_ += '"';
    for (const char c : value) {
      switch (c) {
        case '"': text_ += "\\\""; break;
        case '\\': text_ += "\\\\"; break;
        case '\n': text_ += "\\n"; break;
        case '\t': text_ += "\\t"; break;
        default:
          if (static_cast<unsigned char>(c) < 0x20) {
            char buffer[8];
            std::snprintf(buffer, sizeof buffer, "\\u%04x", c);
            text_ += buffer;
          } else {
            text_ += c;
          }
      }
    }
    text_ += '"';
    return *this;
  }
  template <typename T, typename Write>
  Json& array(const std::vector<T>& values, Write write) {
    text_ += '[';
    for (std::size_t i = 0; i < values.size(); ++i) {
      if (i) text_ += ',';
      write(*this, values[i]);
    }
    text_ += ']';
    return *this;
  }
  Json& raw(const std::string& json) {
    text_ += json;
    return *this;
  }
  Json& numbers(const std::vector<double>& values) {
    return array(values, [](Json& j, double v) { j.number(v); });
  }
  template <std::size_t N>
  Json& numbers(const double (&values)[N]) {
    return numbers(std::vector<double>(values, values + N));
  }
  std::string finish() { return (first_ ? std::string("{") : text_) + "}"; }

 private:
  std::string text_;
  bool first_ = true;
};

std::string state_name(std::int8_t state) { return std::string(wire::state_name(state)); }

void write(Json& j, const aldmp::lcmt_setpoint& m) {
  j.key("utime").integer(m.utime).key("tick").integer(m.tick);
  j.key("state").string(state_name(m.state)).key("robot_id").string(m.robot_id);
  j.key("primitive").string(m.primitive);
  j.key("sequence").integer(m.sequence).key("phase").number(m.phase);
  j.key("arc_length").number(m.arc_length).key("arc_speed").number(m.arc_speed);
  j.key("speed_scale").number(m.speed_scale);
  j.key("joint_names").array(m.joint_names, [](Json& o, const std::string& s) { o.string(s); });
  j.key("position").numbers(m.position).key("velocity").numbers(m.velocity);
  j.key("acceleration").numbers(m.acceleration);
}

void write(Json& j, const aldmp::lcmt_robot_state& m) {
  j.key("utime").integer(m.utime).key("robot_id").string(m.robot_id);
  j.key("position").numbers(m.position).key("velocity").numbers(m.velocity);
  j.key("joint_names").array(m.joint_names, [](Json& o, const std::string& s) { o.string(s); });
}

void write(Json& j, const aldmp::lcmt_status& m) {
  j.key("utime").integer(m.utime).key("tick").integer(m.tick);
  j.key("state").string(state_name(m.state)).key("primitive").string(m.primitive);
  j.key("primitives").array(m.primitives, [](Json& o, const std::string& s) { o.string(s); });
  j.key("dofs").integer(m.num_dofs).key("rate").number(m.rate);
  j.key("shutting_down").boolean(m.shutting_down);
  j.key("robot_id").string(m.robot_id).key("state_text").string(m.state_text);
  j.key("reason").string(m.reason);
  j.key("joint_names").array(m.joint_names, [](Json& o, const std::string& s) { o.string(s); });
  j.key("goal").numbers(m.goal).key("path_length").number(m.path_length);
  j.key("duration").number(m.duration).key("arc_length").number(m.arc_length);
  j.key("progress").number(m.progress).key("speed_scale").number(m.speed_scale);
  j.key("acks").array(m.acks, [](Json& o, const aldmp::lcmt_ack& a) {
    Json ack;
    ack.key("sender").integer(a.sender).key("sequence").integer(a.sequence);
    ack.key("accepted").boolean(a.accepted).key("tick").integer(a.tick).key("code").integer(a.code);
    ack.key("command").string(a.command).key("reason").string(a.reason);
    o.raw(ack.finish());
  });
  j.key("acks_dropped").integer(m.acks_dropped);
  j.key("ticks").integer(m.ticks).key("deadline_misses").integer(m.deadline_misses);
  j.key("skipped_ticks").integer(m.skipped_ticks);
  j.key("commands_accepted").integer(m.commands_accepted);
  j.key("commands_rejected").integer(m.commands_rejected);
  j.key("decode_errors_target").integer(m.decode_errors_target);
  j.key("decode_errors_phase").integer(m.decode_errors_phase);
  j.key("step_failures").integer(m.step_failures);
  j.key("limit_interventions").integer(m.limit_interventions);
  j.key("publish_failures").integer(m.publish_failures);
  j.key("dropped_setpoints").integer(m.dropped_setpoints);
  j.key("lost_outcomes").integer(m.lost_outcomes);
  j.key("supervisor_faults")
      .integer(m.supervisor_faults)
      .key("supervisor_fault")
      .string(m.supervisor_fault);
  j.key("robot_outliers").integer(m.robot_outliers).key("superseded").integer(m.superseded);
  j.key("phase_brakes").integer(m.phase_brakes).key("lost_halt_acks").integer(m.lost_halt_acks);
  j.key("stop_time").number(m.stop_time).key("brake_time").number(m.brake_time);
  j.key("window_ticks").integer(m.window_ticks);
  j.key("compute_p50_us").number(m.compute_p50_us).key("compute_p99_us").number(m.compute_p99_us);
  j.key("compute_max_us").number(m.compute_max_us);
  j.key("latency_p50_us").number(m.latency_p50_us).key("latency_p99_us").number(m.latency_p99_us);
  j.key("latency_max_us").number(m.latency_max_us);
  j.key("realtime_scheduling").boolean(m.realtime_scheduling);
  j.key("realtime_priority").integer(m.realtime_priority);
  j.key("memory_locked").boolean(m.memory_locked).key("realtime_note").string(m.realtime_note);
  j.key("speed_cap").number(m.speed_cap).key("max_speed_scale").number(m.max_speed_scale);
  j.key("position_min").numbers(m.position_min).key("position_max").numbers(m.position_max);
  j.key("velocity_limit").numbers(m.velocity_limit);
  j.key("acceleration_limit").numbers(m.acceleration_limit);
  j.key("jerk_limit").numbers(m.jerk_limit);
  j.key("position_limits_source").string(m.position_limits_source);
  j.key("velocity_limits_source").string(m.velocity_limits_source);
  j.key("acceleration_limits_source").string(m.acceleration_limits_source);
  j.key("jerk_limits_source").string(m.jerk_limits_source);
  j.key("robot_state_enabled").boolean(m.robot_state_enabled);
  j.key("robot_state_fresh").boolean(m.robot_state_fresh);
  j.key("robot_states_received").integer(m.robot_states_received);
  j.key("robot_states_rejected").integer(m.robot_states_rejected);
  j.key("robot_state_error").string(m.robot_state_error);
  j.key("robot_state_age").number(m.robot_state_age);
  j.key("measured_position").numbers(m.measured_position);
  j.key("tracking_error")
      .number(m.tracking_error)
      .key("phase_stop_factor")
      .number(m.phase_stop_factor);
  j.key("tracking_slow_from")
      .number(m.tracking_slow_from)
      .key("tracking_halt_at")
      .number(m.tracking_halt_at);
  j.key("tracking_pause_beyond").number(m.tracking_pause_beyond);
  j.key("tracking_stop_beyond").number(m.tracking_stop_beyond);
  j.key("commander_age").number(m.commander_age);
  j.key("session").integer(m.session).key("auth_enabled").boolean(m.auth_enabled);
  j.key("auth_halts").boolean(m.auth_halts).key("auth_keys").integer(m.auth_keys);
  j.key("auth_no_mac").integer(m.auth_no_mac).key("auth_bad_mac").integer(m.auth_bad_mac);
  j.key("auth_unknown_key").integer(m.auth_unknown_key);
  j.key("auth_stale_session").integer(m.auth_stale_session);
  j.key("auth_sequence").integer(m.auth_sequence);
}

// The authentication trailer of a command: its session, key id and MAC (hex; "" unsigned).
template <typename Command>
void write_auth(Json& j, const Command& m) {
  std::string mac;
  if (m.key_id != 0) {
    static const char* const kDigits = "0123456789abcdef";
    for (const std::uint8_t byte : m.mac) {
      mac += kDigits[byte >> 4];
      mac += kDigits[byte & 15];
    }
  }
  j.key("session").integer(m.session).key("key_id").integer(m.key_id).key("mac").string(mac);
}

// lcmt_pose_target shares START = 1, SET_GOAL = 2 with lcmt_target_command.
std::string target_action(std::int8_t action) {
  return std::string(wire::name_of(wire::kTargetActions, action));
}

void write(Json& j, const aldmp::lcmt_target_command& m) {
  j.key("utime")
      .integer(m.utime)
      .key("sender")
      .integer(m.sender)
      .key("sequence")
      .integer(m.sequence);
  j.key("action").string(target_action(m.action)).key("primitive").string(m.primitive);
  j.key("start_position").numbers(m.start_position).key("goal").numbers(m.goal);
  j.key("query").numbers(m.query);
  write_auth(j, m);
}

void write(Json& j, const aldmp::lcmt_pose_setpoint& m) {
  j.key("utime").integer(m.utime).key("tick").integer(m.tick);
  j.key("state").string(state_name(m.state)).key("robot_id").string(m.robot_id);
  j.key("frame_id").string(m.frame_id).key("child_frame_id").string(m.child_frame_id);
  j.key("primitive").string(m.primitive);
  j.key("sequence").integer(m.sequence).key("phase").number(m.phase);
  j.key("arc_length").number(m.arc_length).key("arc_speed").number(m.arc_speed);
  j.key("speed_scale").number(m.speed_scale);
  j.key("position").numbers(m.position).key("orientation").numbers(m.orientation);
  j.key("linear_velocity")
      .numbers(m.linear_velocity)
      .key("angular_velocity")
      .numbers(m.angular_velocity);
  j.key("linear_acceleration").numbers(m.linear_acceleration);
  j.key("angular_acceleration").numbers(m.angular_acceleration);
}

void write(Json& j, const aldmp::lcmt_pose_target& m) {
  j.key("utime")
      .integer(m.utime)
      .key("sender")
      .integer(m.sender)
      .key("sequence")
      .integer(m.sequence);
  j.key("action").string(target_action(m.action)).key("primitive").string(m.primitive);
  j.key("has_start").boolean(m.has_start != 0);
  j.key("start_position")
      .numbers(m.start_position)
      .key("start_orientation")
      .numbers(m.start_orientation);
  j.key("has_goal").boolean(m.has_goal != 0);
  j.key("goal_position")
      .numbers(m.goal_position)
      .key("goal_orientation")
      .numbers(m.goal_orientation);
  write_auth(j, m);
}

std::string phase_action(std::int8_t action) {
  return std::string(wire::name_of(wire::kPhaseActions, action));
}

void write(Json& j, const aldmp::lcmt_phase_command& m) {
  j.key("utime")
      .integer(m.utime)
      .key("sender")
      .integer(m.sender)
      .key("sequence")
      .integer(m.sequence);
  j.key("action").string(phase_action(m.action)).key("value").number(m.value);
  write_auth(j, m);
}

// Decodes `data` as the aldmp type whose fingerprint it carries: false if it is not that
// type; a message of that type that does not decode (truncated, a string or count beyond its
// bytes) prints as {"type": T, "error": "malformed ...", "size": N}. lcm-gen's decode checks
// every string against the bytes left; the fixed-size pose types have no counts to trust.
template <typename T>
bool try_write(Json& j, const char* type, const void* data, int size) {
  std::int64_t hash = 0;
  if (size < 8 || __int64_t_decode_array(data, 0, size, &hash, 1) != 8 || hash != T::getHash()) {
    return false;
  }
  T message{};
  bool decoded = false;
  try {  // lcm-gen's decode throws on negative counts and empty strings (std::length_error)
    decoded = message.decode(data, 0, size) >= 0;
  } catch (const std::exception&) {
    decoded = false;
  }
  j.key("type").string(type);
  if (!decoded) {
    j.key("error")
        .string("malformed: does not decode as " + std::string(type))
        .key("size")
        .integer(size);
    return true;
  }
  write(j, message);
  return true;
}

std::string to_json(const std::string& channel, const lcm::ReceiveBuffer& buffer) {
  Json j;
  j.key("channel").string(channel);
  const int size = static_cast<int>(buffer.data_size);
  if (!try_write<aldmp::lcmt_setpoint>(j, "lcmt_setpoint", buffer.data, size) &&
      !try_write<aldmp::lcmt_status>(j, "lcmt_status", buffer.data, size) &&
      !try_write<aldmp::lcmt_target_command>(j, "lcmt_target_command", buffer.data, size) &&
      !try_write<aldmp::lcmt_phase_command>(j, "lcmt_phase_command", buffer.data, size) &&
      !try_write<aldmp::lcmt_robot_state>(j, "lcmt_robot_state", buffer.data, size) &&
      !try_write<aldmp::lcmt_pose_setpoint>(j, "lcmt_pose_setpoint", buffer.data, size) &&
      !try_write<aldmp::lcmt_pose_target>(j, "lcmt_pose_target", buffer.data, size)) {
    j.key("type").raw("null").key("size").integer(size);
  }
  return j.finish();
}

// ------------------------------------------------------------------------------------- send
const CommandSpec& send_spec() {
  static const CommandSpec spec{
      "send",
      "ACTION [ARGS] [options]",
      "Send a command to aldmpd over LCM and wait for its acknowledgement.",
      "Actions:\n"
      "  start NAME [--start Y0] [--goal G]  run primitive NAME: from the current setpoint\n"
      "                                      (position and velocity), or at rest from Y0\n"
      "                                      (accepted only at rest); towards G or its own goal\n"
      "  start LIBRARY --query Q             generalize the daemon's library at task parameters\n"
      "                                      Q (outside the tick) and run the new primitive\n"
      "  goal G                              move the goal of the motion in progress\n"
      "  pause | resume | stop               ramp the speed down / back up / down to idle\n"
      "  speed K                             speed scale K >= 0 (1 = as demonstrated)\n"
      "  seek PHASE | seek --arc-length S    jump to phase x in (exp(-alpha_x), 1] or to arc\n"
      "                                      length s in [0, L]\n"
      "With --pose (aldmpd in pose mode), start and goal send lcmt_pose_target on\n"
      "ALDMP_POSE_TARGET; poses are x,y,z,qw,qx,qy,qz (7 values, finite, |q| within 0.001 of 1,\n"
      "checked before anything is sent). The phase commands are the same in both modes.\n"
      "Vectors are comma lists, negative values too (goal -0.5,0.2; --goal -0.5,0.2).\n"
      "aldmpd refuses queries outside its library's span; it has no way to allow extrapolation\n"
      "(generalize offline: aldmp generalize --allow-extrapolation).\n"
      "Each run is a new sender (a random id) whose first command has sequence 1; the daemon\n"
      "acknowledges it by sender and sequence. Exit 0 when the command is accepted, 1 when it\n"
      "is rejected (the reason is printed) or nothing answers.\n"
      "With a key (--auth-key FILE, or the file named by env ALDMP_AUTH_KEY_FILE; made by\n"
      "aldmp keygen, mode 0600) the command is signed (HMAC-SHA-256 with the file's first key)\n"
      "for the daemon's session, read from its first status (also with --no-wait); an aldmpd\n"
      "restarted in between refuses it as a stale session: send again.",
      {
          {"--start", "", "Y0", "start: start position (the daemon must be at rest)"},
          {"--goal", "", "G", "start, goal: goal position"},
          {"--query", "", "Q", "start: generalize library NAME at these task parameters"},
          {"--arc-length", "", "S", "seek: an arc length instead of a phase"},
          {"--lcm-url", "", "URL", "LCM URL (default: LCM's own, env LCM_DEFAULT_URL)"},
          {"--sender", "", "ID", "send as this sender id (default: a random one)"},
          {"--sequence", "", "N", "use this sequence number (default 1)"},
          {"--timeout", "", "SEC", "how long to wait for the status and the acknowledgement (2)"},
          {"--no-wait", "", "", "do not wait for the acknowledgement"},
          {"--target-channel", "", "C", "channel of target commands (ALDMP_TARGET)"},
          {"--phase-channel", "", "C", "channel of phase commands (ALDMP_PHASE)"},
          {"--pose", "", "", "start, goal: pose mode (start, goal and G are poses)"},
          {"--pose-channel", "", "C", "channel of pose targets (ALDMP_POSE_TARGET)"},
          {"--status-channel", "", "C", "channel of the status (ALDMP_STATUS)"},
          {"--auth-key", "", "FILE", "sign with this key file (default: env ALDMP_AUTH_KEY_FILE)"},
          {"--quiet", "-q", "", "print nothing on success"},
      },
      1,
      -1};
  return spec;
}

std::vector<double> vector_of(const Arguments& args, const char* option) {
  const auto values = args.reals(option);
  if (!values) return {};
  return std::vector<double>(values->data(), values->data() + values->size());
}

double parse_number(const std::string& text, const char* what) {
  char* end = nullptr;
  errno = 0;
  const double value = std::strtod(text.c_str(), &end);
  if (text.empty() || end != text.c_str() + text.size() || errno == ERANGE ||
      !std::isfinite(value)) {
    throw UsageError(std::string(what) + ": '" + text + "' is not a finite number");
  }
  return value;
}

std::vector<double> parse_numbers(const std::string& text, const char* what) {
  std::vector<double> values;
  std::size_t begin = 0;
  while (true) {
    const std::size_t comma = text.find(',', begin);
    values.push_back(parse_number(text.substr(begin, comma - begin), what));
    if (comma == std::string::npos) break;
    begin = comma + 1;
  }
  return values;
}

std::int64_t parse_int64(const std::string& text, const char* what, std::int64_t minimum) {
  char* end = nullptr;
  errno = 0;
  const long long value = std::strtoll(text.c_str(), &end, 10);
  if (text.empty() || end != text.c_str() + text.size() || errno == ERANGE || value < minimum) {
    throw UsageError(std::string(what) + ": '" + text + "' is not an integer" +
                     (minimum == 1 ? " >= 1" : "") + " in range");
  }
  return value;
}

struct Outgoing {
  enum class Kind { kTarget, kPoseTarget, kPhase };
  Kind kind = Kind::kPhase;
  aldmp::lcmt_target_command target_command{};
  aldmp::lcmt_pose_target pose_command{};
  aldmp::lcmt_phase_command phase_command{};
  std::string description;
};

// A pose x,y,z,qw,qx,qy,qz from `text` (of option or argument `what`), checked as aldmpd's
// intake checks it (executive/src/pose_intake.cpp), so that a bad pose is refused before
// anything is sent.
void read_pose(const std::string& text, const char* what, double (&position)[3],
               double (&orientation)[4]) {
  const std::vector<double> values = parse_numbers(text, what);
  if (values.size() != 7) {
    throw UsageError(std::string(what) + ": '" + text + "' has " + std::to_string(values.size()) +
                     " value(s); a pose is 7: x,y,z,qw,qx,qy,qz");
  }
  const double norm = std::sqrt(values[3] * values[3] + values[4] * values[4] +
                                values[5] * values[5] + values[6] * values[6]);
  if (!(std::abs(norm - 1.0) <= aldmp::kQuaternionNormTolerance)) {
    char buffer[96];
    std::snprintf(buffer, sizeof buffer, "|q| = %.10g (a unit quaternion within %g is needed)",
                  norm, aldmp::kQuaternionNormTolerance);
    throw UsageError(std::string(what) + ": '" + text + "': the quaternion qw,qx,qy,qz has " +
                     buffer);
  }
  for (int i = 0; i < 3; ++i) position[i] = values[static_cast<std::size_t>(i)];
  for (int i = 0; i < 4; ++i) orientation[i] = values[static_cast<std::size_t>(3 + i)];
}

// start NAME [--start P0] [--goal G] | goal G | goal --goal G, as an lcmt_pose_target.
void build_pose_target(const Arguments& args, bool start, Outgoing& out) {
  const std::vector<std::string>& words = args.positional();
  if (args.has("--query"))
    throw UsageError("--query does not apply with --pose (pose mode has no library)");
  aldmp::lcmt_pose_target& m = out.pose_command;
  m.start_orientation[0] = 1.0;  // unused unless has_start, but a valid quaternion on the wire
  m.goal_orientation[0] = 1.0;
  out.kind = Outgoing::Kind::kPoseTarget;
  out.description += start ? " " + words[1] + " (pose)" : std::string(" (pose)");
  if (start) {
    m.action = aldmp::lcmt_pose_target::START;
    m.primitive = words[1];
    if (args.has("--start")) {
      read_pose(*args.text("--start"), "--start", m.start_position, m.start_orientation);
      m.has_start = true;
    }
    if (args.has("--goal")) {
      read_pose(*args.text("--goal"), "--goal", m.goal_position, m.goal_orientation);
      m.has_goal = true;
    }
    return;
  }
  m.action = aldmp::lcmt_pose_target::SET_GOAL;
  if (words.size() == 2 && !args.has("--goal")) {
    read_pose(words[1], "goal", m.goal_position, m.goal_orientation);
  } else {
    read_pose(*args.text("--goal"), "--goal", m.goal_position, m.goal_orientation);
  }
  m.has_goal = true;
}

// Fails unless the action has `count` words (itself included); `synopsis` says what it takes.
void expect_words(const Arguments& args, std::size_t count, const char* synopsis) {
  const std::vector<std::string>& words = args.positional();
  if (words.size() != count) {
    throw UsageError("'" + words.front() + "' takes " + synopsis + " (got " +
                     std::to_string(words.size() - 1) + " argument(s))");
  }
}

// An option of another action fails rather than being ignored (and the command sent without).
void refuse_option(const Arguments& args, const char* option) {
  if (args.has(option))
    throw UsageError(std::string(option) + " does not apply to '" + args.positional().front() +
                     "'");
}

// start NAME [--start Y0] [--goal G] [--query Q] | goal G | goal --goal G (`target`: START or
// SET_GOAL), as an lcmt_target_command or, with --pose, an lcmt_pose_target.
void build_target_command(const Arguments& args, int target, Outgoing& out) {
  const std::vector<std::string>& words = args.positional();
  const bool start = target == aldmp::lcmt_target_command::START;
  refuse_option(args, "--arc-length");
  if (start) expect_words(args, 2, "the primitive's name: start NAME");
  if (target == aldmp::lcmt_target_command::SET_GOAL) {
    refuse_option(args, "--start");
    refuse_option(args, "--query");
    if (!(words.size() == 2 && !args.has("--goal")) && !(words.size() == 1 && args.has("--goal"))) {
      throw UsageError("'goal' takes the goal: goal G (a comma list) or goal --goal G");
    }
  }
  if (args.has("--pose")) {
    build_pose_target(args, start, out);
    return;
  }
  out.kind = Outgoing::Kind::kTarget;
  aldmp::lcmt_target_command& m = out.target_command;
  if (start) {
    m.action = aldmp::lcmt_target_command::START;
    m.primitive = words[1];
    m.start_position = vector_of(args, "--start");
    m.goal = vector_of(args, "--goal");
    m.query = vector_of(args, "--query");
    out.description += " " + words[1];
  } else {
    m.action = aldmp::lcmt_target_command::SET_GOAL;
    m.goal = words.size() == 2 ? parse_numbers(words[1], "goal") : vector_of(args, "--goal");
  }
  m.num_start = static_cast<std::int32_t>(m.start_position.size());
  m.num_goal = static_cast<std::int32_t>(m.goal.size());
  m.num_query = static_cast<std::int32_t>(m.query.size());
}

// pause | resume | stop | speed K | seek PHASE | seek --arc-length S (`phase`: the action's
// index in wire::kPhaseActions, -1 if none), as an lcmt_phase_command; any other is unknown.
void build_phase_command(const Arguments& args, int phase, Outgoing& out) {
  const std::vector<std::string>& words = args.positional();
  refuse_option(args, "--start");
  refuse_option(args, "--goal");
  refuse_option(args, "--query");
  aldmp::lcmt_phase_command& m = out.phase_command;
  m.value = 0.0;
  if (phase == aldmp::lcmt_phase_command::PAUSE || phase == aldmp::lcmt_phase_command::RESUME ||
      phase == aldmp::lcmt_phase_command::STOP) {
    refuse_option(args, "--arc-length");
    expect_words(args, 1, "no arguments");
    m.action = static_cast<std::int8_t>(phase);
  } else if (phase == aldmp::lcmt_phase_command::SPEED) {
    refuse_option(args, "--arc-length");
    expect_words(args, 2, "the speed scale: speed K");
    m.action = aldmp::lcmt_phase_command::SPEED;
    m.value = parse_number(words[1], "speed");
    out.description += " " + words[1];
  } else if (phase == aldmp::lcmt_phase_command::SEEK_PHASE) {  // "seek", and --arc-length
    if (args.has("--arc-length")) {
      expect_words(args, 1, "either a phase or --arc-length S");
      m.action = aldmp::lcmt_phase_command::SEEK_ARC_LENGTH;
      m.value = *args.real("--arc-length");
    } else {
      expect_words(args, 2, "the phase: seek PHASE (or seek --arc-length S)");
      m.action = aldmp::lcmt_phase_command::SEEK_PHASE;
      m.value = parse_number(words[1], "seek");
    }
  } else {
    throw UsageError("unknown action '" + words.front() +
                     "' (start, goal, pause, resume, stop, speed, seek)");
  }
}

Outgoing build_command(const Arguments& args) {
  const std::string& action = args.positional().front();
  const int target = wire::index_of(wire::kTargetActions, action);
  Outgoing out;
  out.description = action;
  if (target > 0) {
    build_target_command(args, target, out);
  } else {
    build_phase_command(args, wire::index_of(wire::kPhaseActions, action), out);
  }
  return out;
}

// Looks for the acknowledgement of (sender, sequence) in every status that arrives: each status
// carries the acknowledgements made since the previous one.
class AckWatch {
 public:
  AckWatch(std::int64_t sender, std::int64_t sequence) : sender_(sender), sequence_(sequence) {}
  void on_status(const lcm::ReceiveBuffer* buffer, const std::string&) {
    aldmp::lcmt_status status;
    try {
      if (status.decode(buffer->data, 0, static_cast<int>(buffer->data_size)) < 0) return;
    } catch (const std::exception&) {
      return;
    }
    ++statuses;
    if (statuses == 1) session = status.session;
    if (status.session != session) restarted_as = status.session;
    for (const aldmp::lcmt_ack& ack : status.acks) {
      if (ack.sender == sender_ && ack.sequence == sequence_) found = ack;
    }
  }
  long long statuses = 0;
  std::int64_t session = 0;       // of the first status: what a signed command is for
  std::int64_t restarted_as = 0;  // a later status of another session: aldmpd restarted
  std::optional<aldmp::lcmt_ack> found;

 private:
  std::int64_t sender_;
  std::int64_t sequence_;
};

// A sender id that no other run is likely to have (63 random bits, never 0).
std::int64_t random_sender() {
  std::uint64_t bits = 0;
  if (std::FILE* f = std::fopen("/dev/urandom", "rb")) {
    if (std::fread(&bits, sizeof bits, 1, f) != 1) bits = 0;
    std::fclose(f);
  }
  bits ^= static_cast<std::uint64_t>(Clock::now().time_since_epoch().count());
  const std::int64_t id = static_cast<std::int64_t>(bits >> 1);
  return id == 0 ? 1 : id;
}

// The key a command is signed with (none: unsigned) and the session it is for.
struct Signer {
  std::optional<aldmp::AuthKey> key;
  std::int64_t session = 0;
};

// --auth-key FILE, else the file env ALDMP_AUTH_KEY_FILE names, else none.
Signer signer_of(const Arguments& args) {
  Signer signer;
  std::string file = args.text("--auth-key").value_or("");
  if (file.empty()) {
    const char* named = std::getenv("ALDMP_AUTH_KEY_FILE");
    if (named != nullptr) file = named;
  }
  if (!file.empty()) signer.key = aldmp::load_auth_keys(file).front();
  return signer;
}

// Stamps `message` as command `sequence` of `sender`, sent at `utime`, signs it (with a key)
// and publishes its bytes.
template <typename Message>
void publish_stamped(lcm::LCM& lcm, const std::string& channel, std::int64_t utime,
                     std::int64_t sender, std::int64_t sequence, const Signer& signer,
                     Message& message) {
  message.utime = utime;
  message.sender = sender;
  message.sequence = sequence;
  message.session = 0;
  message.key_id = 0;
  std::fill(std::begin(message.mac), std::end(message.mac), std::uint8_t{0});
  std::vector<std::uint8_t> bytes(static_cast<std::size_t>(message.getEncodedSize()));
  message.encode(bytes.data(), 0, static_cast<int>(bytes.size()));
  if (signer.key) aldmp::sign_command(bytes.data(), bytes.size(), signer.session, *signer.key);
  lcm.publish(channel, bytes.data(), static_cast<unsigned>(bytes.size()));
}

// The command on its kind's channel (the option's, or aldmpd's default).
void publish(lcm::LCM& lcm, const Arguments& args, std::int64_t sender, std::int64_t sequence,
             const Signer& signer, Outgoing& out) {
  const std::int64_t now = epoch_microseconds();
  if (out.kind == Outgoing::Kind::kTarget) {
    publish_stamped(lcm, args.text("--target-channel").value_or(std::string(wire::kTargetChannel)),
                    now, sender, sequence, signer, out.target_command);
  } else if (out.kind == Outgoing::Kind::kPoseTarget) {
    publish_stamped(lcm,
                    args.text("--pose-channel").value_or(std::string(wire::kPoseTargetChannel)),
                    now, sender, sequence, signer, out.pose_command);
  } else {
    publish_stamped(lcm, args.text("--phase-channel").value_or(std::string(wire::kPhaseChannel)),
                    now, sender, sequence, signer, out.phase_command);
  }
}

// Prints what aldmpd answered to command `sequence`; returns the exit code (0 accepted, 1
// rejected).
int report_ack(const aldmp::lcmt_ack& ack, std::int64_t sequence, bool quiet) {
  if (ack.accepted) {
    if (!quiet) {
      std::cout << "accepted #" << sequence << " " << ack.command << " (after tick " << ack.tick
                << ")\n";
    }
    return 0;
  }
  std::cerr << "aldmp send: rejected #" << sequence << " " << ack.command << ": " << ack.reason
            << "\n";
  if (ack.code == static_cast<std::int8_t>(aldmp::Rejection::kNotSigned)) {
    std::cerr << "aldmp send: aldmpd authenticates commands: give its key (--auth-key FILE or "
                 "env ALDMP_AUTH_KEY_FILE)\n";
  }
  return 1;
}

// Waits for the acknowledgement of `sequence`; the exit code (0 accepted, 1 otherwise).
int await_ack(lcm::LCM& lcm, AckWatch& watch, Clock::time_point deadline, std::int64_t sequence,
              const std::string& description, const std::string& status_channel, bool quiet) {
  const bool acknowledged = handle_until(lcm, deadline, [&] { return watch.found.has_value(); });
  if (!acknowledged) {
    std::cerr << "aldmp send: sent #" << sequence << " " << description << " but "
              << (watch.statuses == 0
                      ? "no status came from aldmpd on " + status_channel +
                            " (is it running, on this LCM URL?)"
                      : std::string("aldmpd did not acknowledge it within the timeout"))
              << "\n";
    if (watch.restarted_as != 0) {
      std::cerr << "aldmp send: aldmpd restarted meanwhile (session " << watch.session << ", now "
                << watch.restarted_as << "): send again\n";
    }
    return 1;
  }
  if (watch.found->code == static_cast<std::int8_t>(aldmp::Rejection::kStaleSession)) {
    report_ack(*watch.found, sequence, quiet);
    std::cerr << "aldmp send: aldmpd restarted after its status was read (session " << watch.session
              << "): send again\n";
    return 1;
  }
  return report_ack(*watch.found, sequence, quiet);
}

}  // namespace

// ------------------------------------------------------------------------------------------
int aldmp_send_main(int argc, char** argv) {
  const CommandSpec& spec = send_spec();
  const Arguments args = Arguments::parse(spec, argc, argv);
  if (args.help()) {
    std::cout << aldmp::cli::help_text(spec);
    return 0;
  }
  if (args.positional().empty()) throw UsageError("expected an action (start, goal, pause, ...)");
  Outgoing out = build_command(args);
  Signer signer = signer_of(args);  // the key file checked before anything is sent
  const auto timeout = std::chrono::duration_cast<Clock::duration>(
      std::chrono::duration<double>(positive_seconds(args, "--timeout", 2.0)));
  const std::string status_channel =
      args.text("--status-channel").value_or(std::string(wire::kStatusChannel));
  const bool quiet = args.has("--quiet");
  const bool wait = !args.has("--no-wait");

  const std::int64_t sender = args.has("--sender")
                                  ? parse_int64(*args.text("--sender"), "--sender", INT64_MIN)
                                  : random_sender();
  const std::int64_t sequence =
      args.has("--sequence") ? parse_int64(*args.text("--sequence"), "--sequence", 1) : 1;

  lcm::LCM lcm(lcm_url(args));
  check_lcm(lcm, lcm_url(args));
  AckWatch watch(sender, sequence);
  // Plain-function subscriptions: LCM's member-function ones crash under GCC's
  // -fsanitize=vptr (a pointer-to-member call through its template).
  lcm.subscribeFunction(
      status_channel,
      +[](const lcm::ReceiveBuffer* buffer, const std::string& channel, AckWatch* w) {
        w->on_status(buffer, channel);
      },
      &watch);

  // A status first (unless --no-wait without a key): aldmpd is there, and over tcpq its
  // subscriptions have reached LCM's hub (they precede its statuses on its connection): a command
  // published at once could be relayed before a freshly started aldmpd listens, and be lost.
  // A signed command needs the session the status names.
  const Clock::time_point deadline = Clock::now() + timeout;
  if (wait || signer.key) handle_until(lcm, deadline, [&] { return watch.statuses > 0; });
  if (signer.key) {
    if (watch.statuses == 0) {
      std::cerr << "aldmp send: no status came from aldmpd on " << status_channel
                << " within the timeout: a signed command needs its session; nothing sent\n";
      return 1;
    }
    signer.session = watch.session;
  }
  publish(lcm, args, sender, sequence, signer, out);
  if (!wait) {
    if (!quiet) std::cout << "sent #" << sequence << " " << out.description << "\n";
    return 0;
  }
  return await_ack(lcm, watch, deadline, sequence, out.description, status_channel, quiet);
}

// ------------------------------------------------------------------------------------- echo
namespace {

const CommandSpec& echo_spec() {
  static const CommandSpec spec{
      "echo",
      "[--channel C] [--count N] [options]",
      "Print the messages of aldmpd's LCM channels, one JSON object per line.",
      "Decodes every aldmp type (setpoints, pose setpoints, status, commands, pose targets) by\n"
      "its fingerprint; a message of another type prints as {\"channel\": ..., \"type\": null,\n"
      "\"size\": N}, one of an aldmp type that does not decode with \"error\": \"malformed: "
      "...\".\n"
      "Non-finite numbers print as null. In pose mode: --channel ALDMP_POSE_SETPOINT (position,\n"
      "orientation w,x,y,z, linear and angular velocity and acceleration).\n"
      "Exit 0 after --count messages, 1 if --timeout passes first.",
      {
          {"--channel", "-c", "C", "channel or regular expression (default ALDMP_SETPOINT)"},
          {"--count", "-n", "N", "exit after N messages (default: run until interrupted)"},
          {"--timeout", "", "SEC", "exit 1 if fewer than N messages came in this time"},
          {"--lcm-url", "", "URL", "LCM URL (default: LCM's own, env LCM_DEFAULT_URL)"},
      },
      0,
      0};
  return spec;
}

struct Printer {
  long long printed = 0;
  void on_message(const lcm::ReceiveBuffer* buffer, const std::string& channel) {
    std::cout << to_json(channel, *buffer) << "\n";
    ++printed;
  }
};

}  // namespace

int aldmp_echo_main(int argc, char** argv) {
  const CommandSpec& spec = echo_spec();
  const Arguments args = Arguments::parse(spec, argc, argv);
  if (args.help()) {
    std::cout << aldmp::cli::help_text(spec);
    return 0;
  }
  const auto count = args.integer("--count", 1);
  const std::string channel = args.text("--channel").value_or(std::string(wire::kSetpointChannel));
  lcm::LCM lcm(lcm_url(args));
  check_lcm(lcm, lcm_url(args));
  Printer printer;
  lcm.subscribeFunction(
      channel,
      +[](const lcm::ReceiveBuffer* buffer, const std::string& name, Printer* p) {
        p->on_message(buffer, name);
      },
      &printer);
  const auto deadline =
      args.has("--timeout")
          ? Clock::now() +
                std::chrono::duration_cast<Clock::duration>(
                    std::chrono::duration<double>(positive_seconds(args, "--timeout", 1.0)))
          : Clock::time_point::max();
  const bool complete =
      handle_until(lcm, deadline, [&] { return count && printer.printed >= *count; });
  std::cout.flush();
  if (!complete) {
    std::cerr << "aldmp echo: " << printer.printed << " message(s) on " << channel
              << " before the timeout\n";
    return 1;
  }
  return 0;
}

// ----------------------------------------------------------------------------------- keygen
namespace {

const CommandSpec& keygen_spec() {
  static const CommandSpec spec{
      "keygen",
      "-o FILE [--key-id N] [--force]",
      "Write a new random key for authenticated commands (docs/daemon.md).",
      "32 random bytes from the OS (libsodium), as the line '<key id> <64 hex digits>' with a\n"
      "comment, in FILE with mode 0600, written atomically; an existing FILE is kept unless\n"
      "--force. aldmpd --auth-key FILE (auth.key_file) verifies with every key of the file,\n"
      "aldmp send --auth-key FILE and aldmp.Client(auth_key_file=FILE) sign with its first.\n"
      "Rotation: a new key with another id (--key-id 2) added to the daemon's file, the senders\n"
      "moved to it, the old line removed. The key is never printed.",
      {
          {"--output", "-o", "FILE", "the key file to write"},
          {"--key-id", "", "N", "the key's id, 1 .. 2147483647 (default 1)"},
          {"--force", "", "", "replace an existing FILE"},
      },
      0,
      0};
  return spec;
}

}  // namespace

int aldmp_keygen_main(int argc, char** argv) {
  const CommandSpec& spec = keygen_spec();
  const Arguments args = Arguments::parse(spec, argc, argv);
  if (args.help()) {
    std::cout << aldmp::cli::help_text(spec);
    return 0;
  }
  const std::optional<std::string> output = args.text("--output");
  if (!output || output->empty()) throw UsageError("-o FILE is needed: where to write the key");
  const int id = args.integer("--key-id", 1, 2147483647).value_or(1);
  aldmp::AuthKey key = aldmp::generate_auth_key(id);
  aldmp::write_auth_key_file(*output, key, args.has("--force"));
  std::fill(key.bytes.begin(), key.bytes.end(), std::uint8_t{0});
  std::cout << "wrote key id " << id << " to " << *output << " (mode 0600)\n";
  return 0;
}
