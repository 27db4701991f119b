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
  # clang-tidy over the tree, except the files being rewritten in parallel (issue 22: the
  # merged executive core and the Stepper in parts); their findings are counted, not failed.
  bash scripts/tidy.sh --build "$build" \
    --exclude '^src/stepper' --exclude '^include/aldmp/stepper' \
    --exclude '^executive/src/(pose_)?executive\.cpp$' \
    --exclude '^executive/include/aldmp/executive/(pose_)?executive\.hpp$' \
    --exclude '^executive/(src|include/aldmp/executive)/[^/]*core'
fi
