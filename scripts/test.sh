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
  bash scripts/configure.sh "$build" --sanitize
  export ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
  export LSAN_OPTIONS=suppressions=$here/tests/lsan.supp:print_suppressions=0
else
  build=build/release
  bash scripts/configure.sh "$build"  # the same configuration as scripts/demo.sh's: one build
fi
cmake --build "$build" -j "$jobs"
ctest --test-dir "$build" --output-on-failure -j "$jobs" --timeout 600
if [ "$build" = build/release ]; then
  # clang-format (.clang-format, 100 columns) and clang-tidy (.clang-tidy: bugprone-*,
  # functions within 80 lines) over the whole tree.
  bash scripts/format.sh --check
  bash scripts/tidy.sh --build "$build"
fi
