#pragma once
// A wait-free single-producer, single-consumer mailbox for the newest value (a triple buffer):
// the producer never waits for the consumer and the consumer always gets the newest complete
// value, each whole. Used for the robot's measured state (LCM thread -> tick): only the newest
// measurement matters, and a queue would hand the tick stale ones first.
#include <array>
#include <atomic>
#include <cstdint>

namespace aldmp {

template <typename T>
class LatestValue {
 public:
  // Producer: publishes a copy of `value`.
  void write(const T& value) noexcept {
    slots_[back_] = value;
    // Swap the back slot with the middle one, marking the middle fresh.
    const std::uint8_t previous =
        middle_.exchange(static_cast<std::uint8_t>(back_ | kFresh), std::memory_order_acq_rel);
    back_ = previous & kIndex;
  }
  // Consumer: true and the newest value if one was written since the last read.
  bool read(T& out) noexcept {
    if ((middle_.load(std::memory_order_relaxed) & kFresh) == 0) return false;
    const std::uint8_t previous = middle_.exchange(front_, std::memory_order_acq_rel);
    front_ = previous & kIndex;
    out = slots_[front_];
    return true;
  }

 private:
  static constexpr std::uint8_t kIndex = 0x3;
  static constexpr std::uint8_t kFresh = 0x4;
  static_assert(std::atomic<std::uint8_t>::is_always_lock_free, "wait-free handoff");
  std::array<T, 3> slots_{};
  std::uint8_t back_ = 0;                // producer's
  std::atomic<std::uint8_t> middle_{1};  // shared: index | fresh
  std::uint8_t front_ = 2;               // consumer's
};

}  // namespace aldmp
