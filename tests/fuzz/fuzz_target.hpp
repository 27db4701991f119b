#pragma once
// The entry point every fuzz target defines (libFuzzer's), and the rule they share: bad input
// may only end in aldmp::Error. Anything else (another exception, a crash, a sanitizer report,
// a violated invariant through fuzz_require) fails: libFuzzer records the input as a crash,
// and the replay driver (replay_main.cpp) exits non-zero.
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size);

namespace aldmp::fuzz {

// An invariant of accepted input (finite values, a lossless round trip, ...): abort if broken.
inline void require(bool condition, const char* what) {
  if (!condition) {
    std::fprintf(stderr, "fuzz invariant violated: %s\n", what);
    std::abort();
  }
}

}  // namespace aldmp::fuzz
