#!/usr/bin/env bash
# Sets up (idempotent), builds warnings-as-errors, and runs the whole test suite with ctest.
#   scripts/test.sh              Release build in build/release
#   scripts/test.sh --sanitize   AddressSanitizer + UndefinedBehaviorSanitizer build in build/asan
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$here"
bash scripts/setup.sh
jobs=$(nproc)
if [ "${1:-}" = "--sanitize" ]; then
  build=build/asan
  flags=(-DCMAKE_BUILD_TYPE=RelWithDebInfo -DALDMP_SANITIZE=ON -DALDMP_BUILD_BENCH=OFF)
  export ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
  export LSAN_OPTIONS=suppressions=$here/tests/lsan.supp:print_suppressions=0
else
  build=build/release
  flags=(-DCMAKE_BUILD_TYPE=Release)
fi
cmake -S . -B "$build" -G Ninja -DALDMP_STRICT=ON "${flags[@]}" >/dev/null
cmake --build "$build" -j "$jobs"
ctest --test-dir "$build" --output-on-failure -j "$jobs" --timeout 600
