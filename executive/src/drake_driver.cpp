#include "aldmp/executive/drake_driver.hpp"

#include <algorithm>
#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <cstring>

#include "aldmp/lcmt_robot_state.hpp"
#include "drake/lcmt_iiwa_command.hpp"
#include "drake/lcmt_iiwa_status.hpp"
#include "drake/lcmt_panda_command.hpp"
#include "drake/lcmt_panda_status.hpp"
#include "lcm_wire.hpp"

namespace aldmp {

const char* to_string(Driver driver) noexcept {
  switch (driver) {
    case Driver::kAldmp: return "aldmp";
    case Driver::kIiwa: return "iiwa";
    case Driver::kPanda: return "panda";
  }
  return "?";
}

}  // namespace aldmp

namespace aldmp::drake_driver {

const char* to_string(DecodeError error) noexcept {
  switch (error) {
    case DecodeError::kNone: return "";
    case DecodeError::kTruncated: return "truncated";
    case DecodeError::kFingerprint: return "wrong fingerprint";
    case DecodeError::kBadCount: return "bad array count";
    case DecodeError::kNotFinite: return "not finite";
    case DecodeError::kTooLarge: return "beyond 1e6";
    case DecodeError::kTrailingBytes: return "trailing bytes";
    case DecodeError::kBadString: return "bad string";
  }
  return "unknown";
}

std::size_t describe(const Refusal& r, char* out, std::size_t capacity) noexcept {
  if (out == nullptr || capacity == 0) return 0;
  const auto whole = static_cast<long long>(r.integer);
  int n = 0;
  switch (r.error) {
    case DecodeError::kNone: n = std::snprintf(out, capacity, "%s", ""); break;
    case DecodeError::kTruncated:
      n = std::snprintf(out, capacity, "%s: truncated (the message has %lld bytes)", r.field,
                        whole);
      break;
    case DecodeError::kFingerprint:
      n = std::snprintf(out, capacity,
                        "fingerprint = 0x%016" PRIx64 ": another type (or another version of it)",
                        static_cast<std::uint64_t>(r.integer));
      break;
    case DecodeError::kBadCount:
      n = std::strcmp(r.field, "num_joint_names") == 0
              ? std::snprintf(out, capacity, "%s = %lld: neither 0 nor num_dofs", r.field, whole)
              : std::snprintf(out, capacity, "%s = %lld: outside [1, %d]", r.field, whole,
                              kMaxCommandDofs);
      break;
    case DecodeError::kBadString:
      n = std::snprintf(out, capacity,
                        "%s: bad string (empty, over %zu bytes with its NUL, or without the NUL)",
                        r.field, kMaxRobotStateText);
      break;
    case DecodeError::kNotFinite:
      n = std::snprintf(out, capacity, "%s[%d] = %g: not finite", r.field, r.index, r.value);
      break;
    case DecodeError::kTooLarge:
      n = std::snprintf(out, capacity, "%s[%d] = %g: beyond %g", r.field, r.index, r.value,
                        kMaxDriverValue);
      break;
    case DecodeError::kTrailingBytes:
      n = std::snprintf(out, capacity, "trailing bytes after %s (the message has %lld bytes)",
                        r.field, whole);
      break;
  }
  if (n < 0) {
    out[0] = '\0';
    return 0;
  }
  return std::min(static_cast<std::size_t>(n), capacity - 1);
}

std::string to_string(const Refusal& refusal) {
  std::array<char, 160> text{};
  const std::size_t length = describe(refusal, text.data(), text.size());
  return {text.data(), length};
}

namespace {

// detail::WireReader with the field that failed and the value found, in a Refusal.
class FieldReader {
 public:
  FieldReader(const void* data, std::size_t size, Refusal& why) noexcept
      : in_(data, size), size_(data == nullptr ? 0 : size), why_(why) {
    why_ = Refusal{};
  }

  bool fingerprint(std::int64_t expected) noexcept {
    std::int64_t hash = 0;
    if (!in_.i64(hash)) return truncated("fingerprint");
    if (hash == expected) return true;
    why_.error = DecodeError::kFingerprint;
    why_.field = "fingerprint";
    why_.integer = hash;
    return false;
  }
  bool i64(const char* field, std::int64_t& out) noexcept {
    return in_.i64(out) || truncated(field);
  }
  bool i8(const char* field, std::int8_t& out) noexcept { return in_.i8(out) || truncated(field); }
  bool f64(const char* field, double& out) noexcept { return in_.f64(out) || truncated(field); }
  // An LCM string of at most kMaxRobotStateText bytes with its NUL.
  bool string(const char* field, RobotStateText& out, std::size_t& length) noexcept {
    if (in_.string(out, length)) return true;
    if (in_.error() == detail::WireError::kTruncated) return truncated(field);
    why_.error = DecodeError::kBadString;
    why_.field = field;
    return false;
  }
  // num_joints: in [1, kMaxCommandDofs].
  bool count(const char* field, std::int32_t& out) noexcept {
    if (!in_.i32(out)) return truncated(field);
    if (out >= 1 && out <= kMaxCommandDofs) return true;
    why_.error = DecodeError::kBadCount;
    why_.field = field;
    why_.integer = out;
    return false;
  }
  // An array count that is 0 or `count`.
  bool names_count(const char* field, std::int32_t& out, std::int32_t count) noexcept {
    if (!in_.i32(out)) return truncated(field);
    if (out == 0 || out == count) return true;
    why_.error = DecodeError::kBadCount;
    why_.field = field;
    why_.integer = out;
    return false;
  }
  // `count` doubles; if `checked`, each finite and within kMaxDriverValue.
  bool joints(const char* field, JointArray& out, std::int32_t count, bool checked) noexcept {
    for (std::int32_t j = 0; j < count; ++j) {
      double& value = out[static_cast<std::size_t>(j)];
      if (!in_.f64(value)) return truncated(field);
      if (checked && !(std::abs(value) <= kMaxDriverValue)) {
        why_.error = std::isfinite(value) ? DecodeError::kTooLarge : DecodeError::kNotFinite;
        why_.field = field;
        why_.index = j;
        why_.value = value;
        return false;
      }
    }
    return true;
  }
  // `last`: the name of the last field, for the refusal.
  bool finish(const char* last) noexcept {
    if (in_.finish()) return true;
    why_.error = DecodeError::kTrailingBytes;
    why_.field = last;
    why_.integer = static_cast<std::int64_t>(size_);
    return false;
  }

 private:
  bool truncated(const char* field) noexcept {
    why_.error = DecodeError::kTruncated;
    why_.field = field;
    why_.integer = static_cast<std::int64_t>(size_);
    return false;
  }

  detail::WireReader in_;
  std::size_t size_;
  Refusal& why_;
};

struct JointField {
  const char* name;
  JointArray* values;
  bool checked;
};

// Big-endian writes, as lcm-gen's __*_encode_array (the caller checked the room).
class WireWriter {
 public:
  explicit WireWriter(std::uint8_t* at) noexcept : at_(at) {}
  void u64(std::uint64_t value) noexcept {
    for (int i = 0; i < 8; ++i) *at_++ = static_cast<std::uint8_t>(value >> (56 - 8 * i));
  }
  void i64(std::int64_t value) noexcept {
    std::uint64_t bits = 0;
    std::memcpy(&bits, &value, sizeof bits);
    u64(bits);
  }
  void i32(std::int32_t value) noexcept {
    std::uint32_t bits = 0;
    std::memcpy(&bits, &value, sizeof bits);
    for (int i = 0; i < 4; ++i) *at_++ = static_cast<std::uint8_t>(bits >> (24 - 8 * i));
  }
  void i8(std::int8_t value) noexcept {
    std::memcpy(at_, &value, 1);
    ++at_;
  }
  void f64(double value) noexcept {
    std::uint64_t bits = 0;
    std::memcpy(&bits, &value, sizeof bits);
    u64(bits);
  }
  void joints(const JointArray& values, std::int32_t count) noexcept {
    for (std::int32_t j = 0; j < count; ++j) f64(values[static_cast<std::size_t>(j)]);
  }

 private:
  std::uint8_t* at_;
};

// Where a command of `size` bytes goes, or nullptr if it does not fit or num_joints is bad.
std::uint8_t* command_room(void* buffer, int offset, int maxlen, std::int32_t num_joints,
                           int size) noexcept {
  if (buffer == nullptr || offset < 0 || num_joints < 0 || num_joints > kMaxCommandDofs ||
      maxlen < size) {
    return nullptr;
  }
  return static_cast<std::uint8_t*>(buffer) + offset;
}

int joint_bytes(std::int32_t num_joints) noexcept {
  return num_joints < 0 || num_joints > kMaxCommandDofs ? 0 : 8 * num_joints;
}

}  // namespace

bool decode(const void* data, std::size_t size, IiwaStatus& out, Refusal& why) noexcept {
  FieldReader in(data, size, why);
  if (!in.fingerprint(::drake::lcmt_iiwa_status::getHash()) || !in.i64("utime", out.utime) ||
      !in.count("num_joints", out.num_joints)) {
    return false;
  }
  const JointField fields[] = {
      {"joint_position_measured", &out.joint_position_measured, true},
      {"joint_velocity_estimated", &out.joint_velocity_estimated, true},
      {"joint_position_commanded", &out.joint_position_commanded, true},
      {"joint_position_ipo", &out.joint_position_ipo, false},
      {"joint_torque_measured", &out.joint_torque_measured, false},
      {"joint_torque_commanded", &out.joint_torque_commanded, false},
      {"joint_torque_external", &out.joint_torque_external, true},
  };
  for (const JointField& f : fields) {
    if (!in.joints(f.name, *f.values, out.num_joints, f.checked)) return false;
  }
  return in.finish("joint_torque_external");
}

bool decode(const void* data, std::size_t size, PandaStatus& out, Refusal& why) noexcept {
  FieldReader in(data, size, why);
  if (!in.fingerprint(::drake::lcmt_panda_status::getHash()) || !in.i64("utime", out.utime) ||
      !in.count("num_joints", out.num_joints)) {
    return false;
  }
  const JointField fields[] = {
      {"joint_position", &out.joint_position, true},
      {"joint_position_desired", &out.joint_position_desired, false},
      {"joint_velocity", &out.joint_velocity, true},
      {"joint_velocity_desired", &out.joint_velocity_desired, false},
      {"joint_acceleration_desired", &out.joint_acceleration_desired, false},
      {"joint_torque", &out.joint_torque, false},
      {"joint_torque_desired", &out.joint_torque_desired, false},
      {"joint_torque_external", &out.joint_torque_external, true},
  };
  for (const JointField& f : fields) {
    if (!in.joints(f.name, *f.values, out.num_joints, f.checked)) return false;
  }
  return in.f64("control_command_success_rate", out.control_command_success_rate) &&
         in.i8("robot_mode", out.robot_mode) && in.i64("robot_utime", out.robot_utime) &&
         in.i8("control_mode", out.control_mode) && in.finish("control_mode");
}

bool decode(const void* data, std::size_t size, RobotStateMessage& out, Refusal& why) noexcept {
  FieldReader in(data, size, why);
  if (!in.fingerprint(::aldmp::lcmt_robot_state::getHash()) || !in.i64("utime", out.utime) ||
      !in.string("robot_id", out.robot_id, out.robot_id_length) ||
      !in.count("num_dofs", out.num_dofs) ||
      !in.joints("position", out.position, out.num_dofs, true) ||
      !in.joints("velocity", out.velocity, out.num_dofs, true) ||
      !in.names_count("num_joint_names", out.num_joint_names, out.num_dofs)) {
    return false;
  }
  std::size_t length = 0;
  for (std::int32_t k = 0; k < out.num_joint_names; ++k) {
    if (!in.string("joint_names", out.joint_names[static_cast<std::size_t>(k)], length))
      return false;
  }
  return in.finish(out.num_joint_names > 0 ? "joint_names" : "num_joint_names");
}

namespace {

RobotState robot_state(std::int64_t utime, std::int32_t num_joints, const JointArray& position,
                       const JointArray& velocity, std::int64_t received_ns) noexcept {
  RobotState state;
  state.received_ns = received_ns;
  state.utime = utime > 0 ? utime : 0;
  const int joints = std::clamp(num_joints, 0, kMaxCommandDofs);
  for (int j = 0; j < joints; ++j) {
    const auto i = static_cast<std::size_t>(j);
    state.position[i] = position[i];
    state.velocity[i] = velocity[i];
  }
  return state;
}

}  // namespace

RobotState to_robot_state(const IiwaStatus& status, std::int64_t received_ns) noexcept {
  RobotState state = robot_state(status.utime, status.num_joints, status.joint_position_measured,
                                 status.joint_velocity_estimated, received_ns);
  state.has_commanded = true;
  state.commanded = status.joint_position_commanded;
  state.has_torque = true;
  state.external_torque = status.joint_torque_external;
  return state;
}

RobotState to_robot_state(const PandaStatus& status, std::int64_t received_ns) noexcept {
  RobotState state = robot_state(status.utime, status.num_joints, status.joint_position,
                                 status.joint_velocity, received_ns);
  state.has_torque = true;
  state.external_torque = status.joint_torque_external;
  return state;
}

RobotState to_robot_state(const RobotStateMessage& message, std::int64_t received_ns) noexcept {
  RobotState state =
      robot_state(message.utime, message.num_dofs, message.position, message.velocity, received_ns);
  state.utime = message.utime;  // aldmp's own: as sent (the robot loop takes <= 0 as none)
  return state;
}

// fingerprint, utime, num_joints, joint_position, num_torques (joint_torque empty).
int IiwaCommand::getEncodedSize() const noexcept { return 8 + 8 + 4 + joint_bytes(num_joints) + 4; }

int IiwaCommand::encode(void* buffer, int offset, int maxlen) const noexcept {
  const int size = getEncodedSize();
  std::uint8_t* at = command_room(buffer, offset, maxlen, num_joints, size);
  if (at == nullptr) return -1;
  WireWriter out(at);
  out.i64(::drake::lcmt_iiwa_command::getHash());
  out.i64(utime);
  out.i32(num_joints);
  out.joints(joint_position, num_joints);
  out.i32(0);  // num_torques
  return size;
}

// fingerprint, utime, num_joint_position and its array, num_joint_velocity (0),
// num_joint_torque (0), control_mode_expected.
int PandaCommand::getEncodedSize() const noexcept {
  return 8 + 8 + 4 + joint_bytes(num_joints) + 4 + 4 + 1;
}

int PandaCommand::encode(void* buffer, int offset, int maxlen) const noexcept {
  const int size = getEncodedSize();
  std::uint8_t* at = command_room(buffer, offset, maxlen, num_joints, size);
  if (at == nullptr) return -1;
  WireWriter out(at);
  out.i64(::drake::lcmt_panda_command::getHash());
  out.i64(utime);
  out.i32(num_joints);
  out.joints(joint_position, num_joints);
  out.i32(0);  // num_joint_velocity
  out.i32(0);  // num_joint_torque
  out.i8(kControlModePosition);
  return size;
}

}  // namespace aldmp::drake_driver
