#pragma once
// How setpoints leave the tick without the tick waiting on a socket (issue 21, defect 10: a
// stalled tcpq hub held the tick in a blocking send for 30 s). The tick encodes each message
// into a slot of a wait-free single-producer single-consumer ring of fixed-size byte slots
// (allocated at construction, each the size of the longest encoded message); a sender thread
// of its own (not real time) publishes them with lcm_publish. A full ring drops the newest
// message and counts it: a stalled transport costs setpoints, never ticks. Publish failures
// are counted too, and logged by the sender thread at most once per second with the counts.
#include <lcm/lcm.h>

#include <array>
#include <atomic>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <string>
#include <thread>
#include <vector>

namespace aldmp {

class SetpointSender {
 public:
  static constexpr std::size_t kSlots = 256;  // 256 ms of setpoints at 1 kHz
  // Publishes on `lcm` (which only this sender publishes setpoints on) messages of at most
  // `message_bytes` bytes. Starts the sender thread.
  SetpointSender(lcm_t* lcm, std::string channel, std::size_t message_bytes);
  // Sends what is queued (for up to 0.5 s), then stops the thread.
  ~SetpointSender();
  SetpointSender(const SetpointSender&) = delete;
  SetpointSender& operator=(const SetpointSender&) = delete;

  // Tick (the one producer): encodes `message` into the next free slot and hands it over; a
  // full ring drops it and counts it. Wait-free: no allocation, no lock, no system call.
  template <class Message>
  void send(const Message& message) noexcept {
    const std::size_t head = head_.load(std::memory_order_relaxed);
    if (head - tail_.load(std::memory_order_acquire) == kSlots) {
      bump(dropped_);
      return;
    }
    const std::size_t slot = head % kSlots;
    const int size =
        message.encode(storage_.data() + slot * slot_bytes_, 0, static_cast<int>(slot_bytes_));
    if (size < 0) {  // cannot happen with slots sized for the longest message
      bump(dropped_);
      return;
    }
    sizes_[slot] = static_cast<std::uint32_t>(size);
    head_.store(head + 1, std::memory_order_release);
  }

  // Waits until every queued message has been published, at most `timeout`. True if it has.
  bool flush(std::chrono::milliseconds timeout) const;

  std::int64_t failures() const noexcept { return failures_.load(std::memory_order_relaxed); }
  std::int64_t dropped() const noexcept { return dropped_.load(std::memory_order_relaxed); }
  const std::atomic<std::int64_t>& failure_counter() const noexcept { return failures_; }
  const std::atomic<std::int64_t>& drop_counter() const noexcept { return dropped_; }

 private:
  // Each counter has one writer: a relaxed load and store, no read-modify-write.
  static void bump(std::atomic<std::int64_t>& counter) noexcept {
    counter.store(counter.load(std::memory_order_relaxed) + 1, std::memory_order_relaxed);
  }
  void run();

  lcm_t* lcm_;
  std::string channel_;
  std::size_t slot_bytes_;
  std::vector<std::uint8_t> storage_;  // kSlots * slot_bytes_
  std::array<std::uint32_t, kSlots> sizes_{};
  alignas(64) std::atomic<std::size_t> head_{0};      // written by the tick
  alignas(64) std::atomic<std::size_t> tail_{0};      // written by the sender thread
  alignas(64) std::atomic<std::int64_t> dropped_{0};  // written by the tick
  std::atomic<std::int64_t> failures_{0};             // written by the sender thread
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

}  // namespace aldmp
