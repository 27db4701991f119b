#!/usr/bin/env python3
"""New goals beside the peers (docs/benchmarks.md, "New goals, the same shape"; issue 25).

The issue's reaches (2-D: (0, 0) to (1, 0) in 1 s, minimum jerk, a sideways bump of 0.3; 3-D: the
same with 0.1 sin(2 pi p) out of the plane) fitted by each aldmp scaling (AL-DMP and standard
DMP) and by the peers' default DMPs, rolled out at 1 kHz to the goal grid of
tests/support/goal_grid.hpp: 0.1x, 0.3x, 0.6x, 1x, 2x, 3x the demonstrated offset, turned every
45 degrees from -180 to 180 in the plane of the motion (and, 3-D, out of it). Per method, over
the grid: the worst backwards excursion (the largest retreat along the start-to-goal direction,
or behind the start, in % of the new offset), and the worst RMS distance from the
similarity-transformed rollout to the demonstrated goal (the "same shape", in % of its path
length), sample by sample in time.

A manual comparison, not part of CI: it needs a Python with the aldmp package built from this
tree and the peers; every peer that is not installed is reported as missing:

    python3 -m venv --system-site-packages /work/venv-mp
    /work/venv-mp/bin/pip install movement_primitives==0.9.1 pytransform3d scipy numpy==1.26.4 \\
        lcm==1.5.3 scikit-build-core==1.1.2 nanobind==3.1.0
    /work/venv-mp/bin/pip install --no-build-isolation .
    /work/venv-mp/bin/python bench/goal_grid_peers.py
"""
import importlib.util

import numpy as np

import aldmp

PERIOD = 1e-3
RATIOS = [0.1, 0.3, 0.6, 1.0, 2.0, 3.0]


def reach(dofs):
    t = np.linspace(0.0, 1.0, 1001)
    p = t ** 3 * (10 - 15 * t + 6 * t ** 2)
    Y = np.zeros((len(t), dofs))
    Y[:, 0] = p
    Y[:, 1] = 0.3 * np.sin(np.pi * p)
    if dofs > 2:
        Y[:, 2] = 0.1 * np.sin(2 * np.pi * p)
    return t, Y


def frame(Y):
    e = (Y[-1] - Y[0]) / np.linalg.norm(Y[-1] - Y[0])
    across = (Y - Y[0]) - np.outer((Y - Y[0]) @ e, e)
    into = across[np.argmax(np.linalg.norm(across, axis=1))]
    into = into / np.linalg.norm(into)
    out = None
    if Y.shape[1] > 2:
        axes = np.eye(Y.shape[1]) - np.outer(np.eye(Y.shape[1]) @ e, e)
        axes -= np.outer(axes @ into, into)
        out = axes[np.argmax(np.linalg.norm(axes, axis=1))]
        out = out / np.linalg.norm(out)
    return e, into, out


def goals(y0, g, Y):
    e, into, out = frame(Y)
    norm = np.linalg.norm(g - y0)
    grid = []
    for across in [into] + ([out] if out is not None else []):
        for ratio in RATIOS:
            for deg in range(-180, 181, 45):
                if across is out and deg in (0, 180, -180):
                    continue
                a = np.radians(deg)
                grid.append(y0 + ratio * norm * (np.cos(a) * e + np.sin(a) * across))
    return grid


def similarity(d_ref, d):
    """s R: the minimal rotation taking d_ref's direction to d's, scaled by |d| / |d_ref|."""
    a, b = d_ref / np.linalg.norm(d_ref), d / np.linalg.norm(d)
    c = a @ b
    K = np.outer(b, a) - np.outer(a, b)
    if 1 + c < 1e-6:  # the half turn in the plane of the motion: done by the caller's frame
        return None
    return np.linalg.norm(d) / np.linalg.norm(d_ref) * (np.eye(len(a)) + K + K @ K / (1 + c))


def half_turn(d_ref, d, plane):
    a = d_ref / np.linalg.norm(d_ref)
    R = np.eye(len(a)) - 2 * np.outer(a, a) - 2 * np.outer(plane, plane)
    return np.linalg.norm(d) / np.linalg.norm(d_ref) * R


def backwards(P, y0, g):
    e = (g - y0) / np.linalg.norm(g - y0)
    p = (P - y0) @ e
    progress = np.maximum.accumulate(np.maximum(p, 0.0))
    return max(np.max(progress - p), np.max(-p), 0.0) / np.linalg.norm(g - y0)


def rms(P, Q):
    n = max(len(P), len(Q))
    P = np.vstack([P, np.repeat(P[-1:], n - len(P), axis=0)])
    Q = np.vstack([Q, np.repeat(Q[-1:], n - len(Q), axis=0)])
    return np.sqrt(np.mean(np.sum((P - Q) ** 2, axis=1)))


def length(P):
    return np.sum(np.linalg.norm(np.diff(P, axis=0), axis=1))


class Aldmp:
    def __init__(self, kind, scaling):
        self.name = f"aldmp {kind} {scaling}"
        self.kind, self.scaling = kind, scaling

    def fit(self, t, Y):
        try:
            self.p = aldmp.fit(t, Y, kind=self.kind, scaling=self.scaling)
        except aldmp.Error as error:
            return "a DOF with g - y0 ~ 0"
        return None

    def run(self, goal=None):
        options = {} if goal is None else {"goal": goal}
        return aldmp.rollout(self.p, period=PERIOD, max_time=3.0, **options).position


class MovementPrimitives:
    name = "movement_primitives DMP (defaults)"

    def fit(self, t, Y):
        from movement_primitives.dmp import DMP
        self.dmp = DMP(n_dims=Y.shape[1], execution_time=t[-1], dt=PERIOD, n_weights_per_dim=30,
                       int_dt=PERIOD)
        self.dmp.imitate(t, Y)
        self.y0 = Y[0]
        return None

    def run(self, goal=None):
        self.dmp.configure(start_y=self.y0, goal_y=goal if goal is not None else self.dmp.goal_y)
        _, P = self.dmp.open_loop(run_t=3.0)
        return P


def peers():
    methods = [Aldmp(kind, scaling) for kind in ("al-dmp", "dmp")
               for scaling in ("fixed", "goal-offset", "similarity")]
    missing = []
    if importlib.util.find_spec("movement_primitives"):
        methods.append(MovementPrimitives())
    else:
        missing.append("movement_primitives")
    if not importlib.util.find_spec("dmpbbo"):
        missing.append("dmpbbo")
    return methods, missing


def main():
    methods, missing = peers()
    print("| reach | method | goals | worst backwards | worst RMS from the turned own rollout |")
    print("|---|---|---|---|---|")
    for dofs in (2, 3):
        t, Y = reach(dofs)
        for method in methods:
            refused = method.fit(t, Y)
            if refused:
                print(f"| {dofs}-D | {method.name} | | refused: {refused} | |")
                continue
            own = method.run()
            y0, g_ref = Y[0], Y[-1]
            e, into, _ = frame(own)
            worst_back, worst_rms, count = 0.0, 0.0, 0
            for g in goals(y0, g_ref, own):
                P = method.run(g)
                S = similarity(g_ref - y0, g - y0)
                if S is None:
                    S = half_turn(g_ref - y0, g - y0, into)
                expected = y0 + (own - y0) @ S.T
                worst_back = max(worst_back, backwards(P, y0, g))
                worst_rms = max(worst_rms, rms(P, expected) / length(expected))
                count += 1
            print(f"| {dofs}-D | {method.name} | {count} | {100 * worst_back:.3g} % | "
                  f"{100 * worst_rms:.3g} % |", flush=True)
    for name in missing:
        print(f"\n{name}: not installed (not measured)")


if __name__ == "__main__":
    main()
