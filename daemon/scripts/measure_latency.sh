#!/usr/bin/env bash
# Wake-up latency of aldmpd at 1 kHz next to cyclictest at the same priority, run side by side,
# and aldmpd's tick compute time, for a 7-DOF N = 50 primitive with commands flowing
# (docs/daemon.md, "Measured"). Needs root (SCHED_FIFO) and rt-tests.
#   daemon/scripts/measure_latency.sh [BUILD_DIR] [SECONDS] [PRIORITY] [OUT_DIR]
#   env ALDMPD_CPU=N pins aldmpd's tick thread to CPU N (realtime.cpu); default: not pinned
# Runs inside a private network namespace (udpm on its loopback only), with an `aldmp echo`
# subscriber receiving every setpoint (as a robot driver would).
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
build=$(realpath "${1:-$here/build}")
seconds=${2:-60}
priority=${3:-80}
out=$(realpath -m "${4:-$(mktemp -d /tmp/aldmpd-latency.XXXXXX)}")
mkdir -p "$out"

if [ -z "${ALDMP_IN_NETNS:-}" ]; then
  "$build/tools/aldmp" fit "$here/data/arm7.csv" --basis 50 --name arm7_n50 --no-assess -q \
    -o "$out/arm7_n50.yaml"
  printf 'realtime:\n  priority: %s\n  cpu: %s\n' "$priority" "${ALDMPD_CPU:--1}" >"$out/aldmpd.yaml"
  exec unshare --net env ALDMP_IN_NETNS=1 "$0" "$build" "$seconds" "$priority" "$out"
fi

ip link set lo up
ip route add 224.0.0.0/4 dev lo
aldmp="$build/tools/aldmp"
"$build/daemon/aldmpd" --config "$out/aldmpd.yaml" --primitive "$out/arm7_n50.yaml" \
  2>"$out/aldmpd.log" &
daemon=$!
trap 'kill -TERM $daemon 2>/dev/null || true' EXIT
"$aldmp" echo --channel ALDMP_STATUS --count 1 --timeout 20 >/dev/null
"$aldmp" echo >/dev/null &  # a subscriber of every setpoint, until killed
listener=$!

# Motion all along: start, goal change, pause, resume, every 4 s.
(
  while kill -0 $daemon 2>/dev/null; do
    "$aldmp" send -q start arm7_n50 || true
    sleep 1
    "$aldmp" send -q goal 0.1,-0.4,0.3,-1.5,0.2,1.2,0.5 || true
    sleep 1
    "$aldmp" send -q pause || true
    sleep 0.5
    "$aldmp" send -q resume || true
    sleep 1.5
  done
) >/dev/null 2>&1 &
client=$!

cyclictest -m -q -p "$priority" -i 1000 -l $((seconds * 1000)) -h 20000 >"$out/cyclictest.txt"
kill -TERM $daemon
wait $daemon || true
trap - EXIT
kill $listener 2>/dev/null || true
# The client's loop ends with the daemon; killing it would orphan its current sleep or send.
wait $listener $client 2>/dev/null || true

# cyclictest's histogram: "<us> <count>" lines; percentiles as the bin (1 us) below which the
# fraction lies, like aldmpd's own run-wide histogram.
awk '
  /^[0-9]+[ \t]+[0-9]+/ { count[$1 + 0] = $2; total += $2 }
  /^# Max Latencies/ { max = $4 }
  END {
    seen = 0; p50 = -1; p99 = -1
    for (us = 0; us <= 20000; us++) {
      seen += count[us]
      if (p50 < 0 && seen >= 0.50 * total) p50 = us + 1
      if (p99 < 0 && seen >= 0.99 * total) p99 = us + 1
    }
    printf "cyclictest (SCHED_FIFO %s, 1 kHz): p50 %d us, p99 %d us, max %d us (%d loops)\n", PRIO, p50, p99, max, total
  }' PRIO="$priority" "$out/cyclictest.txt" | tee "$out/summary.txt"
grep -E "real time:|stopped after|over the run" "$out/aldmpd.log" | sed 's/^/  /' | tee -a "$out/summary.txt"
echo "files: $out"
