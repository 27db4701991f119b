#pragma once
// Counts heap allocations (malloc, calloc, realloc, aligned allocation and operator new) made
// by any thread while a scope is armed. Link `aldmp_allocation_counter` into a test binary.
// Under AddressSanitizer the allocator cannot be interposed: available() is false and tests
// that depend on the counter should GTEST_SKIP() (the normal CI build runs them).
#include <cstdint>

namespace aldmp::test {

bool allocation_counter_available() noexcept;

class CountAllocations {
 public:
  CountAllocations() noexcept;
  ~CountAllocations();
  CountAllocations(const CountAllocations&) = delete;
  CountAllocations& operator=(const CountAllocations&) = delete;
  // Allocations since construction (all threads).
  std::uint64_t count() const noexcept;

 private:
  std::uint64_t start_;
};

}  // namespace aldmp::test
