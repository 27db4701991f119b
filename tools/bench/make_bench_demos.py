#!/usr/bin/env python3
"""Generates the inputs of the `aldmp fit` benchmarks (docs/cli.md); not committed data.

  OUT/reach/reach_CCC_NNN.csv  805 two-DOF reaching demonstrations of 101 samples, as in the
                               paper's Section V-B.1: 5 classes of 161, the class is the
                               reaching distance in x, the y distance is uniform within a class;
                               Cartesian fifth-order (minimum-jerk) polynomials converted to the
                               joint space of a planar two-link arm (link lengths 0.3 m, 0.25 m).
  OUT/arm7_10s.csv             one 7-DOF demonstration, 10 s at 1 kHz (10001 samples).

Deterministic (fixed seed). Usage: make_bench_demos.py OUT
"""
import os
import sys

import numpy as np

LINKS = (0.30, 0.25)


def minimum_jerk(u):
    return 10 * u**3 - 15 * u**4 + 6 * u**5


def inverse_kinematics(x, y):
    l1, l2 = LINKS
    cos_q2 = (x**2 + y**2 - l1**2 - l2**2) / (2 * l1 * l2)
    q2 = np.arccos(np.clip(cos_q2, -1.0, 1.0))
    q1 = np.arctan2(y, x) - np.arctan2(l2 * np.sin(q2), l1 + l2 * np.cos(q2))
    return np.stack([q1, q2], axis=1)


def write(path, t, y, columns):
    with open(path, "w", encoding="utf-8") as handle:
        handle.write(",".join(["t"] + columns) + "\n")
        for k in range(len(t)):
            handle.write(",".join(f"{v:.10g}" for v in [t[k], *y[k]]) + "\n")


def main():
    if len(sys.argv) != 2:
        print(__doc__, file=sys.stderr)
        return 2
    out = sys.argv[1]
    reach = os.path.join(out, "reach")
    os.makedirs(reach, exist_ok=True)
    rng = np.random.default_rng(20160901)
    start = np.array([0.15, 0.20])
    t = np.linspace(0.0, 1.0, 101)
    u = minimum_jerk(t)
    for c, distance in enumerate([0.05, 0.10, 0.15, 0.20, 0.25]):
        for n in range(161):
            goal = start + np.array([distance, rng.uniform(-0.1, 0.1)])
            cartesian = start + np.outer(u, goal - start)
            joints = inverse_kinematics(cartesian[:, 0], cartesian[:, 1])
            write(os.path.join(reach, f"reach_{c}_{n:03d}.csv"), t, joints, ["q1", "q2"])

    t = np.arange(0, 10001) / 1000.0
    u = minimum_jerk(t / 10.0)
    a = np.array([0.0, -0.6, 0.2, -1.8, 0.1, 1.4, 0.7])
    b = np.array([0.9, 0.5, -0.4, 0.8, -0.6, -0.3, 1.1])
    c = np.array([0.3, -0.2, 0.25, 0.15, 0.35, -0.1, 0.2])
    y = (a + np.outer(u, b) + np.outer(np.sin(2 * np.pi * u), c)
         + np.outer(np.sin(5 * np.pi * u), c[::-1] * 0.3))
    write(os.path.join(out, "arm7_10s.csv"), t, y, [f"joint{j + 1}" for j in range(7)])
    return 0


if __name__ == "__main__":
    sys.exit(main())
