"""Shared plumbing of the paper-reproduction experiments (docs/reproduction.md).

Everything numerical about primitives goes through the real `aldmp` program: `aldmp fit` (batch),
`aldmp features` and `aldmp rollout`. This module only writes demonstrations as CSV, runs the
program and reads its tables back; it fits nothing itself.
"""
import argparse
import os
import shutil
import subprocess
import sys
import time

import numpy as np

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
DEFAULT_OUT = os.path.join(REPO, "out", "experiments")
DATA = os.path.join(REPO, "data")


class ExperimentError(Exception):
    """A failure with a message meant for the user (printed by main, exit status 1)."""


def find_aldmp(explicit=None):
    """The aldmp binary: --aldmp, else $ALDMP, else the usual build folders, else PATH."""
    candidates = [explicit] if explicit else []
    if not explicit:
        if os.environ.get("ALDMP"):
            candidates.append(os.environ["ALDMP"])
        candidates += [os.path.join(REPO, folder, "tools", "aldmp")
                       for folder in ("build/release", "build", "build-exp")]
        on_path = shutil.which("aldmp")
        if on_path:
            candidates.append(on_path)
    for candidate in candidates:
        if candidate and os.path.isfile(candidate) and os.access(candidate, os.X_OK):
            return candidate
    tried = ", ".join(c for c in candidates if c) or "nothing"
    raise ExperimentError(
        f"no aldmp binary found (tried {tried}); build it (cmake --build BUILD --target "
        "aldmp_cli) and pass --aldmp BUILD/tools/aldmp")


def run(command):
    """Runs a command; raises ExperimentError with its stderr if it fails."""
    result = subprocess.run(command, capture_output=True, text=True)
    if result.returncode != 0:
        shown = " ".join(command[:8]) + (" ..." if len(command) > 8 else "")
        raise ExperimentError(f"`{shown}` exited with {result.returncode}:\n"
                              f"{result.stderr.strip() or result.stdout.strip()}")
    return result.stdout


def write_demonstration(path, time_stamps, positions, columns):
    """A demonstration CSV as `aldmp fit` reads it (10 significant digits, like data/)."""
    table = np.column_stack([time_stamps, positions])
    lines = [",".join(["t"] + list(columns))]
    lines += [",".join(f"{value:.10g}" for value in row) for row in table]
    with open(path, "w") as f:
        f.write("\n".join(lines) + "\n")


def fit_batch(aldmp, inputs, out_dir, kind, basis, scaling, jobs=None):
    """`aldmp fit IN... --out-dir DIR` (one call for all inputs); returns the YAML paths."""
    command = [aldmp, "fit", *inputs, "--out-dir", out_dir, "--basis", str(basis),
               "--kind", kind, "--scaling", scaling, "--quiet"]
    if jobs:
        command += ["--jobs", str(jobs)]
    run(command)
    stems = [os.path.splitext(os.path.basename(path))[0] for path in inputs]
    return [os.path.join(out_dir, stem + ".yaml") for stem in stems]


def features(aldmp, primitives, output):
    """`aldmp features PRIM... -o CSV`; returns (names, matrix rows in the order given)."""
    run([aldmp, "features", *primitives, "-o", output])
    with open(output) as f:
        header = f.readline().strip().split(",")
        if not header or header[0] != "name":
            raise ExperimentError(f"{output}: header does not start with 'name'")
        names, rows = [], []
        for line_number, line in enumerate(f, start=2):
            cells = line.strip().split(",")
            if len(cells) != len(header):
                raise ExperimentError(f"{output}:{line_number}: {len(cells)} cells, "
                                      f"header has {len(header)}")
            names.append(cells[0])
            rows.append([float(cell) for cell in cells[1:]])
    return names, np.array(rows)


def rollout(aldmp, primitive, output):
    """`aldmp rollout PRIM -o CSV`; returns the columns as a dict of arrays."""
    run([aldmp, "rollout", primitive, "-o", output, "--quiet"])
    return read_table(output)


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
    """The options every experiment takes: --aldmp and --out-dir (results in OUT/experiment/)."""
    parser = argparse.ArgumentParser(description=doc,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--aldmp", help="the aldmp binary (default: $ALDMP, build/release/tools/"
                        "aldmp, build/tools/aldmp, build-exp/tools/aldmp, PATH)")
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
