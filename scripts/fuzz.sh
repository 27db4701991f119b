#!/usr/bin/env bash
# Time-boxed fuzzing of every input parser (tests/fuzz, issue 9): builds the libFuzzer targets
# with clang (ASan + UBSan) in build/fuzz, runs each for SECONDS_PER_TARGET on a copy of its
# corpus (tests/fuzz/corpus/<target> plus the LCM seeds generated from lcmtypes/), and exits
# non-zero if any target crashed, printing the reproducer and how to replay it.
#   scripts/fuzz.sh [SECONDS_PER_TARGET]   (default 20)
# Environment: ALDMP_FUZZ_JOBS (parallel fuzzers, default: the number of cores),
# ALDMP_FUZZ_TARGETS (space-separated subset), ALDMP_FUZZ_OUT (default build/fuzz/runs),
# ALDMP_FUZZ_KEEP_GOING=1 (libFuzzer's fork mode: collect every crash in the time, not the first).
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$here"
seconds=${1:-20}
case "$seconds" in ''|*[!0-9]*) echo "fuzz.sh: SECONDS_PER_TARGET must be a whole number, got '$seconds'" >&2; exit 2;; esac
bash scripts/setup.sh
build=build/fuzz
targets=${ALDMP_FUZZ_TARGETS:-"target_command phase_command signed_command robot_state pose_target iiwa_status panda_status primitive_yaml daemon_config demonstration_csv library_yaml lcm_log"}
jobs=${ALDMP_FUZZ_JOBS:-$(nproc)}
out=${ALDMP_FUZZ_OUT:-$build/runs}

cmake -S . -B "$build" -G Ninja -DCMAKE_C_COMPILER=clang-14 -DCMAKE_CXX_COMPILER=clang++-14 \
  -DCMAKE_BUILD_TYPE=RelWithDebInfo -DALDMP_FUZZ=ON -DALDMP_SANITIZE=ON -DALDMP_BUILD_BENCH=OFF >/dev/null
build_targets=(aldmp_make_lcm_seeds)
for t in $targets; do build_targets+=("aldmp_fuzz_$t"); done
log=$(mktemp)
if ! cmake --build "$build" -j "$(nproc)" --target "${build_targets[@]}" >"$log" 2>&1; then
  tail -50 "$log" >&2
  echo "fuzz.sh: build failed (log above)" >&2
  exit 1
fi
rm -f "$log"

rm -rf "$out"
mkdir -p "$out"
"$build/tests/fuzz/aldmp_make_lcm_seeds" "$out/seeds" >/dev/null
export ASAN_OPTIONS=detect_leaks=1:abort_on_error=1:allocator_may_return_null=1
export UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1

run_one() {
  local t=$1 dir="$out/$1"
  mkdir -p "$dir/corpus" "$dir/artifacts"
  cp tests/fuzz/corpus/"$t"/* "$dir/corpus/" 2>/dev/null || true
  if [ -d "$out/seeds/$t" ]; then cp "$out/seeds/$t"/* "$dir/corpus/"; fi
  local mode=()
  if [ "${ALDMP_FUZZ_KEEP_GOING:-0}" = 1 ]; then mode=(-fork=1 -ignore_crashes=1 -ignore_ooms=1 -ignore_timeouts=1); fi
  # -rss_limit_mb: a decode that trusts a count of 2^30 allocates gigabytes: a crash here.
  "$build/tests/fuzz/aldmp_fuzz_$t" "$dir/corpus" -max_total_time="$seconds" -rss_limit_mb=2048 \
    -timeout=10 -max_len=8192 -print_final_stats=1 -artifact_prefix="$dir/artifacts/" "${mode[@]}" \
    >"$dir/log.txt" 2>&1 || return 1
  # Fork mode exits 0 after crashes it ignored: the artifacts say.
  ! ls "$dir"/artifacts/* >/dev/null 2>&1
}

echo "== fuzz: ${seconds}s per target, $jobs at a time: $targets"
pids=()
names=()
failed=()
for t in $targets; do
  run_one "$t" &
  pids+=($!)
  names+=("$t")
  if [ "${#pids[@]}" -ge "$jobs" ]; then
    wait "${pids[0]}" || failed+=("${names[0]}")
    pids=("${pids[@]:1}")
    names=("${names[@]:1}")
  fi
done
for i in "${!pids[@]}"; do wait "${pids[$i]}" || failed+=("${names[$i]}"); done

for t in $targets; do
  # The final statistics (one process), or the last status line of fork mode (#N: ...).
  runs=$( { grep -o 'stat::number_of_executed_units: *[0-9]*' "$out/$t/log.txt" | grep -o '[0-9]*$' ||
            grep -o '^#[0-9]*:' "$out/$t/log.txt" | tail -1 | tr -d '#:'; } | tail -1)
  echo "fuzz: $t: ${runs:-?} executions"
done
if [ "${#failed[@]}" -gt 0 ]; then
  for t in "${failed[@]}"; do
    echo "fuzz: $t FAILED; log $out/$t/log.txt:" >&2
    grep -E 'ERROR|SUMMARY|invariant|terminate|Test unit written' "$out/$t/log.txt" | head -20 >&2 || tail -30 "$out/$t/log.txt" >&2
    for f in "$out/$t"/artifacts/*; do
      [ -e "$f" ] || continue
      echo "fuzz: reproducer $f (replay: $build/tests/fuzz/aldmp_fuzz_$t $f; keep it in tests/fuzz/corpus/$t/)" >&2
      od -A d -t x1 "$f" | head -8 >&2
    done
  done
  exit 1
fi
echo "fuzz: no crash"
