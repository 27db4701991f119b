#pragma once
// The words of the wire contract (lcmtypes/*.lcm), one home for each set: the motion state
// names (lcmt_setpoint.state, lcmt_status.state and state_text), the default channel names and
// the command actions as people type and read them. The library (to_string(MotionState)),
// aldmpd, the `aldmp` CLI, aldmp_sim_robot and the Python client (aldmp._core.wire) read them
// here; tests/daemon/test_wire_names.cpp checks them against the lcmt_* constants.
#include <array>
#include <cstddef>
#include <cstdint>
#include <string_view>

namespace aldmp::wire {

// Indexed by the state number on the wire: MotionState (stepper.hpp), lcmt_setpoint IDLE = 0
// ... APPROACHING = 6, and WAITING = 7 (lcmt_status only: the robot loop waits for a state).
// Literals: data() is NUL-terminated.
inline constexpr std::array<std::string_view, 8> kStateNames = {
    "idle",     "running",  "paused",      "settling",
    "finished", "stopping", "approaching", "waiting for the robot"};
inline constexpr std::int8_t kWaitingState = 7;

// Default channel names (aldmpd's channel_prefix or --channel-prefix goes in front).
inline constexpr std::string_view kSetpointChannel = "ALDMP_SETPOINT";
inline constexpr std::string_view kStatusChannel = "ALDMP_STATUS";
inline constexpr std::string_view kTargetChannel = "ALDMP_TARGET";
inline constexpr std::string_view kPhaseChannel = "ALDMP_PHASE";
inline constexpr std::string_view kRobotStateChannel = "ALDMP_ROBOT_STATE";
inline constexpr std::string_view kPoseSetpointChannel = "ALDMP_POSE_SETPOINT";
inline constexpr std::string_view kPoseTargetChannel = "ALDMP_POSE_TARGET";

// The actions as `aldmp send` takes them and `aldmp listen` prints them, indexed by the action
// number: lcmt_target_command and lcmt_pose_target (START = 1, SET_GOAL = 2), and
// lcmt_phase_command (PAUSE = 1 ... HEARTBEAT = 7; `aldmp send seek --arc-length` sends
// SEEK_ARC_LENGTH). Index 0 is no action.
inline constexpr std::array<std::string_view, 3> kTargetActions = {"", "start", "goal"};
inline constexpr std::array<std::string_view, 8> kPhaseActions = {
    "", "pause", "resume", "stop", "speed", "seek", "seek_arc_length", "heartbeat"};

// The commands as acknowledgements name them (lcmt_ack.command begins with it: "start curve2d",
// "seek phase 0.5"), indexed by CommandKind (aldmp/executive/command.hpp).
inline constexpr std::array<std::string_view, 8> kCommandNames = {
    "start", "goal", "pause", "resume", "stop", "speed", "seek phase", "seek arc length"};

// The name at `index` of `names`, "unknown" outside it (and for an empty entry).
template <std::size_t N>
constexpr std::string_view name_of(const std::array<std::string_view, N>& names,
                                   int index) noexcept {
  if (index < 0 || static_cast<std::size_t>(index) >= N ||
      names[static_cast<std::size_t>(index)].empty()) {
    return "unknown";
  }
  return names[static_cast<std::size_t>(index)];
}
constexpr std::string_view state_name(int state) noexcept { return name_of(kStateNames, state); }
// The index of `name` in `names`, -1 if it is none of them (or empty).
template <std::size_t N>
constexpr int index_of(const std::array<std::string_view, N>& names,
                       std::string_view name) noexcept {
  for (std::size_t i = 0; i < N; ++i) {
    if (!name.empty() && names[i] == name) return static_cast<int>(i);
  }
  return -1;
}

}  // namespace aldmp::wire
