// The pose-mode part of the command intake: lcmt_pose_target (lcmtypes/lcmt_pose_target.lcm)
// decoded straight from the bytes with the bounds of lcm_wire.hpp (fixed-size fields and one
// bounded name: nothing allocates, nothing throws while decoding), validated, and handed to the
// tick as a Command whose start_position / goal hold x, y, z, qw, qx, qy, qz.
#include <cmath>
#include <cstdio>

#include "aldmp/executive/executive_node.hpp"
#include "aldmp/executive/pose_executive.hpp"
#include "aldmp/pose.hpp"
#include "lcm_wire.hpp"

namespace aldmp {
namespace {

struct PoseTargetMessage {
  std::int64_t utime = 0, sender = 0, sequence = 0, session = 0;
  std::int32_t key_id = 0;
  std::int8_t action = 0;
  std::array<char, kMaxNameBytes> primitive{};
  std::size_t primitive_length = 0;
  std::int8_t has_start = 0, has_goal = 0;
  std::array<double, 3> start_position{}, goal_position{};
  std::array<double, 4> start_orientation{}, goal_orientation{};
};

template <std::size_t N>
bool read_fixed(detail::WireReader& in, std::array<double, N>& out) noexcept {
  for (double& value : out) {
    if (!in.f64(value)) return false;
  }
  return true;
}

std::string text(double value) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.10g", value);
  return buffer;
}

}  // namespace

void CommandIntake::on_pose_target(const void* data, std::size_t size) noexcept {
  try {
    handle_pose_target(data, size);
  } catch (...) {  // only std::bad_alloc can come here (rejection strings)
    ++decode_errors_target_;
  }
}

bool CommandIntake::take_pose(const Command& command, const char* verb, std::string_view name,
                              const char* field, const std::array<double, 3>& position,
                              const std::array<double, 4>& orientation,
                              std::array<double, kMaxCommandDofs>& out) {
  static constexpr const char* kNames[kPoseValues] = {"x", "y", "z", "qw", "qx", "qy", "qz"};
  std::array<double, kPoseValues> values{position[0],    position[1],    position[2],
                                         orientation[0], orientation[1], orientation[2],
                                         orientation[3]};
  for (int j = 0; j < kPoseValues; ++j) {
    if (!std::isfinite(values[static_cast<std::size_t>(j)])) {
      reject(
          command, verb, name, Rejection::kNonFinite,
          std::string(field) + "." + kNames[j] + " = " + text(values[static_cast<std::size_t>(j)]));
      return false;
    }
  }
  const double norm = std::sqrt(values[3] * values[3] + values[4] * values[4] +
                                values[5] * values[5] + values[6] * values[6]);
  if (!(std::abs(norm - 1.0) <= kQuaternionNormTolerance)) {
    reject(command, verb, name, Rejection::kOutOfRange,
           std::string(field) + " orientation |q| = " + text(norm) + " (a unit quaternion within " +
               text(kQuaternionNormTolerance) + " is needed)");
    return false;
  }
  for (int j = 3; j < kPoseValues; ++j) values[static_cast<std::size_t>(j)] /= norm;
  for (int j = 0; j < kPoseValues; ++j)
    out[static_cast<std::size_t>(j)] = values[static_cast<std::size_t>(j)];
  return true;
}

void CommandIntake::handle_pose_target(const void* data, std::size_t size) {
  AuthTrailer trailer;
  const AuthCheck check = verify(data, size, trailer);  // before anything else is read
  PoseTargetMessage m;
  detail::WireReader in(data, size);
  const bool header = in.command_header(pose_target_hash_, m.utime, m.sender, m.sequence);
  const bool complete = header && in.i8(m.action) && in.string(m.primitive, m.primitive_length) &&
                        in.i8(m.has_start) && read_fixed(in, m.start_position) &&
                        read_fixed(in, m.start_orientation) && in.i8(m.has_goal) &&
                        read_fixed(in, m.goal_position) && read_fixed(in, m.goal_orientation) &&
                        in.auth_trailer(m.session, m.key_id) && in.finish();
  Command command = command_of(m.sender, m.sequence, CommandKind::kStart);
  if (!complete) {
    ++decode_errors_target_;
    if (header)
      reject(command, "pose target", {}, Rejection::kMalformed, detail::to_string(in.error()));
    return;
  }
  const std::string_view name(m.primitive.data(), m.primitive_length);
  if (!authorized(command, wire::name_of(wire::kTargetActions, m.action).data(), name, check,
                  trailer, false)) {
    return;
  }
  if (m.action == lcmt_pose_target::SET_GOAL) command.kind = CommandKind::kSetGoal;
  const char* verb = to_string(command.kind);
  if (m.action != lcmt_pose_target::START && m.action != lcmt_pose_target::SET_GOAL) {
    reject(command, "pose target", {}, Rejection::kUnknownAction,
           "action " + std::to_string(m.action) + " (START = 1, SET_GOAL = 2)");
    return;
  }
  if (!sequence_ok(command, verb, name)) return;
  const bool start = command.kind == CommandKind::kStart;
  if (!name.empty() || start) {
    command.primitive = executive_.find_primitive(name);
    if (command.primitive < 0) {
      std::string loaded;
      for (int i = 0; i < executive_.primitive_count() && i < 20; ++i) {
        loaded += (i ? ", " : "") + executive_.primitive_name(i);
      }
      reject(command, verb, name, Rejection::kUnknownPrimitive,
             "'" + std::string(name.substr(0, 64)) + "' (loaded: " + loaded + ")");
      return;
    }
  }
  if (start && m.has_start != 0) {
    if (!take_pose(command, verb, name, "start", m.start_position, m.start_orientation,
                   command.start_position)) {
      return;
    }
    command.has_start = true;
  }
  if (m.has_goal != 0) {
    if (!take_pose(command, verb, name, "goal", m.goal_position, m.goal_orientation, command.goal))
      return;
    command.has_goal = true;
  } else if (!start) {
    reject(command, verb, name, Rejection::kNotApplicable,
           "SET_GOAL without a goal (has_goal false)");
    return;
  }
  submit(command, verb, name);
}

}  // namespace aldmp
