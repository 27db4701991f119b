#pragma once
// Real-time setup of the tick thread (SCHED_FIFO, CPU affinity, locked memory), asked for and
// either insisted on or fallen back from loudly, and the monotonic clock of the tick loop.
#include <cstdint>
#include <string>

#include "aldmp/executive/executive.hpp"

namespace aldmp {

struct RealtimeOptions {
  bool fifo = true;         // SCHED_FIFO for the tick thread (else SCHED_OTHER)
  int priority = 80;        // 1..99
  int cpu = -1;             // pin the tick thread to this CPU; -1: anywhere
  bool lock_memory = true;  // mlockall(MCL_CURRENT | MCL_FUTURE)
  bool enforce = false;     // refuse to run when any of the above is refused
};

// What is in force, and why not where it is not.
struct RealtimeReport {
  bool fifo = false;
  int priority = 0;
  bool memory_locked = false;
  bool pinned = false;
  std::string note;  // empty when everything asked for is in force
};

// Locks the process's memory if asked (call before starting threads). Fills memory_locked and
// note. Never throws; the caller decides about enforce.
void lock_memory(const RealtimeOptions& options, RealtimeReport& report);

// Applies the scheduling policy, priority and affinity to the calling thread and pre-faults
// some stack. Fills fifo, priority, pinned and note.
void prepare_realtime_thread(const RealtimeOptions& options, RealtimeReport& report);

// Whether everything asked for is in force.
bool complete(const RealtimeOptions& options, const RealtimeReport& report) noexcept;

// Throws aldmp::Error with the note if options.enforce and something asked for is missing.
void enforce(const RealtimeOptions& options, const RealtimeReport& report);

// CLOCK_MONOTONIC, and clock_nanosleep(TIMER_ABSTIME) to absolute deadlines (EINTR resumed).
class MonotonicClock final : public Clock {
 public:
  std::int64_t now() noexcept override;
  void sleep_until(std::int64_t deadline) noexcept override;
};

// Microseconds since the epoch (CLOCK_REALTIME), the LCM convention for utime.
std::int64_t epoch_microseconds() noexcept;

}  // namespace aldmp
