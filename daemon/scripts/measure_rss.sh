#!/usr/bin/env bash
# Resident memory of aldmpd with 100 primitives loaded, and its growth over a long run with
# commands flowing (docs/daemon.md, "Measured").
#   daemon/scripts/measure_rss.sh [BUILD_DIR] [SECONDS] [OUT_DIR]
# Runs inside a private network namespace (udpm on its loopback only). Writes OUT_DIR/rss.csv
# (seconds, VmRSS kB) and prints a summary.
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
build=$(realpath "${1:-$here/build}")
seconds=${2:-600}
out=$(realpath -m "${3:-$(mktemp -d /tmp/aldmpd-rss.XXXXXX)}")
mkdir -p "$out/primitives"

if [ -z "${ALDMP_IN_NETNS:-}" ]; then
  # 100 primitives of the 7-DOF demonstration, N = 20..119 basis functions.
  for n in $(seq 20 119); do
    "$build/tools/aldmp" fit "$here/data/arm7.csv" --basis "$n" --name "arm7_n$n" --no-assess \
      -q -o "$out/primitives/arm7_n$n.yaml"
  done
  exec unshare --net env ALDMP_IN_NETNS=1 "$0" "$build" "$seconds" "$out"
fi

ip link set lo up
ip route add 224.0.0.0/4 dev lo
aldmp="$build/tools/aldmp"
"$build/daemon/aldmpd" --primitive "$out/primitives" 2>"$out/aldmpd.log" &
daemon=$!
trap 'kill -TERM $daemon 2>/dev/null || true' EXIT
"$aldmp" echo --channel ALDMP_STATUS --count 1 --timeout 20 >/dev/null  # up and publishing

# Commands all along: a start of another primitive every 4 s, a goal change, a pause and a
# resume, a speed change.
(
  i=0
  while kill -0 $daemon 2>/dev/null; do
    n=$((20 + i % 100))
    "$aldmp" send -q start "arm7_n$n" || true
    sleep 1
    "$aldmp" send -q goal 0.1,-0.4,0.3,-1.5,0.2,1.2,0.5 || true
    "$aldmp" send -q pause || true
    sleep 0.5
    "$aldmp" send -q resume || true
    "$aldmp" send -q speed "$(( (i % 3) + 1 ))" || true
    sleep 2.5
    i=$((i + 1))
  done
) >/dev/null 2>&1 &
client=$!

echo "seconds,rss_kb" >"$out/rss.csv"
start=$(date +%s)
while true; do
  now=$(( $(date +%s) - start ))
  rss=$(awk '/^VmRSS/ {print $2}' "/proc/$daemon/status")
  echo "$now,$rss" >>"$out/rss.csv"
  [ "$now" -ge "$seconds" ] && break
  sleep 10
done
"$aldmp" echo --channel ALDMP_STATUS --count 1 >"$out/status.json"
kill -TERM $daemon
wait $daemon
# The client's loop ends with the daemon; killing it would orphan its current sleep or send.
wait $client 2>/dev/null || true
trap - EXIT

# Growth from the first sample after the first commands ran (10 s) to the end.
settled=$(sed -n 3p "$out/rss.csv" | cut -d, -f2)
last=$(tail -1 "$out/rss.csv" | cut -d, -f2)
max=$(tail -n +2 "$out/rss.csv" | cut -d, -f2 | sort -n | tail -1)
echo "aldmpd with 100 primitives: VmRSS $settled kB at 10 s, $last kB at $seconds s" \
  "(max $max kB, growth $((last - settled)) kB)"
echo "samples: $out/rss.csv; daemon log: $out/aldmpd.log; final status: $out/status.json"
grep -o '"commands_accepted":[0-9]*,"commands_rejected":[0-9]*' "$out/status.json" || true
