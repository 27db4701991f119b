#!/usr/bin/env python3
"""Writes handwriting-like strokes that are NOT the bundled ones (other shapes, random durations
and timings) with white noise of 0.1 % and 0.5 % of L, to check that the automatic smoothing
generalizes beyond the data it was measured on (docs/design.md, "Noise"):

  .venv/bin/python scripts/noise_variants.py SEED DIR
  build/release/examples/aldmp_noise_report DIR
"""
import os
import sys

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "data"))
from generate import minimum_jerk  # noqa: E402

SHAPES = {
    "c": lambda u: np.stack([-40 * np.cos(0.9 * np.pi * u), 25 * np.sin(0.9 * np.pi * u)], 1),
    "w": lambda u: np.stack([-40 + 40 * u, 10 * np.abs(np.sin(2 * np.pi * u)) ** 1.5 * np.sign(np.sin(2 * np.pi * u)) + 5 * u], 1),
    "g": lambda u: np.stack([(20 - 15 * u) * np.cos(2.5 * np.pi * u) - 20, (20 - 15 * u) * np.sin(2.5 * np.pi * u)], 1),
    "z": lambda u: np.stack([-40 + 40 * u + 6 * np.sin(6 * np.pi * u), 30 * (1 - u) ** 2 - 3 * np.sin(6 * np.pi * u)], 1),
    "l": lambda u: np.stack([-30 + 30 * u ** 2, 20 * np.sin(1.5 * np.pi * u) * (1 - u)], 1),
    "e": lambda u: np.stack([-30 + 35 * u - 12 * np.sin(2 * np.pi * u), 15 * np.sin(2 * np.pi * u) * np.exp(-u)], 1),
}


def write(path, t, y):
    with open(path, "w") as f:
        f.write("t,x,y\n")
        for k in range(len(t)):
            f.write(f"{t[k]:.10g},{y[k, 0]:.10g},{y[k, 1]:.10g}\n")


def main():
    if len(sys.argv) != 3:
        sys.exit("usage: noise_variants.py SEED DIR")
    rng = np.random.default_rng(int(sys.argv[1]))
    folder = sys.argv[2]
    os.makedirs(folder, exist_ok=True)
    for name, path in SHAPES.items():
        duration = rng.uniform(1.5, 5.0)
        t = np.linspace(0.0, duration, 1000)
        tau = t / duration
        u = minimum_jerk(tau ** rng.uniform(0.6, 1.0)) + rng.uniform(0, 0.015) * np.sin(
            rng.integers(2, 6) * np.pi * tau) * np.sin(np.pi * tau) ** 2
        assert np.all(np.diff(u) > 0), "timing must be monotone"
        y = path(u)
        dense = path(np.linspace(0.0, 1.0, 200001))
        length = np.sum(np.linalg.norm(np.diff(dense, axis=0), axis=1))
        write(os.path.join(folder, f"{name}_clean.csv"), t, y)
        write(os.path.join(folder, f"{name}_noise05.csv"), t, y + rng.normal(0, 0.005 * length, y.shape))
        write(os.path.join(folder, f"{name}_noise01.csv"), t, y + rng.normal(0, 0.001 * length, y.shape))


if __name__ == "__main__":
    main()
