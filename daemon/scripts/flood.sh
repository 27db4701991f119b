#!/usr/bin/env bash
# The flood of issue 9, for SECONDS (default 60): aldmp_flood sends rejectable messages
# (malformed counts, wrong fingerprints, truncations, NaN and absurd values, stale sequences,
# from ~1000 senders) at 10,000/s to a real aldmpd while a legitimate sender keeps restarting a
# motion; the same length of time without the flood comes first. It is the process test
# HostileTraffic.AFloodChangesNothing run longer; it prints one "flood:" line with the figures
# (docs/daemon.md, "Floods") and fails if the motion changed, an acknowledgement was lost, the
# status rate or RSS grew, or deadline misses rose beyond the documented factor.
#   daemon/scripts/flood.sh [SECONDS]     (after scripts/test.sh or a build in build/release)
# udpm stays inside the private network namespace the test binary makes for itself.
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
seconds=${1:-60}
build=${ALDMP_BUILD:-$here/build/release}
tests="$build/tests/daemon/aldmp_daemon_tests"
if [ ! -x "$tests" ]; then
  echo "flood.sh: $tests is missing: build first (scripts/test.sh)" >&2
  exit 1
fi
echo "flood.sh: $seconds s quiet, then $seconds s flooded ($(nproc) cores, $(uname -r))"
ALDMP_FLOOD_SECONDS=$seconds "$tests" --gtest_filter=HostileTraffic.AFloodChangesNothing |
  grep -E '^flood:|OK|FAILED|Failure|Expected|actual'
