#!/usr/bin/env python3
"""Call overhead of the Python package over the C++ library (docs/benchmarks.md, issue 14).

Runs the C++ benchmarks of bench/bench_core.cpp (fit of a 7-DOF, 10 s, 1 kHz demonstration with
N = 50; one ERK tick of that primitive) and the same work through `import aldmp`, one after the
other on the same machine, and prints a Markdown table with the overheads:
  fit:  aldmp.fit(t, Y, basis=50) (arrays in, Primitive out) against aldmp::fit, minimum and
        median over all repetitions (Google Benchmark's: the mean of a repetition; Python: one
        call each), and the wrapper's own cost measured alone (see wrapper_cost);
  step: stepper.step(out) into a preallocated setpoint, --steps ticks per round, restarted at
        10.5 s as in the C++ benchmark: the loop's mean per tick, and p50/p99/max of every call
        timed with time.perf_counter_ns (C++: clock_gettime), medians over the rounds.
Rounds alternate the C++ program and Python, so that both see the same load.

  .venv/bin/python bench/bench_python.py --bench build/release/bench/aldmp_bench_core
"""
import argparse
import json
import os
import platform
import subprocess
import sys
import time

import numpy as np

import aldmp


def seven_dof(duration=10.0):
    """The demonstration of bench/bench_core.cpp, sample for sample."""
    t = np.linspace(0.0, duration, int(duration * 1000.0) + 1)
    u0 = t / duration
    u = u0 * u0 * u0 * (10 - 15 * u0 + 6 * u0 * u0)
    j = np.arange(7)
    return t, 0.3 * j + (0.5 + 0.1 * j) * u[:, None] + 0.2 * np.sin(3.0 * u[:, None] + j) - 0.2 * np.sin(j)


def cpp_runs(program, name, repetitions):
    """Google Benchmark's per-repetition rows of one benchmark of bench/bench_core.cpp."""
    result = subprocess.run(
        [program, f"--benchmark_filter={name}", f"--benchmark_repetitions={repetitions}",
         "--benchmark_format=json"], capture_output=True, text=True, check=True)
    return [row for row in json.loads(result.stdout)["benchmarks"]
            if row.get("run_type") == "iteration"]


def seconds(row):
    return row["real_time"] * {"ns": 1e-9, "us": 1e-6, "ms": 1e-3, "s": 1.0}[row["time_unit"]]


def python_fits(t, Y, count):
    durations = []
    for _ in range(count):
        begin = time.perf_counter()
        aldmp.fit(t, Y, basis=50)
        durations.append(time.perf_counter() - begin)
    return durations


def wrapper_cost(t, Y, count):
    """What aldmp.fit adds to aldmp::fit, alone: the keywords, the conversion of t and Y into
    the library's storage, the call and an exception back. A NaN in the last sample makes the
    library refuse the demonstration after its validation scan (part of aldmp::fit too)."""
    bad = Y.copy()
    bad[-1, -1] = np.nan
    durations = []
    for _ in range(count):
        begin = time.perf_counter()
        try:
            aldmp.fit(t, bad, basis=50)
        except aldmp.Error:
            pass
        durations.append(time.perf_counter() - begin)
    return durations


def python_steps(primitive, steps):
    """The loop's mean per tick (no timer inside), then every call timed: p50, p99, max."""
    stepper = aldmp.Stepper(primitive)
    out = stepper.make_setpoint()
    start, rest = primitive.start, np.zeros(primitive.dofs)
    step, clock = stepper.step, time.perf_counter_ns
    stepper.start(start, rest)
    begin = time.perf_counter()
    for _ in range(steps):
        step(out)
        if out.time > 10.5:  # keep it on the path, as the C++ benchmark does
            stepper.start(start, rest)
    mean = (time.perf_counter() - begin) / steps
    stepper.start(start, rest)
    durations = np.empty(steps)
    for k in range(steps):
        before = clock()
        step(out)
        durations[k] = clock() - before
        if out.time > 10.5:
            stepper.start(start, rest)
    durations *= 1e-9
    return mean, np.percentile(durations, 50), np.percentile(durations, 99), durations.max()


def machine():
    for line in subprocess.run(["lscpu"], capture_output=True, text=True).stdout.splitlines():
        if line.startswith("Model name"):
            return line.split(":", 1)[1].strip()
    return platform.processor() or "unknown"


def main():
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--bench", default="build/release/bench/aldmp_bench_core",
                        help="the C++ benchmark program (default %(default)s)")
    parser.add_argument("--rounds", type=int, default=5, help="C++/Python rounds (default 5)")
    parser.add_argument("--steps", type=int, default=200000, help="ticks per round")
    args = parser.parse_args()
    if not os.access(args.bench, os.X_OK):
        sys.exit(f"{args.bench}: not an executable (ninja -C build/release aldmp_bench_core)")
    t, Y = seven_dof()
    primitive = aldmp.fit(t, Y, basis=50)  # also the warm-up
    # Rounds alternate C++ and Python so that both see the same load; fit: minimum and median
    # over every repetition of every round.
    cpp_fit, py_fit, cpp_tick, py_tick, wrapper = [], [], [], [], []
    for _ in range(args.rounds):
        cpp_fit += [seconds(row) for row in cpp_runs(args.bench, "BM_Fit7Dof10sN50/0", 5)]
        py_fit += python_fits(t, Y, 25)
        wrapper += wrapper_cost(t, Y, 200)
        row = cpp_runs(args.bench, "BM_Tick7DofN50_Erk", 1)[0]
        cpp_tick.append((seconds(row), row["p50_us"] * 1e-6, row["p99_us"] * 1e-6,
                         row["max_us"] * 1e-6))
        py_tick.append(python_steps(primitive, args.steps))
    cpp_tick, py_tick = np.median(cpp_tick, axis=0), np.median(py_tick, axis=0)
    us = 1e6
    print(f"machine: {machine()}, {os.cpu_count()} CPUs, load average "
          f"{os.getloadavg()[0]:.2f}, Python {platform.python_version()}, aldmp {aldmp.__version__}; "
          f"{args.rounds} rounds")
    print()
    print("| benchmark | C++ | Python | overhead | goal |")
    print("|---|---|---|---|---|")
    for label, pick in [("minimum", np.min), ("median", np.median)]:
        cpp, py = pick(cpp_fit), pick(py_fit)
        overhead = py / cpp - 1
        print(f"| fit AL-DMP, 7 DOF, 10 s at 1 kHz, N = 50: {label} of {len(cpp_fit)} (C++), "
              f"{len(py_fit)} (Python) | {cpp * 1e3:.2f} ms | {py * 1e3:.2f} ms | "
              f"{100 * overhead:+.1f} % | <= 10 %: {'met' if overhead <= 0.10 else 'NOT met'} |")
    cost = np.median(wrapper)
    print(f"| aldmp.fit's own cost (keywords, 10 001 x 7 doubles in, call, exception out), median "
          f"of {len(wrapper)} | | {cost * 1e6:.0f} us | {100 * cost / np.median(cpp_fit):.2f} % "
          f"of the C++ median fit | <= 10 %: {'met' if cost <= 0.1 * np.median(cpp_fit) else 'NOT met'} |")
    names = ("mean per tick (loop)", "p50", "p99", "max")
    for k, name in enumerate(names):
        overhead = py_tick[k] - cpp_tick[k]
        goal = f"<= 2 us: {'met' if overhead <= 2e-6 else 'NOT met'}" if k < 2 else ""
        print(f"| step(), 7 DOF, N = 50, ERK: {name} (median of rounds) | "
              f"{cpp_tick[k] * us:.2f} us | {py_tick[k] * us:.2f} us | {overhead * us:+.2f} us | "
              f"{goal} |")


if __name__ == "__main__":
    main()
