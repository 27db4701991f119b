#pragma once
// A wait-free single-producer single-consumer ring of plain values: how the LCM thread hands
// validated commands to the tick, and the tick hands their outcomes back. Fixed capacity,
// storage inside the object (no allocation after construction), no locks; each side does one
// acquire load and one release store per operation.
#include <array>
#include <atomic>
#include <cstddef>
#include <type_traits>

namespace aldmp {

template <typename T, std::size_t Capacity>
class SpscQueue {
  static_assert(Capacity >= 2 && (Capacity & (Capacity - 1)) == 0,
                "capacity must be a power of two");
  static_assert(std::is_trivially_copyable_v<T>, "values are copied byte-wise between threads");

 public:
  static constexpr std::size_t capacity() noexcept { return Capacity; }

  // Producer side. False (and nothing stored) when the ring is full.
  bool try_push(const T& value) noexcept {
    const std::size_t head = head_.load(std::memory_order_relaxed);
    if (head - tail_cache_ == Capacity) {
      tail_cache_ = tail_.load(std::memory_order_acquire);
      if (head - tail_cache_ == Capacity) return false;
    }
    slots_[head & (Capacity - 1)] = value;
    head_.store(head + 1, std::memory_order_release);
    return true;
  }

  // Consumer side. False when the ring is empty.
  bool try_pop(T& value) noexcept {
    const std::size_t tail = tail_.load(std::memory_order_relaxed);
    if (tail == head_cache_) {
      head_cache_ = head_.load(std::memory_order_acquire);
      if (tail == head_cache_) return false;
    }
    value = slots_[tail & (Capacity - 1)];
    tail_.store(tail + 1, std::memory_order_release);
    return true;
  }

  // Either side; exact only when the other side is quiet.
  std::size_t size() const noexcept {
    return head_.load(std::memory_order_acquire) - tail_.load(std::memory_order_acquire);
  }

 private:
  // Producer and consumer indices on separate cache lines, each with the side's private copy
  // of the other index (refreshed only when the ring looks full or empty).
  alignas(64) std::atomic<std::size_t> head_{0};
  std::size_t tail_cache_ = 0;
  alignas(64) std::atomic<std::size_t> tail_{0};
  std::size_t head_cache_ = 0;
  alignas(64) std::array<T, Capacity> slots_{};
};

}  // namespace aldmp
