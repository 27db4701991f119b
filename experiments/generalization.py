#!/usr/bin/env python3
"""Statistical generalization over via-point demonstrations (paper Section V-A, Figs. 3-4).

Simulated demonstrations: from a common start to a via point and back near the start, in 3-D,
sampled at 100 Hz like the paper's. The via point is the task parameter (query, its x and y).
Each demonstration has its own timing with a discontinuous change of speed at the via point
(Fig. 4): the way out accelerates to 1/T1, the way back starts at 1/T2 and decelerates, with
T1 and T2 drawn per demonstration.

Pipeline, all through the aldmp package (the library of the `aldmp` tool, with the same
results): the demonstrations as CSV, fitted (aldmp.fit, as `aldmp fit` does; AL-DMP and DMP),
a library of them at their via points (the queries as `aldmp library` reads them from a CSV,
10 significant digits), aldmp.Generalizer at held-out via points (for the AL-DMP with the
speed profile of one demonstration, the paper's choice, and generalized, as `aldmp generalize`),
aldmp.rollout at 1 kHz. Reported: the mean distance of each generated path to the held-out
ground-truth path, and its closest approach to the via point.

    experiments/generalization.py --out out/experiments/generalization
"""
import argparse
import json
import os
import sys
import time

import numpy as np

import aldmp

START = np.array([0.45, 0.10, 0.55])
VIA_Z = 0.75
LOOP = np.array([0.0, 0.0, 0.06])  # the way back passes above the way out
RATE = 100.0


def path(u, via, end):
    """The spatial course: through `via` at u = 1/2, from START to `end`, with a loop."""
    u = np.asarray(u)[:, None]
    mid = 0.5 * (START + end)
    return START * (1 - u) + end * u + (via - mid) * np.sin(np.pi * u) ** 2 + LOOP * np.sin(2 * np.pi * u)


def timing(t, first, second):
    """u(t): accelerating to the via point (u = t^2 / (2 T1^2)), then decelerating from another
    speed back (u = 1/2 + (1 - (1 - tau)^2) / 2): speed 1/T1 before and 1/T2 after the via."""
    t = np.asarray(t)
    out = np.where(t <= first, 0.5 * (t / first) ** 2, 0.0)
    tau = np.clip((t - first) / second, 0.0, 1.0)
    return np.where(t <= first, out, 0.5 + 0.5 * (1 - (1 - tau) ** 2))


def demonstration(via, rng):
    end = START + rng.uniform(-0.01, 0.01, 3)  # "similar but not exactly the same" as the start
    first = rng.uniform(0.8, 1.4)
    second = rng.uniform(0.6, 1.8)
    t = np.arange(0.0, first + second + 0.5 / RATE, 1.0 / RATE)
    return t, path(timing(t, first, second), via, end)


def ground_truth(via, samples=2001):
    return path(np.linspace(0, 1, samples), via, START)


def write_csv(name, t, y):
    with open(name, "w") as f:
        f.write("t,x,y,z\n")
        for k in range(len(t)):
            f.write(",".join(f"{v:.10g}" for v in [t[k], *y[k]]) + "\n")


def distance_to_polyline(points, line):
    """For each point, the distance to the nearest vertex of `line` (dense: 2001 vertices on the
    truth, ~1 kHz samples on a rollout, so vertices stand for the polyline to < 0.1 mm)."""
    d = np.linalg.norm(points[:, None, :] - line[None, :, :], axis=2)
    return d.min(axis=1)


def experiment(out, grid, held_out, seed=7):
    os.makedirs(out, exist_ok=True)
    rng = np.random.default_rng(seed)
    demos = []
    for vx in grid[0]:
        for vy in grid[1]:
            via = np.array([vx, vy, VIA_Z])
            t, y = demonstration(via, rng)
            name = os.path.join(out, f"demo_{len(demos):02d}.csv")
            write_csv(name, t, y)
            demos.append((name, via))
    libraries = {}
    for kind in ("al-dmp", "dmp"):
        entries = []
        for name, via in demos:
            demo = aldmp.read_csv(name)
            primitive = aldmp.fit(demo.time, demo.positions, kind=kind, basis=30,
                                  name=os.path.splitext(os.path.basename(name))[0])
            query = [float(f"{via[0]:.10g}"), float(f"{via[1]:.10g}")]  # as a library CSV holds it
            entries.append(aldmp.LibraryEntry(primitive, query, name))
        libraries[kind] = entries
    variants = {"AL-DMP (speed of demo 0)": ("al-dmp", {"speed_from": 0}),
                "AL-DMP (speed generalized)": ("al-dmp", {}),
                "DMP": ("dmp", {})}
    results = {}
    for label, (kind, options) in variants.items():
        generalizer = aldmp.Generalizer(libraries[kind], **options)
        rows = []
        for qx, qy in held_out:
            via = np.array([qx, qy, VIA_Z])
            executed = aldmp.rollout(generalizer.generalize([qx, qy])).position
            truth = ground_truth(via)
            # Symmetric: a path that falls short of part of the truth is as wrong as one that
            # strays from it.
            to_truth = distance_to_polyline(executed, truth)
            from_truth = distance_to_polyline(truth, executed)
            rows.append({"query": [qx, qy],
                         "mean_distance_to_truth": float(0.5 * (to_truth.mean() + from_truth.mean())),
                         "max_distance_to_truth": float(max(to_truth.max(), from_truth.max())),
                         "distance_to_via": float(np.linalg.norm(executed - via, axis=1).min()),
                         "path": executed[:: max(1, len(executed) // 400)].tolist()})
        results[label] = rows
    return demos, results


def summarize(results):
    table = {}
    for label, rows in results.items():
        table[label] = {
            "mean_distance_to_truth_mm": 1e3 * float(np.mean([r["mean_distance_to_truth"] for r in rows])),
            "max_distance_to_truth_mm": 1e3 * float(np.max([r["max_distance_to_truth"] for r in rows])),
            "mean_distance_to_via_mm": 1e3 * float(np.mean([r["distance_to_via"] for r in rows])),
        }
    return table


def plot(demos, results, held_out, out):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    shown = list(range(min(3, len(held_out))))
    fig = plt.figure(figsize=(15, 5))
    for panel, i in enumerate(shown):
        ax = fig.add_subplot(1, len(shown), panel + 1, projection="3d")
        via = np.array([*held_out[i], VIA_Z])
        for name, _ in demos:
            y = np.loadtxt(name, delimiter=",", skiprows=1)[:, 1:]
            ax.plot(y[:, 0], y[:, 1], y[:, 2], color="0.75", lw=0.7)
        truth = ground_truth(via)
        ax.plot(truth[:, 0], truth[:, 1], truth[:, 2], "k--", lw=1.2, label="held-out ground truth")
        for label, color in (("DMP", "tab:blue"), ("AL-DMP (speed of demo 0)", "tab:red")):
            p = np.array(results[label][i]["path"])
            ax.plot(p[:, 0], p[:, 1], p[:, 2], color=color, lw=1.8, label=label)
        ax.scatter(*via, marker="*", s=120, color="k")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.set_zlabel("z [m]")
        ax.set_title(f"via point ({via[0]:.3f}, {via[1]:.3f}) m")
        if panel == 0:
            ax.legend(loc="upper left", fontsize=8)
    fig.suptitle("Generalization to held-out via points (training demonstrations in grey)")
    fig.tight_layout(rect=(0, 0, 1, 0.93))
    fig.savefig(os.path.join(out, "generalization.png"), dpi=110)


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    # Accepted and unused: the experiment runs the aldmp package, no binary (older command
    # lines pass one).
    parser.add_argument("--aldmp", help=argparse.SUPPRESS)
    parser.add_argument("--out", default="out/experiments/generalization")
    parser.add_argument("--grid", type=int, default=4, help="via points per axis in the library")
    parser.add_argument("--seed", type=int, default=7)
    parser.add_argument("--no-plot", action="store_true")
    parser.add_argument("--check", action="store_true",
                        help="exit 1 unless the AL-DMP is clearly closer than the DMP (tests)")
    args = parser.parse_args()
    xs = np.linspace(0.60, 0.80, args.grid)
    ys = np.linspace(0.35, 0.65, args.grid)
    # Held out: the centres of the library's cells (none of them is a demonstration).
    cx = 0.5 * (xs[:-1] + xs[1:])
    cy = 0.5 * (ys[:-1] + ys[1:])
    held_out = [(x, y) for x in cx for y in cy]
    begin = time.time()
    try:
        demos, results = experiment(args.out, (xs, ys), held_out, args.seed)
    except aldmp.Error as error:
        sys.exit(f"generalization.py: {error}")
    table = summarize(results)
    table["_meta"] = {"demonstrations": len(demos), "held_out": len(held_out), "seconds": time.time() - begin}
    with open(os.path.join(args.out, "results.json"), "w") as f:
        json.dump(table, f, indent=2)
    for label, row in table.items():
        if not label.startswith("_"):
            print(f"{label:28s} mean path distance {row['mean_distance_to_truth_mm']:6.2f} mm, "
                  f"max (Hausdorff) {row['max_distance_to_truth_mm']:6.2f} mm, closest to via {row['mean_distance_to_via_mm']:6.2f} mm")
    print(f"{len(demos)} demonstrations, {len(held_out)} held-out via points, {table['_meta']['seconds']:.1f} s")
    if not args.no_plot:
        plot(demos, results, held_out, args.out)
    if args.check:
        al = table["AL-DMP (speed of demo 0)"]
        dmp = table["DMP"]
        ok = (al["mean_distance_to_truth_mm"] <= 0.5 * dmp["mean_distance_to_truth_mm"]
              and al["mean_distance_to_via_mm"] < dmp["mean_distance_to_via_mm"])
        if not ok:
            print("CHECK FAILED: the AL-DMP is not clearly closer than the DMP")
            return 1
        print("check passed: AL-DMP path error <= 0.5 x DMP's, and closer to the via points")
    return 0


if __name__ == "__main__":
    sys.exit(main())
