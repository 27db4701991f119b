"""Shared frame of the experiment tests: arguments, the Python environment, and the checks.

Each check prints one line with the measured value and its bound; the run ends with
'N passed, N failed' and exits 1 if any failed.
"""
import argparse
import importlib
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
EXPERIMENTS = os.path.join(os.path.dirname(os.path.dirname(HERE)), "experiments")
REQUIRED = ("numpy", "sklearn", "matplotlib", "aldmp")


def setup(description):
    """Parses --aldmp and --work-dir; fails clearly if the venv lacks a required package."""
    parser = argparse.ArgumentParser(description=description)
    parser.add_argument("--aldmp", required=True, help="the aldmp binary under test")
    parser.add_argument("--work-dir", required=True, help="scratch folder (made if missing)")
    args = parser.parse_args()
    missing = []
    for module in REQUIRED:
        try:
            importlib.import_module(module)
        except ImportError as error:
            missing.append(f"{module} ({error})")
    if missing:
        print(f"FAIL: {sys.executable} lacks {', '.join(missing)}; the experiment tests need "
              "the project venv: bash scripts/setup.sh (or .venv/bin/pip install -r "
              "requirements.txt)", file=sys.stderr)
        sys.exit(1)
    if not os.access(args.aldmp, os.X_OK):
        print(f"FAIL: --aldmp {args.aldmp} is not an executable file", file=sys.stderr)
        sys.exit(1)
    os.makedirs(args.work_dir, exist_ok=True)
    sys.path.insert(0, EXPERIMENTS)
    return args


class Checks:
    def __init__(self):
        self.passed = 0
        self.failed = 0

    def check(self, ok, what):
        print(f"{'ok  ' if ok else 'FAIL'} {what}")
        if ok:
            self.passed += 1
        else:
            self.failed += 1

    def at_most(self, value, bound, what, unit=""):
        self.check(value <= bound, f"{what}: {value:.6g}{unit} <= {bound:g}{unit}")

    def at_least(self, value, bound, what, unit=""):
        self.check(value >= bound, f"{what}: {value:.6g}{unit} >= {bound:g}{unit}")

    def finish(self):
        print(f"{self.passed} passed, {self.failed} failed")
        return 1 if self.failed else 0
