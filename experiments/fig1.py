#!/usr/bin/env python3
"""Paper Fig. 1: one 2-DOF joint path at two speeds; AL-DMP weights agree, DMP weights do not.

Fits data/fig1_slow.csv and data/fig1_fast.csv (the same path; the fast one's speed is the slow
one's times 2(t+1)exp((t+1)^2-2), T = 0.5345 s; see data/generate.py) with the aldmp package
(aldmp.fit, as `aldmp fit` does) as AL-DMP and as standard DMP, for both forcing-term
scalings, compares their weights (aldmp.features), executes the AL-DMPs (aldmp.rollout), and
writes into OUT/fig1/:
  results.json   the numbers (relative weight differences, path agreement, speeds)
  fig1.png       the paper's three panels
"""
import json
import os
import sys

import numpy as np

import aldmp_exp as ax

KINDS = ("al-dmp", "dmp")
SCALINGS = ("goal-offset", "fixed")
SPEED_FACTOR = r"$2(t+1)\,e^{(t+1)^2-2}$"


def path_distance(points, reference):
    """For each point, the distance to the polyline through the reference points."""
    starts, ends = reference[:-1], reference[1:]
    segments = ends - starts
    squared = np.maximum((segments**2).sum(axis=1), 1e-300)
    distances = np.empty(len(points))
    for first in range(0, len(points), 128):
        block = points[first:first + 128, None, :]
        along = np.clip(((block - starts) * segments).sum(axis=2) / squared, 0.0, 1.0)
        nearest = starts + along[..., None] * segments
        distances[first:first + 128] = np.linalg.norm(block - nearest, axis=2).min(axis=1)
    return distances


def on_path(table, length):
    """The rows of a rollout up to the end of the demonstrated path (s <= L, and no later than
    the switch to Eqs. 39-40: beyond it a time-phase rollout reports s = L while settling)."""
    keep = (table["s"] <= length * (1 + 1e-9)) & (table["t"] <= table["path_end_time"] + 1e-9)
    return {name: column[keep] for name, column in table.items()}


def run_experiment(out_dir, basis=20, figure_scaling="goal-offset", plot=True,
                   slow_csv=None, fast_csv=None):
    slow_csv = slow_csv or os.path.join(ax.DATA, "fig1_slow.csv")
    fast_csv = fast_csv or os.path.join(ax.DATA, "fig1_fast.csv")
    os.makedirs(out_dir, exist_ok=True)
    results = {"basis": basis, "inputs": [slow_csv, fast_csv], "weights": {}}
    primitives = {}
    for kind in KINDS:
        for scaling in SCALINGS:
            slow, fast = ax.fit_batch([slow_csv, fast_csv], kind, basis, scaling)
            primitives[kind, scaling] = (slow, fast)
            _, weights = ax.features([slow, fast])
            per_dof = weights.reshape(2, -1, basis)
            results["weights"][f"{kind} {scaling}"] = {
                "relative_difference": ax.relative_difference(weights[0], weights[1]),
                "relative_difference_per_dof": [
                    ax.relative_difference(per_dof[0, j], per_dof[1, j])
                    for j in range(per_dof.shape[1])],
            }

    # Execution of both AL-DMPs: the same path, at their own speeds.
    slow_primitive, fast_primitive = primitives["al-dmp", figure_scaling]
    length_slow, length_fast = slow_primitive.length, fast_primitive.length
    runs = {
        "slow": on_path(ax.rollout(slow_primitive), length_slow),
        "fast": on_path(ax.rollout(fast_primitive), length_fast),
    }
    demos = {"slow": ax.read_table(slow_csv), "fast": ax.read_table(fast_csv)}
    demo_path = np.column_stack([demos["slow"]["j1"], demos["slow"]["j2"]])
    paths = {name: np.column_stack([r["pos_1"], r["pos_2"]]) for name, r in runs.items()}
    results["length"] = {"slow": length_slow, "fast": length_fast}
    results["path"] = {
        "max_distance_fast_rollout_to_slow_rollout_over_L":
            float(path_distance(paths["fast"], paths["slow"]).max() / length_slow),
        "max_distance_rollouts_to_demonstrated_path_over_L":
            float(max(path_distance(p, demo_path).max() for p in paths.values()) / length_slow),
    }

    # Speed over normalized arc length: demonstrations (numerical) and executed AL-DMPs.
    speeds = {}
    for name in ("slow", "fast"):
        demo = demos[name]
        arc, speed = ax.speed_over_arc_length(demo["t"], np.column_stack([demo["j1"], demo["j2"]]))
        speeds[name] = (arc, speed)
    # The speed ratio fast/slow at the same point of the path, against the factor itself
    # 2(t+1)exp((t+1)^2-2) at the time t the fast demonstration passes there.
    grid = np.linspace(0.05, 0.95, 19)
    ratio = np.interp(grid, *speeds["fast"]) / np.interp(grid, *speeds["slow"])
    executed = {name: np.interp(grid, runs[name]["s"] / results["length"][name], runs[name]["sdot"])
                for name in runs}
    fast_time = np.interp(grid, speeds["fast"][0], demos["fast"]["t"])
    factor = 2 * (fast_time + 1) * np.exp((fast_time + 1) ** 2 - 2)
    results["speed"] = {
        "duration": {name: float(demos[name]["t"][-1]) for name in demos},
        "peak": {name: float(speeds[name][1].max()) for name in speeds},
        "executed_path_end_time": {name: float(runs[name]["t"][-1]) for name in runs},
        "s_over_L": grid.tolist(),
        "speed_factor": factor.tolist(),
        "demonstrated_fast_over_slow": ratio.tolist(),
        "executed_fast_over_slow": (executed["fast"] / executed["slow"]).tolist(),
    }
    if plot:
        draw(demos, runs, speeds, (length_slow, length_fast), f"N = {basis}, {figure_scaling}",
             os.path.join(out_dir, "fig1.png"))
    with open(os.path.join(out_dir, "results.json"), "w") as f:
        json.dump(results, f, indent=2)
    return results


def draw(demos, runs, speeds, lengths, setting, output):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    colors = {"slow": "tab:blue", "fast": "tab:red"}
    label = {"slow": "slower trajectory", "fast": "faster trajectory"}
    figure, axes = plt.subplots(1, 3, figsize=(13.5, 4.2), constrained_layout=True)
    for name in ("fast", "slow"):
        demo = demos[name]
        for joint, style in (("j1", "-"), ("j2", "--")):
            axes[0].plot(demo["t"], demo[joint], style, color=colors[name],
                         label=f"{label[name]} {joint}")
    axes[0].set(xlabel="time [s]", ylabel="joint angle [rad]",
                title="demonstrations at two speeds")
    axes[0].legend(fontsize=8, loc="center right")

    axes[1].plot(demos["slow"]["j1"], demos["slow"]["j2"], color="0.75", linewidth=6,
                 label="demonstrated path")
    for name, style in (("slow", "-"), ("fast", "--")):
        axes[1].plot(runs[name]["pos_1"], runs[name]["pos_2"], style, color=colors[name],
                     linewidth=1.6, label=f"AL-DMP of the {label[name]}")
    axes[1].set(xlabel="joint angle 1 [rad]", ylabel="joint angle 2 [rad]",
                title="path reproduced by the AL-DMP rollouts")
    axes[1].legend(fontsize=8, loc="upper right")

    lengths = dict(zip(("slow", "fast"), lengths))
    for name in ("fast", "slow"):
        arc, speed = speeds[name]
        axes[2].plot(arc, speed, color=colors[name], linewidth=4, alpha=0.3,
                     label=f"{label[name]} (demonstration)")
        axes[2].plot(runs[name]["s"] / lengths[name], runs[name]["sdot"], "--",
                     color=colors[name], linewidth=1.3, label=f"{label[name]} (AL-DMP rollout)")
    axes[2].set(xlabel="normalized arc length s/L", ylabel="speed ds/dt [rad/s]",
                title="speed over normalized arc length", xlim=(0, 1))
    axes[2].legend(fontsize=8, loc="upper left")
    for axis in axes:
        axis.grid(alpha=0.3)
    figure.suptitle(f"Fig. 1 reproduced: the fast motion's speed is the slow one's times "
                    f"{SPEED_FACTOR} (AL-DMP {setting})",
                    fontsize=10)
    figure.savefig(output, dpi=90)
    plt.close(figure)


def summary(results):
    lines = [f"Fig. 1, N = {results['basis']}: relative difference ||w_slow - w_fast|| / ||w_slow||"]
    for key, entry in results["weights"].items():
        per_dof = ", ".join(f"{100 * v:.3f} %" for v in entry["relative_difference_per_dof"])
        lines.append(f"  {key:<18} {100 * entry['relative_difference']:9.3f} %   "
                     f"(per DOF: {per_dof})")
    path = results["path"]
    lines.append("  AL-DMP rollouts: fast path vs slow path, max distance "
                 f"{100 * path['max_distance_fast_rollout_to_slow_rollout_over_L']:.4f} % of L; "
                 "both vs the demonstrated path "
                 f"{100 * path['max_distance_rollouts_to_demonstrated_path_over_L']:.4f} % of L")
    speed = results["speed"]
    factor, executed = np.array(speed["speed_factor"]), np.array(speed["executed_fast_over_slow"])
    lines.append(f"  speed: peak slow {speed['peak']['slow']:.2f}, fast {speed['peak']['fast']:.2f} "
                 f"rad/s; fast/slow at s/L = 0.05..0.95: factor {factor[0]:.3f} .. "
                 f"{factor[-1]:.3f}, executed AL-DMPs {executed[0]:.3f} .. {executed[-1]:.3f} "
                 f"(largest deviation {100 * np.max(np.abs(executed / factor - 1)):.2f} %)")
    lines.append(f"  durations: demonstrations slow {speed['duration']['slow']:.4f} s, fast "
                 f"{speed['duration']['fast']:.4f} s; AL-DMP rollouts reach s = L at "
                 f"{speed['executed_path_end_time']['slow']:.4f} s and "
                 f"{speed['executed_path_end_time']['fast']:.4f} s")
    return "\n".join(lines)


def main():
    parser = ax.argument_parser(__doc__, "fig1")
    parser.add_argument("--figure-scaling", choices=SCALINGS, default="goal-offset",
                        help="forcing-term scaling of the plotted AL-DMPs (default goal-offset, "
                             "the paper's Eq. 3)")
    parser.add_argument("--no-plot", action="store_true", help="skip the PNG")
    args = parser.parse_args()
    if args.basis < 2:
        parser.error(f"--basis must be at least 2, got {args.basis}")
    out_dir = os.path.join(args.out_dir, "fig1")
    results = run_experiment(out_dir, args.basis,
                             args.figure_scaling, not args.no_plot)
    print(summary(results))
    print(f"  written: {out_dir}/results.json" + ("" if args.no_plot else ", fig1.png"))
    return 0


if __name__ == "__main__":
    ax.main_guard(main)
