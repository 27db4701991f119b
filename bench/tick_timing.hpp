#pragma once
// Times every call of a real-time tick with CLOCK_MONOTONIC (overhead ~20 ns, included) and
// reports its p50, p99 and max as Google Benchmark counters (p50_us, p99_us, max_us).
#include <time.h>

#include <algorithm>
#include <vector>

#include <benchmark/benchmark.h>

namespace aldmp::bench {

inline double now_ns() {
  timespec t{};
  clock_gettime(CLOCK_MONOTONIC, &t);
  return 1e9 * static_cast<double>(t.tv_sec) + static_cast<double>(t.tv_nsec);
}

// `tick` runs one tick (timed); `after` runs outside the timing (e.g. a restart).
template <typename Tick, typename After>
void time_ticks(benchmark::State& state, Tick tick, After after) {
  std::vector<double> durations;
  durations.reserve(1 << 20);
  for (auto _ : state) {
    const double begin = now_ns();
    benchmark::DoNotOptimize(tick());
    durations.push_back(now_ns() - begin);
    after();
  }
  std::sort(durations.begin(), durations.end());
  const auto at = [&](double q) {
    return durations[static_cast<std::size_t>(q * static_cast<double>(durations.size() - 1))];
  };
  state.counters["p50_us"] = at(0.50) / 1e3;
  state.counters["p99_us"] = at(0.99) / 1e3;
  state.counters["max_us"] = durations.back() / 1e3;
}

}  // namespace aldmp::bench
