"""Shared plumbing of the paper-reproduction experiments (docs/reproduction.md).

Everything numerical about primitives goes through the aldmp library, called through the Python
package (`import aldmp`: the same C++ library as the `aldmp` program, and the same primitives
bit for bit, tests/python/test_cli_roundtrip.py). This module writes demonstrations as CSV, fits
them as `aldmp fit` does and reads tables back; it computes nothing about primitives itself.
"""
import argparse
import concurrent.futures
import os
import subprocess
import sys
import time

import numpy as np

try:
    import aldmp
except ImportError as error:  # reported when an experiment needs it (ExperimentError)
    aldmp = None
    _ALDMP_IMPORT_ERROR = error

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
DEFAULT_OUT = os.path.join(REPO, "out", "experiments")
DATA = os.path.join(REPO, "data")


class ExperimentError(Exception):
    """A failure with a message meant for the user (printed by main, exit status 1)."""


def write_demonstration(path, time_stamps, positions, columns):
    """A demonstration CSV as `aldmp fit` reads it (10 significant digits, like data/)."""
    table = np.column_stack([time_stamps, positions])
    lines = [",".join(["t"] + list(columns))]
    lines += [",".join(f"{value:.10g}" for value in row) for row in table]
    with open(path, "w") as f:
        f.write("\n".join(lines) + "\n")


def require_package():
    if aldmp is None:
        raise ExperimentError(
            f"the aldmp package is missing from {sys.executable} ({_ALDMP_IMPORT_ERROR}); "
            "install it: .venv/bin/pip install --no-build-isolation . (scripts/setup.sh does)")


def fit_batch(inputs, kind, basis, scaling, jobs=None):
    """Fits each demonstration CSV as `aldmp fit IN... --out-dir DIR --kind K --basis N
    --scaling S` does (read_csv, then fit named by the file stem), in `jobs` threads (the fit
    releases the GIL); returns the primitives in the order of the inputs."""
    require_package()

    def fit_one(path):
        demo = aldmp.read_csv(path)
        stem = os.path.splitext(os.path.basename(path))[0]
        return aldmp.fit(demo.time, demo.positions, kind=kind, basis=basis, scaling=scaling,
                         name=stem)

    with concurrent.futures.ThreadPoolExecutor(jobs or os.cpu_count()) as pool:
        futures = [pool.submit(fit_one, path) for path in inputs]
    failed = [(path, f.exception()) for path, f in zip(inputs, futures) if f.exception()]
    if failed:
        lines = [f"{path}: {error}" for path, error in failed]
        lines.append(f"{len(failed)} of {len(inputs)} files failed: "
                     + " ".join(path for path, _ in failed))
        raise ExperimentError("\n".join(lines))
    return [f.result() for f in futures]


def features(primitives):
    """The names and the weight table (a row per primitive) of `aldmp features`."""
    try:
        return [p.name for p in primitives], aldmp.features(primitives)
    except aldmp.Error as error:
        raise ExperimentError(str(error))


def rollout(primitive):
    """aldmp.rollout as the columns of `aldmp rollout -o CSV` (t, phase, s, sdot, pos_j,
    vel_j, acc_j for j = 1..dofs), a dict of arrays."""
    trajectory = aldmp.rollout(primitive)
    table = {"t": trajectory.t, "phase": trajectory.phase, "s": trajectory.s,
             "sdot": trajectory.sdot,
             # Time at which the demonstrated path was completed (the switch to Eqs. 39-40).
             "path_end_time": np.full(len(trajectory.t), trajectory.path_end_time)}
    for prefix, block in (("pos", trajectory.position), ("vel", trajectory.velocity),
                          ("acc", trajectory.acceleration)):
        for j in range(block.shape[1]):
            table[f"{prefix}_{j + 1}"] = block[:, j]
    return table


def read_table(path):
    """A CSV with a header row (lines starting with '#' skipped) as a dict of columns."""
    with open(path) as f:
        lines = [line for line in f if line.strip() and not line.startswith("#")]
    header = lines[0].strip().split(",")
    values = np.loadtxt(lines[1:], delimiter=",", ndmin=2)
    return {name: values[:, j] for j, name in enumerate(header)}


def relative_difference(a, b):
    """||a - b|| / ||a|| (Frobenius), the measure of the core test SpeedInvariance."""
    return float(np.linalg.norm(np.asarray(a) - np.asarray(b)) / np.linalg.norm(a))


def speed_over_arc_length(time_stamps, positions):
    """Speed ||ydot|| and normalized arc length s/L of a sampled motion (for plots only)."""
    velocity = np.gradient(positions, time_stamps, axis=0)
    speed = np.linalg.norm(velocity, axis=1)
    steps = np.diff(time_stamps) * 0.5 * (speed[1:] + speed[:-1])
    arc = np.concatenate([[0.0], np.cumsum(steps)])
    return arc / arc[-1], speed


def machine():
    """The CPU model line of lscpu, for reports."""
    try:
        for line in subprocess.run(["lscpu"], capture_output=True, text=True).stdout.splitlines():
            if line.startswith("Model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return "unknown CPU"


class Stopwatch:
    """Wall-clock sections, reported at the end of a run."""

    def __init__(self):
        self.start = time.perf_counter()
        self.sections = []

    def lap(self, label):
        now = time.perf_counter()
        previous = self.sections[-1][2] if self.sections else self.start
        self.sections.append((label, now - previous, now))

    def total(self):
        return time.perf_counter() - self.start

    def report(self):
        parts = ", ".join(f"{label} {seconds:.2f} s" for label, seconds, _ in self.sections)
        return f"wall time {self.total():.2f} s ({parts})"


def argument_parser(doc, experiment):
    """The options every experiment takes: --out-dir (results in OUT/experiment/) and --basis."""
    parser = argparse.ArgumentParser(description=doc,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    # Accepted and unused: these experiments run the aldmp package, no binary (older command
    # lines pass one).
    parser.add_argument("--aldmp", help=argparse.SUPPRESS)
    parser.add_argument("--out-dir", default=DEFAULT_OUT,
                        help=f"output folder; results go to OUT/{experiment}/ "
                             "(default %(default)s)")
    parser.add_argument("--basis", type=int, default=20, help="basis functions N (default 20)")
    return parser


def main_guard(function):
    """Runs main(); an ExperimentError becomes a message on stderr and exit status 1."""
    try:
        sys.exit(function())
    except ExperimentError as error:
        print(f"{os.path.basename(sys.argv[0])}: {error}", file=sys.stderr)
        sys.exit(1)
