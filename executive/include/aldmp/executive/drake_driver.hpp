#pragma once
// Drake's robot driver protocol on the wire (lcmtypes/drake/, issue 23): the statuses of
// drake-iiwa-driver (drake.lcmt_iiwa_status) and drake-franka-driver (drake.lcmt_panda_status)
// decoded straight from the bytes, and their position commands (lcmt_iiwa_command,
// lcmt_panda_command) encoded into a caller's buffer, byte for byte as lcm-gen's encode() writes
// them. Like lcm_wire.hpp for aldmp's own commands: the fingerprint and every array count are
// checked against the bytes left and kMaxCommandDofs before anything is read; nothing
// allocates, nothing throws. (lcm-gen's decode resizes its vectors to whatever count arrives.)
#include <array>
#include <cstddef>
#include <cstdint>
#include <string>

#include "aldmp/executive/command.hpp"
#include "aldmp/executive/executive.hpp"

namespace aldmp {

// The robot driver aldmpd runs beside (docs/daemon.md, "With a KUKA iiwa / Franka Panda
// driver"): aldmp's own protocol (lcmt_robot_state in, lcmt_setpoint out), or Drake's LCM
// driver protocol of drake-iiwa-driver or drake-franka-driver (lcmtypes/drake/).
enum class Driver : std::uint8_t { kAldmp, kIiwa, kPanda };
const char* to_string(Driver driver) noexcept;  // "aldmp", "iiwa", "panda"

}  // namespace aldmp

namespace aldmp::drake_driver {

// lcmt_panda_status' constants (the command's control_mode_expected takes the same bits).
inline constexpr std::int8_t kControlModePosition = 1;
inline constexpr std::int8_t kControlModeVelocity = 2;
inline constexpr std::int8_t kControlModeTorque = 4;

enum class DecodeError : std::uint8_t {
  kNone,
  kTruncated,      // fewer bytes than the fields need
  kFingerprint,    // not this type (or another version of it)
  kBadCount,       // num_joints outside [1, kMaxCommandDofs]
  kNotFinite,      // NaN or Inf in a field aldmp uses
  kTooLarge,       // |value| beyond kMaxDriverValue in a field aldmp uses
  kTrailingBytes,  // bytes after the last field
  kBadString,      // a string's length < 1, beyond its bound, or without its NUL
};
const char* to_string(DecodeError error) noexcept;

// The bound on the values aldmp takes from a status (as CommandIntake's kMaxRobotValue).
inline constexpr double kMaxDriverValue = 1e6;

// Why a message was refused: what, in which field (Drake's name), and the value found there.
struct Refusal {
  DecodeError error = DecodeError::kNone;
  const char* field = "";    // a static string: "num_joints", "joint_velocity_estimated", ...
  int index = -1;            // the array element, for kNotFinite and kTooLarge
  std::int64_t integer = 0;  // kBadCount: the count; kFingerprint: the fingerprint found;
                             // kTruncated, kTrailingBytes: the message's size in bytes
  double value = 0.0;        // kNotFinite, kTooLarge: the value
};
// "num_joints = -1: outside [1, 32]", "joint_velocity_estimated[3] = nan: not finite", ...
// Written NUL-terminated into `out` (cut to `capacity`); returns the length. No allocation.
std::size_t describe(const Refusal& refusal, char* out, std::size_t capacity) noexcept;
std::string to_string(const Refusal& refusal);  // the same, for code off the real-time path

using JointArray = std::array<double, kMaxCommandDofs>;

// drake.lcmt_iiwa_status, its fields in Drake's names. Checked: num_joints in
// [1, kMaxCommandDofs]; finite and |x| <= kMaxDriverValue in the fields aldmp uses
// (joint_position_measured, joint_velocity_estimated, joint_position_commanded,
// joint_torque_external). The others are carried as they came: the driver sends
// joint_position_ipo as NaN outside FRI's commanding states.
struct IiwaStatus {
  std::int64_t utime = 0;  // -1 until the driver's clock synchronization has its samples
  std::int32_t num_joints = 0;
  JointArray joint_position_measured{};
  JointArray joint_velocity_estimated{};
  JointArray joint_position_commanded{};
  JointArray joint_position_ipo{};
  JointArray joint_torque_measured{};
  JointArray joint_torque_commanded{};
  JointArray joint_torque_external{};

  bool stamped() const noexcept { return utime > 0; }
};

// drake.lcmt_panda_status. Checked as IiwaStatus in joint_position, joint_velocity and
// joint_torque_external; robot_mode and control_mode are carried as sent (drake-franka-driver
// leaves control_mode 0).
struct PandaStatus {
  std::int64_t utime = 0;  // wall clock of the driver [us since the epoch]
  std::int32_t num_joints = 0;
  JointArray joint_position{};
  JointArray joint_position_desired{};
  JointArray joint_velocity{};
  JointArray joint_velocity_desired{};
  JointArray joint_acceleration_desired{};
  JointArray joint_torque{};
  JointArray joint_torque_desired{};
  JointArray joint_torque_external{};
  double control_command_success_rate = 0.0;
  std::int8_t robot_mode = 0;  // kOther 0, kIdle 1, kMove 2, kGuiding 3, kReflex 4, ...
  std::int64_t robot_utime = 0;
  std::int8_t control_mode = 0;  // a mask of kControlMode*

  bool stamped() const noexcept { return utime > 0; }
};

// The whole message in [data, data + size) into `out`; false with `why` if it is refused
// (then `out` is partly written and must not be used). Any thread; noexcept, no allocation.
bool decode(const void* data, std::size_t size, IiwaStatus& out, Refusal& why) noexcept;
bool decode(const void* data, std::size_t size, PandaStatus& out, Refusal& why) noexcept;

// aldmp's own lcmt_robot_state (lcmtypes/lcmt_robot_state.lcm), decoded and checked as the
// statuses above: num_dofs in [1, kMaxCommandDofs], num_joint_names 0 or num_dofs, every string
// at most kMaxRobotStateText bytes with its NUL, position and velocity finite and within
// kMaxDriverValue. The one decoder of the type: aldmpd's intake (CommandIntake::on_robot_state)
// and `aldmp fit`/`aldmp record` use it. About 9 KB: not for a real-time thread's stack.
inline constexpr std::size_t kMaxRobotStateText = 256;  // bytes, the NUL included
using RobotStateText = std::array<char, kMaxRobotStateText>;
struct RobotStateMessage {
  std::int64_t utime = 0;
  RobotStateText robot_id{};  // NUL-terminated
  std::size_t robot_id_length = 0;
  std::int32_t num_dofs = 0;
  JointArray position{};
  JointArray velocity{};
  std::int32_t num_joint_names = 0;
  std::array<RobotStateText, kMaxCommandDofs> joint_names{};  // NUL-terminated
};
bool decode(const void* data, std::size_t size, RobotStateMessage& out, Refusal& why) noexcept;

// aldmp's measured state: position and velocity (iiwa: measured, estimated), and the utime,
// 0 ("not stamped", which the robot loop does not order) while the driver's is <= 0. The iiwa's
// joint_position_commanded is the commanded position (the first setpoint holds there); both
// carry joint_torque_external (phase stopping on a push, robot.torque).
RobotState to_robot_state(const IiwaStatus& status, std::int64_t received_ns) noexcept;
RobotState to_robot_state(const PandaStatus& status, std::int64_t received_ns) noexcept;
RobotState to_robot_state(const RobotStateMessage& message, std::int64_t received_ns) noexcept;

// drake.lcmt_iiwa_command in position mode: utime, num_joints, joint_position, num_torques 0.
// (The driver takes a command with utime -1 for none.) Has lcm-gen's encode() signature, so
// SetpointSender::send encodes it into its slot in the tick.
struct IiwaCommand {
  std::int64_t utime = 0;
  std::int32_t num_joints = 0;  // [0, kMaxCommandDofs]
  JointArray joint_position{};

  int getEncodedSize() const noexcept;
  // Writes the message at buffer + offset; the bytes written, or -1 if maxlen - offset is too
  // small or num_joints is outside [0, kMaxCommandDofs].
  int encode(void* buffer, int offset, int maxlen) const noexcept;
};

// drake.lcmt_panda_command in position mode: control_mode_expected = kControlModePosition,
// num_joint_position = num_joints, num_joint_velocity = num_joint_torque = 0. utime must be
// the wall clock: drake-franka-driver drops commands older than its expiry (0.1 s by default).
struct PandaCommand {
  std::int64_t utime = 0;
  std::int32_t num_joints = 0;  // [0, kMaxCommandDofs]
  JointArray joint_position{};

  int getEncodedSize() const noexcept;
  int encode(void* buffer, int offset, int maxlen) const noexcept;
};

}  // namespace aldmp::drake_driver
