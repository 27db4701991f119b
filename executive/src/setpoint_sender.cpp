#include "aldmp/executive/setpoint_sender.hpp"

#include <time.h>

#include <cstdio>

#include "aldmp/error.hpp"

namespace aldmp {

SetpointSender::SetpointSender(lcm_t* lcm, std::string channel, std::size_t message_bytes)
    : lcm_(lcm),
      channel_(std::move(channel)),
      slot_bytes_(message_bytes),
      storage_(kSlots * message_bytes) {
  if (lcm_ == nullptr) throw Error("setpoint sender: the LCM instance is not initialized");
  if (message_bytes == 0) throw Error("setpoint sender: a message size of 0 bytes");
  thread_ = std::thread([this] { run(); });
}

SetpointSender::~SetpointSender() {
  flush(std::chrono::milliseconds(500));
  stop_.store(true, std::memory_order_release);
  thread_.join();
}

bool SetpointSender::flush(std::chrono::milliseconds timeout) const {
  const auto until = std::chrono::steady_clock::now() + timeout;
  while (tail_.load(std::memory_order_acquire) != head_.load(std::memory_order_acquire)) {
    if (std::chrono::steady_clock::now() >= until) return false;
    std::this_thread::sleep_for(std::chrono::microseconds(200));
  }
  return true;
}

void SetpointSender::run() {
  // Polls with a short sleep: the tick never makes a system call to wake this thread.
  const timespec nap{0, 200'000};
  auto next_log = std::chrono::steady_clock::now();
  std::int64_t failures_logged = 0;
  std::int64_t drops_logged = 0;
  while (!stop_.load(std::memory_order_acquire)) {
    const std::size_t tail = tail_.load(std::memory_order_relaxed);
    if (tail == head_.load(std::memory_order_acquire)) {
      nanosleep(&nap, nullptr);
    } else {
      const std::size_t slot = tail % kSlots;
      if (lcm_publish(lcm_, channel_.c_str(), storage_.data() + slot * slot_bytes_, sizes_[slot]) !=
          0) {
        bump(failures_);
      }
      tail_.store(tail + 1, std::memory_order_release);
    }
    // Failures and drops, at most once per second, with the counts so far.
    const std::int64_t failed = failures();
    const std::int64_t dropped = this->dropped();
    if ((failed != failures_logged || dropped != drops_logged) &&
        std::chrono::steady_clock::now() >= next_log) {
      std::fprintf(stderr,
                   "aldmpd: setpoints on %s: %lld publish failures, %lld dropped (the transport is "
                   "behind)\n",
                   channel_.c_str(), static_cast<long long>(failed),
                   static_cast<long long>(dropped));
      failures_logged = failed;
      drops_logged = dropped;
      next_log = std::chrono::steady_clock::now() + std::chrono::seconds(1);
    }
  }
}

}  // namespace aldmp
