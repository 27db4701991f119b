#include "allocation_counter.hpp"

#include <atomic>
#include <cstddef>
#include <cstdlib>
#include <new>

#if defined(__SANITIZE_ADDRESS__)
#define ALDMP_NO_INTERPOSE 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define ALDMP_NO_INTERPOSE 1
#endif
#endif

namespace {
std::atomic<std::uint64_t> g_allocations{0};
std::atomic<int> g_armed{0};
inline void note() noexcept {
  if (g_armed.load(std::memory_order_relaxed) > 0) {
    g_allocations.fetch_add(1, std::memory_order_relaxed);
  }
}
}  // namespace

namespace aldmp::test {
#ifdef ALDMP_NO_INTERPOSE
bool allocation_counter_available() noexcept { return false; }
#else
bool allocation_counter_available() noexcept { return true; }
#endif
CountAllocations::CountAllocations() noexcept
    : start_(g_allocations.load(std::memory_order_relaxed)) {
  g_armed.fetch_add(1, std::memory_order_relaxed);
}
CountAllocations::~CountAllocations() { g_armed.fetch_sub(1, std::memory_order_relaxed); }
std::uint64_t CountAllocations::count() const noexcept {
  return g_allocations.load(std::memory_order_relaxed) - start_;
}
}  // namespace aldmp::test

#ifndef ALDMP_NO_INTERPOSE
// glibc's own entry points, so that C code (SUNDIALS, LCM) is counted too.
extern "C" {
void* __libc_malloc(std::size_t size);
void* __libc_calloc(std::size_t count, std::size_t size);
void* __libc_realloc(void* pointer, std::size_t size);
void* __libc_memalign(std::size_t alignment, std::size_t size);
void __libc_free(void* pointer);

void* malloc(std::size_t size) {
  note();
  return __libc_malloc(size);
}
void* calloc(std::size_t count, std::size_t size) {
  note();
  return __libc_calloc(count, size);
}
void* realloc(void* pointer, std::size_t size) {
  note();
  return __libc_realloc(pointer, size);
}
void* memalign(std::size_t alignment, std::size_t size) {
  note();
  return __libc_memalign(alignment, size);
}
void* aligned_alloc(std::size_t alignment, std::size_t size) {
  note();
  return __libc_memalign(alignment, size);
}
int posix_memalign(void** out, std::size_t alignment, std::size_t size) {
  note();
  void* pointer = __libc_memalign(alignment, size);
  if (pointer == nullptr) return 12;  // ENOMEM
  *out = pointer;
  return 0;
}
void free(void* pointer) { __libc_free(pointer); }
}
#endif
