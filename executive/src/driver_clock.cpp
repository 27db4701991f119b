#include "aldmp/executive/driver_clock.hpp"

#include <cerrno>
#include <ctime>

namespace aldmp {

DriverClock::DriverClock() noexcept { sem_init(&semaphore_, 0, 0); }
DriverClock::~DriverClock() { sem_destroy(&semaphore_); }

void DriverClock::post(std::int64_t arrived_ns, std::int64_t stamp_us) noexcept {
  const bool stamped = stamp_us > 0;
  if (stamped != stamped_) {  // the driver's clock synchronized (or lost): measure again
    stamped_ = stamped;
    posted_ = 0;
  }
  const std::int64_t time = stamped ? stamp_us * 1000 : arrived_ns;
  const std::size_t slot = static_cast<std::size_t>(posted_ % kWindow);
  const std::int64_t oldest = times_[slot];  // kWindow statuses ago, once there are
  times_[slot] = time;
  if (++posted_ > kWindow) {
    measured_period_.store((time - oldest) / kWindow, std::memory_order_relaxed);
  }
  last_arrival_.store(arrived_ns, std::memory_order_release);
  sem_post(&semaphore_);  // EOVERFLOW after 2^31 unread statuses: the count is already huge
}

std::int64_t DriverClock::wait_until(std::int64_t deadline_ns) noexcept {
  const timespec deadline{static_cast<time_t>(deadline_ns / 1000000000),
                          static_cast<long>(deadline_ns % 1000000000)};
  int result = 0;
  do {
    result = sem_clockwait(&semaphore_, CLOCK_MONOTONIC, &deadline);
  } while (result != 0 && errno == EINTR);
  if (result != 0) return 0;  // the deadline
  std::int64_t statuses = 1;
  while (sem_trywait(&semaphore_) == 0) ++statuses;
  return statuses;
}

}  // namespace aldmp
