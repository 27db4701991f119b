#pragma once
// The deadlines of a fixed-rate tick, shared by the executives of joint and pose primitives
// (executive.hpp, pose_executive.hpp): tick k is due at origin + k * period; a wake-up late by
// several periods skips the setpoints of the missed ticks (no burst) and integrates at most
// max_catch_up periods. Plain arithmetic: noexcept, no allocation.
#include <algorithm>
#include <cstdint>

namespace aldmp {

struct TickSchedule {
  std::int64_t period_ns = 0;
  std::int64_t origin_ns = 0;     // monotonic time of tick 0
  std::int64_t origin_utime = 0;  // [us since the epoch] of tick 0
  std::int64_t last_tick = 0;     // the last tick done
  std::int64_t next_deadline = 0;

  // What a wake-up has to do.
  struct Due {
    std::int64_t tick = 0;    // the tick whose time has come (its setpoint is published)
    std::int64_t missed = 0;  // ticks between the last one done and `tick`, not published
    std::int64_t steps = 0;   // periods to integrate: tick - last_tick, at most max_catch_up
  };

  std::int64_t deadline_of(std::int64_t tick) const noexcept {
    return origin_ns + tick * period_ns;
  }
  std::int64_t utime_of(std::int64_t tick) const noexcept {
    return origin_utime + tick * period_ns / 1000;
  }

  void begin(std::int64_t origin, std::int64_t utime) noexcept {
    origin_ns = origin;
    origin_utime = utime;
    last_tick = 0;
    next_deadline = deadline_of(1);
  }
  // False for a wake-up before the next deadline (nothing to do).
  bool due(std::int64_t now, std::int64_t max_catch_up, Due& out) const noexcept {
    const std::int64_t elapsed = now - origin_ns;
    out.tick = elapsed < 0 ? 0 : elapsed / period_ns;
    if (out.tick <= last_tick) return false;
    out.missed = out.tick - last_tick - 1;
    out.steps = std::min(out.tick - last_tick, max_catch_up);
    return true;
  }
  // Marks `tick` done; returns the next deadline.
  std::int64_t done(std::int64_t tick) noexcept {
    last_tick = tick;
    next_deadline = deadline_of(tick + 1);
    return next_deadline;
  }
};

}  // namespace aldmp
