#pragma once
// The commander watchdog (robot.commander_timeout), in the executive core for joint and pose
// mode alike: a moving motion pauses when no command message from a commander arrived for
// longer than the timeout, with or without the robot loop. What feeds it is decided by the
// command intake (executive_node.hpp): only commands handed to the tick, and HEARTBEATs from a
// sender that had a command accepted before, reach note().
//
// One producer (the command thread: note()) and one consumer (the tick); wait-free.
#include <atomic>
#include <cstdint>

namespace aldmp {

class CommanderWatchdog {
 public:
  // timeout [s]; 0: not watched.
  explicit CommanderWatchdog(double timeout) noexcept : timeout_(timeout) {}

  double timeout() const noexcept { return timeout_; }
  bool watched() const noexcept { return timeout_ > 0.0; }

  // Command thread: a commander was heard at monotonic now_ns (also the tick's begin()).
  void note(std::int64_t now_ns) noexcept { last_ns_.store(now_ns, std::memory_order_relaxed); }

  // The commander's silence at now_ns [s]; -1 when not watched (the status's commander_age).
  double age(std::int64_t now_ns) const noexcept {
    return watched() ? 1e-9 * static_cast<double>(now_ns - last_ns_.load(std::memory_order_relaxed))
                     : -1.0;
  }

  // Tick thread: true when a motion `advancing` along its path (running or settling, an
  // approach moving on) has to pause: the commander was silent for longer than the timeout.
  bool trips(std::int64_t now_ns, bool advancing) const noexcept {
    return advancing && watched() && age(now_ns) > timeout_;
  }

 private:
  double timeout_ = 0.0;
  std::atomic<std::int64_t> last_ns_{0};
};

}  // namespace aldmp
