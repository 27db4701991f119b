"""Shared fixtures of the Python package's tests (docs/python.md, "Tests").

They test the installed package (`import aldmp`) against the real programs: the CLI `aldmp`
and the daemon `aldmpd`, from $ALDMP_CLI and $ALDMPD (ctest sets both) or build/release.
A missing program or package fails the test with a message; nothing is skipped.
"""
import os

import numpy as np
import pytest

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
DATA = os.path.join(REPO, "data")


def _program(variable, default):
    path = os.environ.get(variable) or os.path.join(REPO, "build", "release", default)
    if not os.access(path, os.X_OK):
        pytest.fail(f"{path} is not an executable (build it: ninja -C build/release "
                    f"{os.path.basename(default)}, or set ${variable})")
    return path


@pytest.fixture(scope="session")
def aldmp_cli():
    return _program("ALDMP_CLI", "tools/aldmp")


@pytest.fixture(scope="session")
def aldmpd():
    return _program("ALDMPD", "daemon/aldmpd")


def seven_dof(duration=10.0, rate=1000.0):
    """The benchmark demonstration of bench/bench_core.cpp: a 7-DOF rest-to-rest motion."""
    t = np.linspace(0.0, duration, int(duration * rate) + 1)
    u0 = t / duration
    u = u0**3 * (10 - 15 * u0 + 6 * u0**2)
    j = np.arange(7)
    Y = 0.3 * j + (0.5 + 0.1 * j) * u[:, None] + 0.2 * np.sin(3.0 * u[:, None] + j) - 0.2 * np.sin(j)
    return t, Y


def curve2d():
    table = np.loadtxt(os.path.join(DATA, "curve2d.csv"), delimiter=",", skiprows=2)
    return table[:, 0], table[:, 1:]
