#!/usr/bin/env python3
"""Draw a demonstration against the rollout of its primitive (run by `aldmp plot`).

Inputs are two CSV files written by `aldmp plot` with columns t, s_over_L, speed, pos_1..pos_d
(time [s], arc length over the demonstrated path length L, speed |ydot| in the primitive's
metric, positions). Three panels, as the paper's Fig. 1: each degree of freedom over time, the
path in the plane of the first two degrees of freedom, the speed over s/L. The figure is
written atomically (temporary file in the same folder, then renamed).

With --pose the inputs are pose CSVs (columns t, x, y, z, qw, qx, qy, qz, and more for the
rollout): three panels, the 3-D path, the position over time and the orientation over time
(quaternion components and the angle to the goal).
"""
import argparse
import os
import sys
import tempfile

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def read_curves(path):
    with open(path, encoding="utf-8") as handle:
        header = handle.readline().strip().split(",")
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    columns = {name: data[:, i] for i, name in enumerate(header)}
    positions = data[:, [i for i, name in enumerate(header) if name.startswith("pos_")]]
    return columns["t"], columns["s_over_L"], columns["speed"], positions


def draw(args):
    t_demo, s_demo, v_demo, y_demo = read_curves(args.demonstration)
    t_run, s_run, v_run, y_run = read_curves(args.rollout)
    dofs = y_demo.shape[1]
    names = [n for n in args.names.split(",") if n] if args.names else []
    if len(names) != dofs:
        names = [f"y{j + 1}" for j in range(dofs)]
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]

    figure, (ax_time, ax_path, ax_speed) = plt.subplots(1, 3, figsize=(15, 4.8))
    demo_style = dict(linewidth=4.0, alpha=0.3, solid_capstyle="round")
    run_style = dict(linewidth=1.3)
    for j in range(dofs):
        color = colors[j % len(colors)]
        ax_time.plot(t_demo, y_demo[:, j], color=color, **demo_style)
        ax_time.plot(t_run, y_run[:, j], color=color, label=names[j], **run_style)
    ax_time.set_xlabel("time t [s]")
    ax_time.set_ylabel("position y [units of the demonstration]")
    ax_time.set_title("degrees of freedom over time")
    ax_time.legend(loc="best", fontsize="small", ncol=1 if dofs <= 4 else 2)

    path_color = "0.2"  # the style legend's colour: the demonstration wide and faded, the rollout thin
    if dofs >= 2:
        ax_path.plot(y_demo[:, 0], y_demo[:, 1], color=path_color, **demo_style)
        ax_path.plot(y_run[:, 0], y_run[:, 1], color=path_color, **run_style)
        ax_path.plot(*y_demo[0, :2], "o", color="tab:green", label="start")
        ax_path.plot(*y_demo[-1, :2], "s", color="tab:red", label="goal")
        ax_path.set_xlabel(names[0])
        ax_path.set_ylabel(names[1])
        ax_path.set_aspect("equal", adjustable="datalim")
        title = f"path in ({names[0]}, {names[1]})"
        ax_path.set_title(title if dofs == 2 else title + f", first 2 of {dofs} dofs")
        ax_path.legend(loc="best", fontsize="small")
    else:
        ax_path.plot(s_demo, y_demo[:, 0], color=path_color, **demo_style)
        ax_path.plot(s_run, y_run[:, 0], color=path_color, **run_style)
        ax_path.set_xlabel("normalized arc length s / L")
        ax_path.set_ylabel(names[0])
        ax_path.set_title("path (one degree of freedom)")

    ax_speed.plot(s_demo, v_demo, color="0.2", **demo_style)
    ax_speed.plot(s_run, v_run, color="0.2", **run_style)
    ax_speed.set_xlabel("normalized arc length s / L")
    ax_speed.set_ylabel("speed ds/dt [units/s]")
    ax_speed.set_title("speed along the path")
    ax_speed.set_xlim(0.0, max(1.0, float(np.max(s_run))) * 1.02)
    ax_speed.set_ylim(bottom=0.0)

    for axis in (ax_time, ax_path, ax_speed):
        axis.grid(True, alpha=0.3)
    styles = [plt.Line2D([], [], color="0.2", **demo_style), plt.Line2D([], [], color="0.2", **run_style)]
    figure.legend(styles, ["demonstration", "rollout (aldmp Stepper)"], loc="upper right",
                  ncol=2, fontsize="small", frameon=False)
    figure.suptitle(args.title or "demonstration and rollout", x=0.02, ha="left")
    figure.tight_layout(rect=(0, 0, 1, 0.96))
    save_atomically(figure, args.output)


def read_poses(path):
    with open(path, encoding="utf-8") as handle:
        header = handle.readline().strip().split(",")
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    column = {name: data[:, i] for i, name in enumerate(header)}
    position = np.column_stack([column["x"], column["y"], column["z"]])
    quaternion = np.column_stack([column["qw"], column["qx"], column["qy"], column["qz"]])
    # One hemisphere for the drawing: the sign continuous from the first sample on.
    for k in range(1, len(quaternion)):
        if np.dot(quaternion[k], quaternion[k - 1]) < 0:
            quaternion[k] = -quaternion[k]
    return column["t"], position, quaternion


def angle_to(quaternion, goal):
    return np.degrees(2.0 * np.arccos(np.clip(np.abs(quaternion @ goal), 0.0, 1.0)))


def draw_pose(args):
    t_demo, p_demo, q_demo = read_poses(args.demonstration)
    t_run, p_run, q_run = read_poses(args.rollout)
    if np.dot(q_run[0], q_demo[0]) < 0:
        q_run = -q_run
    figure = plt.figure(figsize=(16, 5))
    ax_path = figure.add_subplot(1, 3, 1, projection="3d")
    ax_position = figure.add_subplot(1, 3, 2)
    ax_orientation = figure.add_subplot(1, 3, 3)
    demo_style = dict(linewidth=4.0, alpha=0.3, solid_capstyle="round")
    run_style = dict(linewidth=1.3)
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]

    ax_path.plot(p_demo[:, 0], p_demo[:, 1], p_demo[:, 2], color="0.2", **demo_style)
    ax_path.plot(p_run[:, 0], p_run[:, 1], p_run[:, 2], color="0.2", **run_style)
    ax_path.scatter(*p_demo[0], color="tab:green", label="start")
    ax_path.scatter(*p_demo[-1], color="tab:red", marker="s", label="goal")
    ax_path.set_xlabel("x")
    ax_path.set_ylabel("y")
    ax_path.set_zlabel("z")
    ax_path.set_title("3-D path")
    ax_path.legend(loc="best", fontsize="small")

    for j, name in enumerate("xyz"):
        ax_position.plot(t_demo, p_demo[:, j], color=colors[j], **demo_style)
        ax_position.plot(t_run, p_run[:, j], color=colors[j], label=name, **run_style)
    ax_position.set_xlabel("time t [s]")
    ax_position.set_ylabel("position [units of the demonstration]")
    ax_position.set_title("position over time")
    ax_position.legend(loc="best", fontsize="small")

    for j, name in enumerate(["qw", "qx", "qy", "qz"]):
        ax_orientation.plot(t_demo, q_demo[:, j], color=colors[j], **demo_style)
        ax_orientation.plot(t_run, q_run[:, j], color=colors[j], label=name, **run_style)
    ax_orientation.set_xlabel("time t [s]")
    ax_orientation.set_ylabel("unit quaternion components")
    ax_orientation.set_title("orientation over time")
    angle_axis = ax_orientation.twinx()
    angle_axis.plot(t_demo, angle_to(q_demo, q_demo[-1]), color="0.5", **demo_style)
    angle_axis.plot(t_run, angle_to(q_run, q_demo[-1]), color="0.5", linestyle="--", label="angle to goal",
                    **run_style)
    angle_axis.set_ylabel("angle to the goal [deg] (dashed)")
    ax_orientation.legend(loc="upper left", fontsize="small")

    for axis in (ax_position, ax_orientation):
        axis.grid(True, alpha=0.3)
    styles = [plt.Line2D([], [], color="0.2", **demo_style), plt.Line2D([], [], color="0.2", **run_style)]
    figure.legend(styles, ["demonstration", "rollout (aldmp PoseStepper)"], loc="upper right",
                  ncol=2, fontsize="small", frameon=False)
    figure.suptitle(args.title or "pose demonstration and rollout", x=0.02, ha="left")
    figure.tight_layout(rect=(0, 0, 1, 0.95))
    save_atomically(figure, args.output)


def save_atomically(figure, output):
    folder = os.path.dirname(os.path.abspath(output))
    extension = os.path.splitext(output)[1].lstrip(".").lower() or "png"
    handle, temporary = tempfile.mkstemp(prefix="." + os.path.basename(output) + ".",
                                         suffix=".tmp", dir=folder)
    try:
        with os.fdopen(handle, "wb") as stream:
            figure.savefig(stream, format=extension, dpi=110)
        os.chmod(temporary, 0o644)
        os.replace(temporary, output)
    except BaseException:
        os.unlink(temporary)
        raise


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--demonstration", required=True)
    parser.add_argument("--rollout", required=True)
    parser.add_argument("--output", required=True)
    parser.add_argument("--names", default="")
    parser.add_argument("--title", default="")
    parser.add_argument("--pose", action="store_true")
    args = parser.parse_args()
    try:
        draw_pose(args) if args.pose else draw(args)
    except (OSError, ValueError) as error:
        print(f"aldmp_plot.py: {error}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
