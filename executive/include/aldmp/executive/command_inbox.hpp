#pragma once
// How commands reach the tick (issue 21): queued commands through a wait-free ring, and STOP
// and PAUSE out of band, through a latch that the tick reads first, every tick, before any
// queued command. A halt is never refused for capacity, and a queued command that would move
// the robot (start, resume, seek) is superseded by every halt that arrived after it (a goal
// change by every STOP): it is refused when the tick reaches it, so a STOP is never undone by a
// START sent before it.
//
// One producer thread (the command intake) and one consumer (the tick); wait-free both sides,
// storage inside the object.
#include <atomic>
#include <cstdint>

#include "aldmp/executive/command.hpp"
#include "aldmp/executive/spsc_queue.hpp"

namespace aldmp {

// A moving command (start, resume, seek) is superseded by a halt that arrived after it.
inline bool moves(CommandKind kind) noexcept {
  return kind == CommandKind::kStart || kind == CommandKind::kResume ||
         kind == CommandKind::kSeekPhase || kind == CommandKind::kSeekArcLength;
}

// A halt along the path, for either kind of stepper (Stepper, PoseStepper): STOP stops, PAUSE
// pauses; where it is not applicable (idle, already stopping) nothing moves on anyway.
template <typename AnyStepper>
void halt_along_path(AnyStepper& stepper, CommandKind kind) noexcept {
  if (kind == CommandKind::kStop) {
    stepper.stop();
  } else {
    stepper.pause();
  }
}

class CommandInbox {
 public:
  using Queue = SpscQueue<Command, 64>;
  // Halts waiting for their acknowledgement; beyond this many per tick the latch still acts
  // and the acknowledgements that did not fit are counted as lost.
  using HaltQueue = SpscQueue<Command, 64>;

  // Producer. Stamps the command with its arrival order; false (nothing queued) when full.
  bool push(Command command) noexcept {
    command.arrival = ++arrivals_;
    return queue_.try_push(command);
  }
  // Producer. STOP or PAUSE (other kinds are ignored): latched at once, never refused.
  void halt(Command command) noexcept {
    if (command.kind != CommandKind::kStop && command.kind != CommandKind::kPause) return;
    command.arrival = ++arrivals_;
    if (!halts_.try_push(command)) lost_halt_acks_.fetch_add(1, std::memory_order_relaxed);
    // The strongest halt since the tick last looked, and the arrival it covers.
    // The arrival first: a tick that takes the bit sees at least this arrival.
    if (command.kind == CommandKind::kStop)
      latest_stop_.store(command.arrival, std::memory_order_release);
    latest_halt_.store(command.arrival, std::memory_order_release);
    const std::uint8_t bit = command.kind == CommandKind::kStop ? kStopBit : kPauseBit;
    pending_.fetch_or(bit, std::memory_order_acq_rel);
  }

  // Consumer. The halts latched since the last call (kStopBit | kPauseBit), and the arrival
  // number of the newest one: queued moving commands that arrived before it are superseded.
  static constexpr std::uint8_t kStopBit = 1;
  static constexpr std::uint8_t kPauseBit = 2;
  std::uint8_t take_halts(std::uint64_t& newest_arrival, std::uint64_t& newest_stop) noexcept {
    const std::uint8_t bits = pending_.exchange(0, std::memory_order_acq_rel);
    newest_arrival = latest_halt_.load(std::memory_order_acquire);
    newest_stop = latest_stop_.load(std::memory_order_acquire);
    return bits;
  }
  // Consumer. The halts themselves, for their acknowledgements (after take_halts()).
  bool pop_halt(Command& command) noexcept { return halts_.try_pop(command); }
  bool pop(Command& command) noexcept { return queue_.try_pop(command); }

  // Producer (any one thread). The supervisor's brake at the limits, from the published state
  // to rest, then a hold (a shutdown whose stop along the path took too long).
  void request_brake() noexcept { brake_.store(true, std::memory_order_release); }
  // Consumer. True once per request.
  bool take_brake() noexcept { return brake_.exchange(false, std::memory_order_acq_rel); }

  static constexpr std::size_t capacity() noexcept { return Queue::capacity(); }
  std::int64_t lost_halt_acks() const noexcept {
    return lost_halt_acks_.load(std::memory_order_relaxed);
  }

 private:
  std::uint64_t arrivals_ = 0;  // producer only
  Queue queue_;
  HaltQueue halts_;
  std::atomic<std::uint8_t> pending_{0};
  std::atomic<std::uint64_t> latest_halt_{0};
  std::atomic<std::uint64_t> latest_stop_{0};
  std::atomic<std::int64_t> lost_halt_acks_{0};
  std::atomic<bool> brake_{false};
};

// The tick's side of a CommandInbox, the same for every executive: first the halt latched since
// the last tick, then the halts' acknowledgements, then the queued commands, each marked when a
// halt that arrived after it supersedes it.
class InboxReader {
 public:
  explicit InboxReader(CommandInbox& inbox) noexcept : inbox_(inbox) {}

  // The strongest halt latched since the last call (a stop over a pause); false: none.
  bool take_halt(CommandKind& kind) noexcept {
    std::uint64_t newest = 0;
    std::uint64_t stop = 0;
    const std::uint8_t bits = inbox_.take_halts(newest, stop);
    if (bits == 0) return false;
    if (newest > halt_arrival_) halt_arrival_ = newest;
    if (stop > stop_arrival_) stop_arrival_ = stop;
    kind = (bits & CommandInbox::kStopBit) != 0 ? CommandKind::kStop : CommandKind::kPause;
    return true;
  }
  bool take_brake() noexcept { return inbox_.take_brake(); }
  // A halt taken by take_halt(), for its acknowledgement (it is always accepted).
  bool next_halt(Command& command) noexcept {
    if (!held_ && !inbox_.pop_halt(held_halt_)) return false;
    held_ = true;
    if (held_halt_.arrival > halt_arrival_) return false;  // its latch comes with the next tick
    held_ = false;
    command = held_halt_;
    return true;
  }
  // The next queued command; `superseded`: a moving one that arrived before a halt, or a goal
  // change that arrived before a STOP.
  bool next(Command& command, bool& superseded) noexcept {
    if (!inbox_.pop(command)) return false;
    superseded = (moves(command.kind) && command.arrival < halt_arrival_) ||
                 (command.kind == CommandKind::kSetGoal && command.arrival < stop_arrival_);
    return true;
  }

 private:
  CommandInbox& inbox_;
  std::uint64_t halt_arrival_ = 0;
  std::uint64_t stop_arrival_ = 0;
  bool held_ = false;
  Command held_halt_;
};

}  // namespace aldmp
