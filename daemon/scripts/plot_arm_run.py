#!/usr/bin/env python3
"""Draw a recorded aldmpd run beside a Drake driver (an lcm-logger log of `aldmpd --driver iiwa`
against aldmp_sim_arm, scripts/demo.sh) with a rendered frame of the arm.

    PYTHONPATH=<build>/lcmtypes python daemon/scripts/plot_arm_run.py RUN.lcm FRAME.png OUT.png

Left, top: each joint over time, commanded (lcmt_iiwa_command, what aldmpd sent) and measured
(lcmt_iiwa_status, what the physics did). Left, bottom: the tracking error and the external
torque the arm reports, against the phase-stopping factor and its thresholds, with where each
command took effect. Right: the arm as PyBullet rendered it at the end (FRAME.png). Times are
seconds since the start command took effect; shaded: slowed by phase stopping (either cause).
"""
import sys

import lcm
import matplotlib

matplotlib.use("Agg")
import matplotlib.image as mpimg  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from aldmp import lcmt_status  # noqa: E402  (lcm_wrap_types)
from drake import lcmt_iiwa_command, lcmt_iiwa_status  # noqa: E402


def read_run(path):
    """The log's commands, statuses (the arm's and aldmpd's) and acknowledgements, on the
    monotonic clock of the log (its timestamps, microseconds)."""
    commands, arm, status, acks = [], [], [], {}
    for event in lcm.EventLog(path, "r"):
        if event.channel.endswith("IIWA_COMMAND"):
            m = lcmt_iiwa_command.decode(event.data)
            commands.append((event.timestamp, m.joint_position))
        elif event.channel.endswith("IIWA_STATUS"):
            m = lcmt_iiwa_status.decode(event.data)
            arm.append((event.timestamp, m.joint_position_measured,
                        np.abs(m.joint_torque_external).max()))
        elif event.channel.endswith("ALDMP_STATUS"):
            m = lcmt_status.decode(event.data)
            for a in m.acks:  # the acknowledgements since the previous status
                if a.accepted:
                    acks.setdefault((a.sender, a.sequence), (event.timestamp, a.command))
            status.append((event.timestamp, m.tracking_error, m.phase_stop_factor, m.reason))
    return commands, arm, status, sorted(acks.values())


def main(run_path, frame_path, png_path):
    commands, arm, status, acks = read_run(run_path)
    if not commands or not arm or not acks:
        sys.exit("plot_arm_run: no commands, no arm statuses or no accepted command in the log")
    t0 = acks[0][0]  # the start command's acknowledgement
    seconds = lambda stamps: (np.asarray(stamps, dtype=float) - t0) * 1e-6  # noqa: E731
    command_time = seconds([t for t, _ in commands])
    commanded = np.array([q for _, q in commands])
    arm_time = seconds([t for t, _, _ in arm])
    measured = np.array([q for _, q, _ in arm])
    torque = np.array([tau for _, _, tau in arm])
    status_time = seconds([t for t, _, _, _ in status])
    error = np.array([e for _, e, _, _ in status])
    factor = np.array([f for _, _, f, _ in status])
    held = [t for t, (_, _, _, r) in zip(status_time, status) if "phase stopping" in r]

    fig = plt.figure(figsize=(15, 8.5))
    grid = fig.add_gridspec(2, 2, width_ratios=[1.6, 1.0], height_ratios=[1.5, 1.0])
    ax = fig.add_subplot(grid[0, 0])
    for j in range(commanded.shape[1]):
        ax.plot(command_time, commanded[:, j], color=f"C{j}", lw=1.8,
                label=f"joint {j + 1} commanded")
        ax.plot(arm_time, measured[:, j], "--", color="k", lw=0.8,
                label="measured (physics)" if j == 0 else None)

    def mark(axis, labels=False):
        for k, (t, text) in enumerate(acks):
            axis.axvline((t - t0) * 1e-6, color="0.5", lw=0.8, ls=":")
            if labels:
                axis.annotate(text, ((t - t0) * 1e-6, 1.0), xycoords=("data", "axes fraction"),
                              xytext=(2, 4 + 11 * (k % 3)), textcoords="offset points",
                              fontsize=7, color="0.3")
        for t in held:  # one status period each
            axis.axvspan(t, t + 0.02, color="C1", alpha=0.15, lw=0)

    mark(ax, labels=True)
    ax.set_xlim(-0.5, max(command_time[-1], 1.0))
    ax.set_ylabel("joint position [rad]")
    ax.set_title("aldmpd --driver iiwa: commanded and measured joints "
                 "(shaded: slowed by phase stopping)", pad=40)
    ax.legend(fontsize=7, ncol=2, loc="best")

    ax = fig.add_subplot(grid[1, 0], sharex=ax)
    ax.plot(status_time, error, color="C0", lw=1.4, label="tracking error [rad] (aldmpd)")
    ax.set_ylabel("tracking error [rad]")
    ax.set_xlabel("time since the start command [s]")
    right = ax.twinx()
    right.plot(arm_time, torque, color="C3", lw=1.0, label="max |external torque| [N m] (arm)")
    right.set_ylabel("external torque [N m]")
    third = ax.twinx()
    third.spines["right"].set_position(("axes", 1.1))
    third.step(status_time, factor, where="post", color="C1", lw=1.4,
               label="phase-stopping factor")
    third.set_ylim(-0.05, 1.05)
    third.set_ylabel("phase-stopping factor")
    mark(ax)
    lines = ax.get_lines()[:1] + right.get_lines()[:1] + third.get_lines()[:1]
    ax.legend(lines, [line.get_label() for line in lines], fontsize=7, loc="upper right")

    ax = fig.add_subplot(grid[:, 1])
    ax.imshow(mpimg.imread(frame_path))
    ax.set_axis_off()
    ax.set_title("aldmp_sim_arm (PyBullet's iiwa) at the end")
    fig.tight_layout()
    fig.savefig(png_path, dpi=110)
    final = error[-1] if len(error) else float("nan")
    print(f"plot_arm_run: {len(commands)} commands, {len(arm)} arm statuses; tracking error at "
          f"the end {final:.4f} rad, peak external torque {torque.max():.1f} N m; {png_path}")


if __name__ == "__main__":
    if len(sys.argv) != 4:
        sys.exit(__doc__)
    main(*sys.argv[1:])
