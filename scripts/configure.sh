#!/usr/bin/env bash
# Configures a build folder with the options every script uses, so that scripts/demo.sh and
# scripts/test.sh share one build/release: whichever runs second neither reconfigures nor
# rebuilds what the first built (the README's two commands build the project once).
#   scripts/configure.sh [BUILD_DIR]               Release, warnings as errors (default build/release)
#   scripts/configure.sh BUILD_DIR --sanitize      AddressSanitizer + UBSan (scripts/test.sh --sanitize)
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build=${1:-$here/build/release}
if [ "${2:-}" = "--sanitize" ]; then
  flags=(-DCMAKE_BUILD_TYPE=RelWithDebInfo -DALDMP_SANITIZE=ON -DALDMP_BUILD_BENCH=OFF)
else
  flags=(-DCMAKE_BUILD_TYPE=Release)
fi
cmake -S "$here" -B "$build" -G Ninja -DALDMP_STRICT=ON "${flags[@]}" >/dev/null
