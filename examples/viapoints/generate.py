#!/usr/bin/env python3
"""Writes the via-point demonstrations of the docs' generalization examples (README.md,
docs/generalization.md): the demonstrations of experiments/generalization.py (paper Section V-A)
on a 3 x 3 grid of via points, seed 7, and queries.csv (primitive,via_x,via_y) for
`aldmp library` once they are fitted into one folder.

    .venv/bin/python examples/viapoints/generate.py examples/viapoints
"""
import os
import sys

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "experiments"))
import generalization  # noqa: E402


def main():
    out = sys.argv[1] if len(sys.argv) > 1 else os.path.dirname(os.path.abspath(__file__))
    rng = np.random.default_rng(7)
    rows = []
    for vx in np.linspace(0.60, 0.80, 3):
        for vy in np.linspace(0.35, 0.65, 3):
            t, y = generalization.demonstration(np.array([vx, vy, generalization.VIA_Z]), rng)
            stem = f"demo_{len(rows):02d}"
            generalization.write_csv(os.path.join(out, stem + ".csv"), t, y)
            rows.append(f"{stem}.yaml,{vx:.10g},{vy:.10g}")
    with open(os.path.join(out, "queries.csv"), "w") as f:
        f.write("primitive,via_x,via_y\n" + "\n".join(rows) + "\n")


if __name__ == "__main__":
    main()
