#!/usr/bin/env python3
"""Draw a recorded aldmpd run (an lcm-logger log) against the demonstration it was fitted to.

    PYTHONPATH=<build>/lcmtypes python daemon/scripts/plot_run.py RUN.lcm DEMO.csv OUT.png

Top left: the path in the plane of the first two degrees of freedom (demonstration, executed
setpoints, the measured robot when the log has its lcmt_robot_state, where each command took
effect). Top right: positions over time, commanded and measured. Bottom left: speed |ydot|
with the speed scale k and what phase stopping left of it; bottom right: the tracking error
and the phase x. Times are seconds since the start command took effect.
"""
import sys

import lcm
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from aldmp import lcmt_robot_state, lcmt_setpoint, lcmt_status  # noqa: E402  (lcm_wrap_types)


def read_run(path):
    run = {"tick": [], "utime": [], "position": [], "velocity": [], "speed_scale": [], "phase": []}
    robot = {"utime": [], "position": []}
    status = {"utime": [], "factor": [], "error": [], "reason": []}
    acks = {}
    for event in lcm.EventLog(path, "r"):
        if event.channel.endswith("ALDMP_SETPOINT"):
            m = lcmt_setpoint.decode(event.data)
            for key, value in (("tick", m.tick), ("utime", m.utime), ("position", m.position),
                               ("velocity", m.velocity), ("speed_scale", m.speed_scale),
                               ("phase", m.phase)):
                run[key].append(value)
        elif event.channel.endswith("ALDMP_ROBOT_STATE"):
            m = lcmt_robot_state.decode(event.data)
            robot["utime"].append(m.utime)
            robot["position"].append(m.position)
        elif event.channel.endswith("ALDMP_STATUS"):
            m = lcmt_status.decode(event.data)
            for a in m.acks:  # the acknowledgements since the previous status
                acks[(a.sender, a.sequence)] = (a.accepted, a.tick, a.command, a.reason)
            status["utime"].append(m.utime)
            status["factor"].append(m.phase_stop_factor)
            status["error"].append(m.tracking_error)
            status["reason"].append(m.reason)
    order = np.argsort(run["tick"])
    run = {k: np.asarray(v)[order] for k, v in run.items()}
    robot = {k: np.asarray(v) for k, v in robot.items()}
    return run, robot, status, acks


def read_demo(path):
    with open(path) as f:
        lines = [line for line in f if line.strip() and not line.startswith("#")]
    header = lines[0].strip().split(",")
    data = np.loadtxt(lines[1:], delimiter=",", ndmin=2)
    return header[1:], data[:, 0], data[:, 1:]


def main(run_path, demo_path, png_path):
    run, robot, status, acks = read_run(run_path)
    names, demo_time, demo = read_demo(demo_path)
    commands = sorted((tick, text) for accepted, tick, text, _ in acks.values() if accepted)
    rejected = sorted((text, reason) for accepted, _, text, reason in acks.values() if not accepted)
    if not commands or len(run["tick"]) == 0:
        sys.exit("plot_run: no setpoints or no accepted command in the log")
    ticks, position = run["tick"], run["position"]
    t0 = commands[0][0]  # the start command's tick
    t0_utime = run["utime"][min(np.searchsorted(ticks, t0), len(ticks) - 1)]
    time = (ticks - t0) * 1e-3
    robot_time = (robot["utime"] - t0_utime) * 1e-6 if len(robot["utime"]) else np.array([])
    status_time = (np.asarray(status["utime"]) - t0_utime) * 1e-6
    # Stretches in which phase stopping slowed the motion (from the statuses' reason).
    held = []
    for k, (t, r) in enumerate(zip(status_time, status["reason"])):
        if "phase stopping" in r:
            end = status_time[k + 1] if k + 1 < len(status_time) else t
            if held and abs(held[-1][1] - t) < 1e-9:
                held[-1] = (held[-1][0], end)
            else:
                held.append((t, end))
    command_times = [((tick - t0) * 1e-3, text) for tick, text in commands]

    def mark_commands(ax, labels=False):
        for k, (t, text) in enumerate(command_times):
            ax.axvline(t, color="0.5", lw=0.8, ls=":")
            if labels:  # staggered, above the plot, so that they never cover the curves
                ax.annotate(text, (t, 1.0), xycoords=("data", "axes fraction"), xytext=(2, 4 + 11 * (k % 3)),
                            textcoords="offset points", fontsize=7, color="0.3")
        for begin, end in held:
            ax.axvspan(begin, end, color="C1", alpha=0.15, lw=0)

    fig, axes = plt.subplots(2, 2, figsize=(13, 9.5))
    ax = axes[0, 0]
    ax.plot(demo[:, 0], demo[:, 1], color="0.6", lw=5, alpha=0.6, label="demonstration")
    moving = time >= 0
    ax.plot(position[:, 0], position[:, 1], color="C0", lw=1.6, label="aldmpd setpoints")
    if len(robot_time):
        ax.plot(robot["position"][:, 0], robot["position"][:, 1], color="C1", lw=1.0, ls="--",
                label="measured robot (aldmp_sim_robot)")
        ax.plot(robot["position"][0, 0], robot["position"][0, 1], "s", color="C1", ms=7,
                label="where the robot stood")
    for tick, text in commands:
        k = min(np.searchsorted(ticks, tick), len(ticks) - 1)
        ax.plot(position[k, 0], position[k, 1], "o", ms=7, label=f"{text} (t = {(tick - t0) * 1e-3:.2f} s)")
    ax.plot(demo[-1, 0], demo[-1, 1], "kx", ms=10, mew=2, label="demonstrated goal")
    goal_changed = any(text.startswith("goal") for _, text in commands)
    ax.plot(position[-1, 0], position[-1, 1], "r+", ms=14, mew=2,
            label="final setpoint = the new goal" if goal_changed else "final setpoint")
    ax.set_xlabel(names[0])
    ax.set_ylabel(names[1])
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_title("path: demonstration, setpoints and the measured robot")
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0)
    del moving

    ax = axes[0, 1]
    for j, name in enumerate(names):
        ax.plot(demo_time, demo[:, j], ":", color=f"C{j}", lw=1.0, label=f"{name} demonstrated")
        ax.plot(time, position[:, j], color=f"C{j}", lw=1.6, label=f"{name} setpoint")
        if len(robot_time):
            ax.plot(robot_time, robot["position"][:, j], "--", color=f"C{j + 4}", lw=1.0,
                    label=f"{name} measured")
    mark_commands(ax, labels=True)
    ax.set_xlabel("time since the start command [s]")
    ax.set_ylabel("position")
    ax.set_title("positions over time (shaded: slowed by phase stopping)", pad=40)
    ax.legend(fontsize=7, loc="lower left")

    ax = axes[1, 0]
    demo_speed = np.linalg.norm(np.gradient(demo, demo_time, axis=0), axis=1)
    ax.plot(demo_time, demo_speed, "--", color="0.4", lw=1.2, label="demonstrated |ydot|")
    ax.plot(time, np.linalg.norm(run["velocity"], axis=1), color="C0", lw=1.6, label="setpoint |ydot|")
    ax2 = ax.twinx()
    ax2.plot(time, run["speed_scale"], color="C3", lw=1.0, label="speed scale k as executed")
    if len(status_time):
        ax2.step(status_time, status["factor"], where="post", color="C1", lw=1.0,
                 label="phase-stopping factor")
    ax2.set_ylabel("k, factor", color="C3")
    ax2.set_ylim(-0.05, 1.6)
    mark_commands(ax)
    ax.set_xlabel("time since the start command [s]")
    ax.set_ylabel("speed")
    ax.set_title("speed: the pause and the held robot ramp k to 0 and back")
    ax.legend(loc="upper left", fontsize=7)
    ax2.legend(loc="upper right", fontsize=7)

    ax = axes[1, 1]
    ax.plot(time, run["phase"], color="C2", lw=1.6, label="phase x")
    ax.set_ylabel("phase x (Eq. 37)")
    if len(status_time):
        ax3 = ax.twinx()
        ax3.step(status_time, status["error"], where="post", color="C1", lw=1.0, label="tracking error")
        ax3.set_ylabel("tracking error max_j |measured - setpoint|", color="C1")
        ax3.legend(loc="upper right", fontsize=7)
    mark_commands(ax)
    ax.set_xlabel("time since the start command [s]")
    ax.set_title("phase: frozen while paused and while the robot is held")
    note = f"{len(ticks)} setpoints, {len(robot_time)} robot states recorded"
    if rejected:
        note += "; rejected: " + "; ".join(f"{t}: {r}" for t, r in rejected)
    ax.text(0.02, 0.04, note, transform=ax.transAxes, fontsize=7)
    ax.legend(loc="lower left", fontsize=7, bbox_to_anchor=(0.0, 0.08))

    fig.suptitle("aldmpd with a simulated robot in the loop over LCM (udpm in a private network namespace), "
                 "recorded with lcm-logger")
    fig.tight_layout()
    fig.savefig(png_path, dpi=110)
    print(f"plot_run: {png_path} ({len(ticks)} setpoints, {len(robot_time)} robot states, commands: "
          + ", ".join(text for _, text in commands) + ")")


if __name__ == "__main__":
    if len(sys.argv) != 4:
        sys.exit(__doc__)
    main(*sys.argv[1:])
