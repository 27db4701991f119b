#pragma once
// The commands of aldmpd as the tick sees them: validated on the command thread, copied as
// plain values through the CommandInbox, answered with a CommandOutcome.
#include <array>
#include <cstdint>

#include "aldmp/stepper.hpp"

namespace aldmp {

// The most degrees of freedom a command carries (commands are fixed-size values).
inline constexpr int kMaxCommandDofs = 32;

enum class CommandKind : std::uint8_t {
  kStart,    // begin `primitive` (from the current setpoint, or at rest from a position)
  kSetGoal,  // move the goal of the motion in progress
  kPause,
  kResume,
  kStop,
  kSpeed,          // value = speed scale
  kSeekPhase,      // value = phase
  kSeekArcLength,  // value = arc length
};
const char* to_string(CommandKind kind) noexcept;

// A command validated on the LCM thread, copied through the queue.
struct Command {
  std::int64_t sender = 0;  // the sender's id (acknowledgements echo it)
  std::int64_t sequence = 0;
  CommandKind kind = CommandKind::kPause;
  int primitive = -1;      // kStart: index of the primitive; kSetGoal: -1 or the one expected
  bool has_start = false;  // kStart: start_position holds the start (at rest)
  bool has_goal = false;   // kStart: goal holds the goal (else the primitive's); kSetGoal: true
  double value = 0.0;
  std::uint64_t arrival = 0;  // order of arrival, stamped by the CommandInbox
  std::array<double, kMaxCommandDofs> start_position{};
  std::array<double, kMaxCommandDofs> goal{};
};

enum class Rejection : std::uint8_t {
  kNone,
  kUnknownPrimitive,
  kWrongDofCount,
  kNonFinite,
  kOutsideLimits,     // a goal or start outside the position limits
  kOutOfSequence,     // sequence not above the last one received
  kOutOfRange,        // speed < 0, phase or arc length outside the path
  kNotApplicable,     // e.g. resume while not paused, a goal while idle
  kStartWhileMoving,  // an explicit start position while not at rest (would jump)
  kWrongPrimitive,    // a goal for a primitive other than the active one
  kUnknownAction,
  kQueueFull,
  kAboveMaxSpeed,    // a speed scale above limits.max_speed_scale
  kDuringApproach,   // not applicable while approaching a start position
  kMalformed,        // the message did not decode (bad counts, truncated, ...)
  kWaitingForRobot,  // the robot loop is on and no valid robot state has arrived yet
  kRobotStateStale,  // the robot state is older than robot.state_timeout
  kTrackingError,    // the robot is too far from the setpoint (beyond robot.tracking.pause_beyond)
  kFaultRecovery,    // after a hard tracking fault: only stop and pause until at rest
  kSuperseded,       // a start, resume or seek that arrived before a stop or pause
  kSupervisorHold,   // the safety supervisor brakes after a fault: only stop, pause
  kShuttingDown,     // the daemon brakes to rest before exiting: only stop, pause
  kDriverPeriod,     // the driver's status period is shorter than the configured period allows
  // Authentication (docs/daemon.md, "Authenticated commands"), checked before anything else.
  kNotSigned,     // unsigned where a MAC is needed
  kBadMac,        // the MAC does not verify (another key, altered bytes)
  kUnknownKey,    // the key id names no loaded key
  kStaleSession,  // signed for another session of the daemon (recorded before a restart)
  kReplayed,      // sequence not above the last authenticated one of its sender (a replay)
};
const char* to_string(Rejection rejection) noexcept;

// What the tick did with a command.
struct CommandOutcome {
  std::int64_t sender = 0;
  std::int64_t sequence = 0;
  CommandKind kind = CommandKind::kPause;
  Rejection rejection = Rejection::kNone;
  MotionState state = MotionState::kIdle;  // of the active stepper, before the command
  int requested = -1;                      // kStart, kSetGoal: the primitive named
  int primitive = -1;                      // the active primitive after the command
  double value = 0.0;
  std::int64_t tick = 0;  // applied after this tick's setpoint
};

// The outcome of `command` (the executive core reports through this).
inline CommandOutcome outcome_of(const Command& command, Rejection rejection, MotionState before,
                                 int active, std::int64_t tick) noexcept {
  CommandOutcome outcome;
  outcome.sender = command.sender;
  outcome.sequence = command.sequence;
  outcome.kind = command.kind;
  outcome.rejection = rejection;
  outcome.state = before;
  outcome.requested = command.primitive;
  outcome.primitive = active;
  outcome.value = command.value;
  outcome.tick = tick;
  return outcome;
}

}  // namespace aldmp
