#include "aldmp/executive/realtime.hpp"

#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>
#include <time.h>

#include <cerrno>
#include <cstring>

#include "aldmp/error.hpp"

namespace aldmp {
namespace {

void add_note(RealtimeReport& report, const std::string& text) {
  if (!report.note.empty()) report.note += "; ";
  report.note += text;
}

std::string reason(int error) { return std::strerror(error); }

// Touches a stack frame of this size so that the tick never page-faults on its stack.
void prefault_stack() {
  constexpr std::size_t kBytes = 256 * 1024;
  unsigned char frame[kBytes];
  for (std::size_t i = 0; i < kBytes; i += 4096) frame[i] = 0;
  // Keeps the stores (and the frame) from being optimized away.
  asm volatile("" : : "r"(frame) : "memory");
}

}  // namespace

void lock_memory(const RealtimeOptions& options, RealtimeReport& report) {
  report.memory_locked = false;
  if (!options.lock_memory) return;
  if (mlockall(MCL_CURRENT | MCL_FUTURE) == 0) {
    report.memory_locked = true;
  } else {
    add_note(report, "mlockall failed: " + reason(errno) + " (memory not locked)");
  }
}

void prepare_realtime_thread(const RealtimeOptions& options, RealtimeReport& report) {
  report.fifo = false;
  report.priority = 0;
  report.pinned = false;
  if (options.cpu >= 0) {
    cpu_set_t set;
    CPU_ZERO(&set);
    CPU_SET(options.cpu, &set);
    const int error = pthread_setaffinity_np(pthread_self(), sizeof(set), &set);
    if (error == 0) {
      report.pinned = true;
    } else {
      add_note(report,
               "pinning to CPU " + std::to_string(options.cpu) + " failed: " + reason(error));
    }
  }
  if (options.fifo) {
    sched_param param{};
    param.sched_priority = options.priority;
    const int error = pthread_setschedparam(pthread_self(), SCHED_FIFO, &param);
    if (error == 0) {
      report.fifo = true;
      report.priority = options.priority;
    } else {
      add_note(report, "SCHED_FIFO priority " + std::to_string(options.priority) +
                           " refused: " + reason(error) + " (running with SCHED_OTHER)");
    }
  }
  prefault_stack();
}

bool complete(const RealtimeOptions& options, const RealtimeReport& report) noexcept {
  return (!options.fifo || report.fifo) && (!options.lock_memory || report.memory_locked) &&
         (options.cpu < 0 || report.pinned);
}

void enforce(const RealtimeOptions& options, const RealtimeReport& report) {
  if (options.enforce && !complete(options, report))
    throw Error("real time enforced (realtime.enforce: true) but " + report.note);
}

std::int64_t MonotonicClock::now() noexcept {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1000000000LL + ts.tv_nsec;
}

void MonotonicClock::sleep_until(std::int64_t deadline) noexcept {
  timespec ts{};
  ts.tv_sec = static_cast<time_t>(deadline / 1000000000LL);
  ts.tv_nsec = static_cast<long>(deadline % 1000000000LL);
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
  }
}

std::int64_t epoch_microseconds() noexcept {
  timespec ts{};
  clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1000000LL + ts.tv_nsec / 1000;
}

}  // namespace aldmp
