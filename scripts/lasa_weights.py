#!/usr/bin/env python3
"""How far the shape weights of the default fit move under noise on the LASA recordings (issue 24,
part 4).

    .venv/bin/python scripts/lasa_weights.py --aldmp build/release/tools/aldmp [--out out/lasa_weights]
        [--demos 1] [--seeds 1,2,3] [--noise 0.005] [--mat-dir DIR] [--jobs 2] [-- FIT OPTIONS]

Takes the first --demos demonstrations of each of the 30 LASA shapes (loaded as
scripts/lasa_timing.py does), fits each clean and with white noise of --noise x L added to x and
y (L the clean fit's path length; one noisy copy per seed, numpy's default_rng(seed)) with the
default `aldmp fit` (options after `--` are passed to every fit), and prints per shape and over
all fits the relative weight motion ||W_noisy - W_clean||_F / ||W_clean||_F (as
test::relative_difference in tests/core/test_util.hpp): the median, p90 and max, and the worst
fits. Every figure goes to OUT/lasa_weights.csv.
"""
import argparse
import os
import re
import subprocess
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from lasa_timing import demos, mat_dir, write_csv  # noqa: E402

ROW = re.compile(r"^\s+- \[(?P<values>[^\]]*)\]")


def read_primitive(path):
    """(weights as a dofs x N array, length) of an aldmp-primitive file."""
    weights, length, in_weights = [], None, False
    with open(path) as f:
        for line in f:
            if line.startswith("weights:"):
                in_weights = True
                continue
            found = ROW.match(line) if in_weights else None
            if found:
                weights.append([float(v) for v in found["values"].split(",")])
                continue
            in_weights = False
            if line.startswith("length:"):
                length = float(line.split(":", 1)[1])
    if not weights or length is None:
        sys.exit(f"lasa_weights: {path} has no weights or length")
    return np.array(weights), length


def fit_all(aldmp, csvs, out_dir, jobs, extra):
    command = [aldmp, "fit", *csvs, "--out-dir", out_dir, "--jobs", str(jobs), *extra]
    run = subprocess.run(command, capture_output=True, text=True)
    if run.returncode != 0:
        sys.exit(f"lasa_weights: {' '.join(command[:2])} ... failed ({run.returncode}):\n{run.stderr}")


def main():
    argv = sys.argv[1:]
    extra = argv[argv.index("--") + 1:] if "--" in argv else []
    argv = argv[:argv.index("--")] if "--" in argv else argv
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--aldmp", default="build/release/tools/aldmp")
    parser.add_argument("--out", default="out/lasa_weights")
    parser.add_argument("--demos", type=int, default=1, help="demonstrations per shape [1]")
    parser.add_argument("--seeds", default="1,2,3", help="noise seeds, comma-separated [1,2,3]")
    parser.add_argument("--noise", type=float, default=0.005, help="noise sigma / L [0.005]")
    parser.add_argument("--mat-dir", help="folder of the LASA .mat files")
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--worst", type=int, default=5, help="worst fits listed [5]")
    args = parser.parse_args(argv)
    seeds = [int(s) for s in args.seeds.split(",")]

    clean_dir = os.path.join(args.out, "clean")
    noisy_dir = os.path.join(args.out, "noisy")
    os.makedirs(clean_dir, exist_ok=True)
    os.makedirs(noisy_dir, exist_ok=True)
    recordings = {}
    for name, t, pos in demos(mat_dir(args.mat_dir)):
        if int(name.rsplit("_demo", 1)[1]) > args.demos:
            continue
        write_csv(os.path.join(clean_dir, name + ".csv"), t, pos)
        recordings[name] = (t, pos)
    fit_all(args.aldmp, [os.path.join(clean_dir, n + ".csv") for n in recordings], clean_dir,
            args.jobs, extra)
    clean = {n: read_primitive(os.path.join(clean_dir, n + ".yaml")) for n in recordings}

    noisy_csvs = []
    for name, (t, pos) in recordings.items():
        sigma = args.noise * clean[name][1]
        for seed in seeds:
            noisy = pos + np.random.default_rng(seed).normal(0.0, sigma, pos.shape)
            path = os.path.join(noisy_dir, f"{name}_seed{seed}.csv")
            write_csv(path, t, noisy)
            noisy_csvs.append(path)
    fit_all(args.aldmp, noisy_csvs, noisy_dir, args.jobs, extra)

    rows = []
    for name in recordings:
        reference = clean[name][0]
        for seed in seeds:
            weights = read_primitive(os.path.join(noisy_dir, f"{name}_seed{seed}.yaml"))[0]
            moved = np.linalg.norm(weights - reference) / np.linalg.norm(reference)
            rows.append((name, seed, 100.0 * moved))
    with open(os.path.join(args.out, "lasa_weights.csv"), "w") as f:
        f.write("demonstration,seed,weights_moved_percent\n")
        for name, seed, moved in rows:
            f.write(f"{name},{seed},{moved:.4f}\n")
    moved = np.array([r[2] for r in rows])
    print(f"{len(recordings)} demonstrations x {len(seeds)} seeds, noise {100 * args.noise:g} % of L"
          + (f", fit options: {' '.join(extra)}" if extra else ""))
    print(f"weights moved: median {np.median(moved):.2f} %, p90 {np.percentile(moved, 90):.2f} %, "
          f"max {moved.max():.2f} %")
    for name, seed, value in sorted(rows, key=lambda r: -r[2])[:args.worst]:
        print(f"  {name} seed {seed}: {value:.2f} %")


if __name__ == "__main__":
    main()
