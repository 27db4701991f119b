#!/usr/bin/env bash
# Times `aldmp fit` on the benchmark inputs of make_bench_demos.py (results: docs/cli.md).
#   tools/bench/run_bench.sh [ALDMP_BINARY] [RUNS]
# Default binary: build-cli/tools/aldmp. Needs hyperfine (apt package `hyperfine`).
# Outputs go to a fresh folder on the disk of the repository (every YAML is fsync'ed by
# save_primitive) and, for comparison, to /dev/shm (tmpfs: fsync costs nothing).
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
aldmp=$(realpath "${1:-$here/build-cli/tools/aldmp}")
runs=${2:-20}
python="${ALDMP_PYTHON:-$here/.venv/bin/python}"
command -v hyperfine >/dev/null || { echo "run_bench.sh: needs hyperfine (apt-get install hyperfine)" >&2; exit 2; }

work=$(mktemp -d "$(dirname "$aldmp")/bench.XXXXXX")  # on the disk, beside the binary
shm=$(mktemp -d /dev/shm/aldmp-bench.XXXXXX)
trap 'rm -rf "$work" "$shm"' EXIT
"$python" "$here/tools/bench/make_bench_demos.py" "$work/in"
cd "$work/in"
inputs=$(ls reach/*.csv | tr '\n' ' ')

lscpu | grep 'Model name' | sed 's/  */ /g'
echo "cores: $(nproc); load average: $(cut -d' ' -f1-3 /proc/loadavg)"
hyperfine -N --style none --warmup 3 --runs "$runs" --export-json "$work/batch.json" \
  --prepare "rm -rf $work/out $shm/out" \
  "$aldmp fit $inputs --out-dir $work/out --basis 20 -q" \
  "$aldmp fit $inputs --out-dir $shm/out --basis 20 -q" \
  "$aldmp fit $inputs --out-dir $shm/out --basis 20 -q --jobs 1" >/dev/null
hyperfine -N --style none --warmup 3 --runs "$runs" --export-json "$work/single.json" \
  "$aldmp fit arm7_10s.csv -o $work/arm7.yaml" \
  "$aldmp fit arm7_10s.csv -o $work/arm7.yaml --no-assess" \
  "$aldmp fit arm7_10s.csv -o $shm/arm7.yaml --no-assess" >/dev/null
"$python" - "$work/batch.json" "$work/single.json" "$work" "$shm" <<'PY'
import json, sys
work, shm = sys.argv[3], sys.argv[4]
for path in sys.argv[1:3]:
    for r in json.load(open(path))["results"]:
        command = r["command"]
        if " reach/" in command:  # shorten the 805 input names
            first = command.index(" reach/")
            last = command.rindex(".csv") + 4
            command = command[:first] + " reach/*.csv" + command[last:]
        command = command.replace(work, "DISK").replace(shm, "TMPFS")
        command = "aldmp" + command.split("/aldmp", 1)[1]
        print(f"median {r['median']*1e3:7.1f} ms  min {r['min']*1e3:7.1f}  max {r['max']*1e3:7.1f}"
              f"  ({len(r['times'])} runs)  {command}")
PY
