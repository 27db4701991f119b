#pragma once
// The driver's clock (issue 23): a robot driver such as drake-iiwa-driver (FRI, 5 ms) or
// drake-franka-driver (libfranka, 1 ms) sends one status per control cycle and uses the
// newest command it has when the next cycle comes. aldmpd then ticks once per status, for the
// cycle after it, instead of on a clock of its own that would drift against the driver's and
// beat with it. The LCM thread posts each valid status; the tick thread waits for them.
// A POSIX semaphore: sem_post is wait-free for the poster (async-signal-safe, no lock shared
// with the tick), and the tick thread sleeps in sem_clockwait on CLOCK_MONOTONIC between ticks,
// never inside one.
#include <semaphore.h>

#include <array>
#include <atomic>
#include <cstdint>

namespace aldmp {

class DriverClock {
 public:
  DriverClock() noexcept;
  ~DriverClock();
  DriverClock(const DriverClock&) = delete;
  DriverClock& operator=(const DriverClock&) = delete;

  // LCM thread: a valid status arrived at monotonic `arrived_ns`, stamped by the driver at
  // `stamp_us` [us] (<= 0: not stamped; the iiwa before its clock synchronization).
  void post(std::int64_t arrived_ns, std::int64_t stamp_us = 0) noexcept;
  // Tick thread: waits until a status has come or monotonic `deadline_ns` has passed; returns
  // the statuses since the last call (0 on the deadline).
  std::int64_t wait_until(std::int64_t deadline_ns) noexcept;
  // When the newest status arrived (monotonic ns; 0 before the first).
  std::int64_t last_arrival() const noexcept {
    return last_arrival_.load(std::memory_order_acquire);
  }
  // The driver's status period as measured over the last kWindow intervals [ns]: of its own
  // stamps where it stamps its statuses (exact, whatever the transport did), else of their
  // arrivals (a burst the transport delivered late averages out); 0 until there are that many
  // (counted again when the stamps begin).
  static constexpr int kWindow = 64;
  std::int64_t measured_period() const noexcept {
    return measured_period_.load(std::memory_order_relaxed);
  }

 private:
  sem_t semaphore_{};
  std::atomic<std::int64_t> last_arrival_{0};
  std::atomic<std::int64_t> measured_period_{0};
  std::array<std::int64_t, kWindow> times_{};  // LCM thread only: stamps or arrivals [ns]
  std::int64_t posted_ = 0;
  bool stamped_ = false;
};

}  // namespace aldmp
