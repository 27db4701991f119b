#include "aldmp/executive/tick_timing.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "aldmp/error.hpp"

namespace aldmp {

TimingWindow::TimingWindow(int capacity) : capacity_(capacity) {
  if (capacity < 1) {
    throw Error("timing window: capacity must be >= 1, got " + std::to_string(capacity));
  }
  samples_ = std::make_unique<std::atomic<std::uint32_t>[]>(static_cast<std::size_t>(capacity));
  for (int i = 0; i < capacity; ++i) samples_[i].store(0, std::memory_order_relaxed);
}

TimingSummary TimingWindow::summarize() const {
  const std::uint64_t count = count_.load(std::memory_order_acquire);
  const std::size_t n = static_cast<std::size_t>(
      std::min<std::uint64_t>(count, static_cast<std::uint64_t>(capacity_)));
  TimingSummary summary;
  summary.samples = n;
  if (n == 0) return summary;
  std::vector<std::uint32_t> values(n);
  for (std::size_t i = 0; i < n; ++i) values[i] = samples_[i].load(std::memory_order_relaxed);
  const auto at = [&](double fraction) {
    const auto k = static_cast<std::size_t>(std::llround(fraction * static_cast<double>(n - 1)));
    std::nth_element(values.begin(), values.begin() + static_cast<std::ptrdiff_t>(k), values.end());
    return 1e-3 * values[k];
  };
  summary.p50_us = at(0.50);
  summary.p99_us = at(0.99);
  summary.max_us = 1e-3 * *std::max_element(values.begin(), values.end());
  return summary;
}

TimingHistogram::TimingHistogram()
    : bins_(std::make_unique<std::atomic<std::uint64_t>[]>(kBins + 1)) {
  for (int i = 0; i <= kBins; ++i) bins_[i].store(0, std::memory_order_relaxed);
}

TimingSummary TimingHistogram::summarize() const {
  std::vector<std::uint64_t> counts(kBins + 1);
  std::uint64_t total = 0;
  for (int i = 0; i <= kBins; ++i) {
    counts[i] = bins_[i].load(std::memory_order_relaxed);
    total += counts[i];
  }
  TimingSummary summary;
  summary.samples = total;
  if (total == 0) return summary;
  const double max_us = 1e-3 * static_cast<double>(max_.load(std::memory_order_relaxed));
  const auto at = [&](double fraction) {
    // The smallest bin edge below which at least `fraction` of the samples lie.
    const auto rank =
        static_cast<std::uint64_t>(std::llround(fraction * static_cast<double>(total)));
    std::uint64_t seen = 0;
    for (int i = 0; i <= kBins; ++i) {
      seen += counts[i];
      if (seen >= std::max<std::uint64_t>(rank, 1)) return std::min<double>(i + 1, max_us);
    }
    return max_us;
  };
  summary.p50_us = at(0.50);
  summary.p99_us = at(0.99);
  summary.max_us = max_us;
  return summary;
}

}  // namespace aldmp
