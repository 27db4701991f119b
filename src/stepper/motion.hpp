#pragma once
// The Stepper's motion state machine as data: its states, its commands, and the table of what
// each command does in each state. docs/design.md ("Motion state machine") shows the same table
// in prose; tests/core/test_stepper_properties.cpp checks the two against each other and the
// Stepper against this one.
#include <cstdint>

#include "aldmp/stepper.hpp"

namespace aldmp::detail {

enum class Motion : std::uint8_t {
  kIdle,
  kStarting,
  kRunning,
  kPausing,
  kPaused,
  kResuming,
  kStopping,
  kSettling,
  kFinished,
};
inline constexpr int kMotionCount = 9;

enum class Command : std::uint8_t {
  kStart,
  kSetGoal,
  kSetSpeedScale,
  kPause,
  kResume,
  kStop,
  kSeek,  // seek_phase and seek_arc_length
  kResetState,
  kHold,
  kSetSpeedCap,
  kSetUrgentRamps,
};
inline constexpr int kCommandCount = 11;

// The outcome of a command: refused (kNotApplicable), accepted and the state stays, or accepted
// and the state becomes `next`. What else a command does (a ramp, a blend, a held offset)
// depends on the state, and is the command's.
struct Transition {
  enum class Kind : std::uint8_t { kNotApplicable, kStay, kNext };
  Kind kind;
  Motion next;  // kNext only

  constexpr bool applicable() const noexcept { return kind != Kind::kNotApplicable; }
  constexpr bool moves() const noexcept { return kind == Kind::kNext; }
  // The state after the command, from `now`.
  constexpr Motion from(Motion now) const noexcept { return moves() ? next : now; }
};

// The cells of the table below.
namespace table {
inline constexpr Transition NA{Transition::Kind::kNotApplicable, Motion::kIdle};
inline constexpr Transition stay{Transition::Kind::kStay, Motion::kIdle};
constexpr Transition to(Motion next) noexcept { return {Transition::Kind::kNext, next}; }
inline constexpr Transition idle = to(Motion::kIdle);
inline constexpr Transition starting = to(Motion::kStarting);
inline constexpr Transition running = to(Motion::kRunning);
inline constexpr Transition pausing = to(Motion::kPausing);
inline constexpr Transition resuming = to(Motion::kResuming);
inline constexpr Transition stopping = to(Motion::kStopping);
inline constexpr Transition settling = to(Motion::kSettling);

// kTransitions[command][state]. Two commands have a second outcome that the table cannot show:
// a seek from a moving state that goes through rest (pausing, see Stepper::seek_phase), with a
// resume while it is pending kept for after it (the state stays pausing); and a seek to a
// standard DMP's phase beyond the path, which settles instead of running.
// clang-format off
inline constexpr Transition kTransitions[kCommandCount][kMotionCount] = {
  // idle      starting  running   pausing   paused    resuming  stopping  settling  finished
  // start
  {starting, starting, starting, starting, starting, starting, starting, starting, starting},
  // set_goal
  {NA,       stay,     stay,     stay,     stay,     stay,     stay,     stay,     settling},
  // set_speed_scale
  {stay,     stay,     stay,     stay,     stay,     stay,     stay,     stay,     stay},
  // pause
  {NA,       pausing,  pausing,  stay,     stay,     pausing,  NA,       pausing,  pausing},
  // resume
  {NA,       NA,       NA,       resuming, resuming, NA,       NA,       NA,       NA},
  // stop
  {stay,     stopping, stopping, stopping, stopping, stopping, stay,     stopping, stopping},
  // seek
  {NA,       stay,     stay,     stay,     stay,     stay,     NA,       running,  running},
  // reset_state
  {NA,       stay,     stay,     stay,     stay,     stay,     stay,     stay,     settling},
  // hold
  {idle,     idle,     idle,     idle,     idle,     idle,     idle,     idle,     idle},
  // set_speed_cap
  {stay,     stay,     stay,     stay,     stay,     stay,     stay,     stay,     stay},
  // set_urgent_ramps
  {stay,     stay,     stay,     stay,     stay,     stay,     stay,     stay,     stay},
};
// clang-format on
}  // namespace table
using table::kTransitions;

constexpr Transition transition(Motion state, Command command) noexcept {
  return kTransitions[static_cast<int>(command)][static_cast<int>(state)];
}

// The names docs/design.md uses (the table's column and row heads).
constexpr const char* name(Motion state) noexcept {
  constexpr const char* kNames[kMotionCount] = {"idle",     "starting", "running",
                                                "pausing",  "paused",   "resuming",
                                                "stopping", "settling", "finished"};
  return kNames[static_cast<int>(state)];
}
constexpr const char* name(Command command) noexcept {
  constexpr const char* kNames[kCommandCount] = {
      "start",       "set_goal", "set_speed_scale", "pause",           "resume", "stop", "seek",
      "reset_state", "hold",     "set_speed_cap",   "set_urgent_ramps"};
  return kNames[static_cast<int>(command)];
}

// What a state reports (MotionState on the wire); pausing and resuming report settling beyond
// the path.
constexpr MotionState reported(Motion state, bool beyond_path) noexcept {
  switch (state) {
    case Motion::kIdle: return MotionState::kIdle;
    case Motion::kStarting:
    case Motion::kRunning: return MotionState::kRunning;
    case Motion::kPausing:
    case Motion::kResuming: return beyond_path ? MotionState::kSettling : MotionState::kRunning;
    case Motion::kPaused: return MotionState::kPaused;
    case Motion::kStopping: return MotionState::kStopping;
    case Motion::kSettling: return MotionState::kSettling;
    case Motion::kFinished: return MotionState::kFinished;
  }
  return MotionState::kIdle;
}

// A seek from a moving state (but a tiny one, kSeekAtSpeedShare) is made at rest: the stepper
// pauses, seeks once paused and then resumes or stays paused. Exists only while pausing.
struct PendingSeek {
  enum class Then : std::uint8_t { kNone, kStayPaused, kResume };
  Then then = Then::kNone;  // kNone: no seek pending
  double phase = 1.0;

  bool pending() const noexcept { return then != Then::kNone; }
};

// For the tests: the internal state of a Stepper.
struct StepperAccess {
  static Motion motion(const Stepper& stepper) noexcept;
  static bool seek_pending(const Stepper& stepper) noexcept;
};

}  // namespace aldmp::detail
