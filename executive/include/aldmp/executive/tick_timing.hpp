#pragma once
// Timing statistics of the tick: written by the tick thread (two relaxed stores per sample),
// summarized by another thread off the hot path.
#include <atomic>
#include <cstdint>
#include <memory>
#include <vector>

namespace aldmp {

struct TimingSummary {
  std::uint64_t samples = 0;
  double p50_us = 0.0;
  double p99_us = 0.0;
  double max_us = 0.0;
};

// The last `capacity` samples [ns] in a ring of atomics (a reader sees each sample whole).
class TimingWindow {
 public:
  explicit TimingWindow(int capacity);
  int capacity() const noexcept { return capacity_; }

  // Tick thread only.
  void record(std::int64_t nanoseconds) noexcept {
    const std::uint64_t n = count_.load(std::memory_order_relaxed);
    samples_[n % static_cast<std::uint64_t>(capacity_)].store(clamp(nanoseconds),
                                                              std::memory_order_relaxed);
    count_.store(n + 1, std::memory_order_release);
  }

  // Any thread. Allocates its scratch space (not for the tick).
  TimingSummary summarize() const;

 private:
  static std::uint32_t clamp(std::int64_t ns) noexcept {
    return ns < 0 ? 0u : ns > 0xffffffffLL ? 0xffffffffu : static_cast<std::uint32_t>(ns);
  }
  int capacity_;
  std::unique_ptr<std::atomic<std::uint32_t>[]> samples_;
  std::atomic<std::uint64_t> count_{0};
};

// Every sample of a run in 1 us bins up to 20 ms (beyond: an overflow bin), and the exact
// maximum: percentiles over hours at a fixed 160 kB.
class TimingHistogram {
 public:
  static constexpr int kBins = 20000;  // [0, 20 ms) in 1 us bins
  TimingHistogram();

  void record(std::int64_t nanoseconds) noexcept {  // tick thread only
    const std::int64_t us = nanoseconds < 0 ? 0 : nanoseconds / 1000;
    const int bin = us >= kBins ? kBins : static_cast<int>(us);
    bins_[bin].store(bins_[bin].load(std::memory_order_relaxed) + 1, std::memory_order_relaxed);
    if (nanoseconds > max_.load(std::memory_order_relaxed)) {
      max_.store(nanoseconds, std::memory_order_relaxed);
    }
  }

  // Any thread. Percentiles are bin upper edges (1 us resolution); max is exact.
  TimingSummary summarize() const;

 private:
  std::unique_ptr<std::atomic<std::uint64_t>[]> bins_;  // kBins + 1
  std::atomic<std::int64_t> max_{0};
};

}  // namespace aldmp
