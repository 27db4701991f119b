#!/usr/bin/env python3
"""A minimal controller for aldmp_sim_arm (or a real drake-iiwa-driver / drake-franka-driver):
waits for the driver's statuses, lets the iiwa's start-up guard pass, commands a smooth
rest-to-rest move of every joint by --delta rad over --seconds from where the arm stands, holds
the goal for half a second and prints how well the arm followed (docs/sim_arm.md).

    move_arm.py [--driver iiwa|panda] [--lcm-url URL] [--channel-prefix P] [--delta RAD]
                [--seconds S]

Exit status: 0 after the move, 1 when no status comes within 5 s.
"""
import argparse
import sys
import time

import lcm
import numpy as np

from drake import lcmt_iiwa_command, lcmt_iiwa_status, lcmt_panda_command, lcmt_panda_status

COMMAND_RATE = 200.0  # [Hz]
GUARD = 0.3  # [s] past drake-iiwa-driver's start-up guard (0.25 s) before the first command


def command(driver, position):
    utime = int(time.time() * 1e6)
    if driver == "iiwa":
        message = lcmt_iiwa_command()
        message.utime, message.num_joints, message.joint_position = utime, 7, list(position)
        message.num_torques, message.joint_torque = 0, []
    else:
        message = lcmt_panda_command()
        message.utime = utime
        message.num_joint_position, message.joint_position = 7, list(position)
        message.num_joint_velocity, message.joint_velocity = 0, []
        message.num_joint_torque, message.joint_torque = 0, []
        message.control_mode_expected = lcmt_panda_status.CONTROL_MODE_POSITION
    return message.encode()


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--driver", choices=["iiwa", "panda"], default="iiwa")
    parser.add_argument("--lcm-url", default="")
    parser.add_argument("--channel-prefix", default="")
    parser.add_argument("--delta", type=float, default=0.3, help="[rad] (default 0.3)")
    parser.add_argument("--seconds", type=float, default=1.0, help="[s] (default 1)")
    options = parser.parse_args()
    name = "IIWA" if options.driver == "iiwa" else "PANDA"
    status_type = lcmt_iiwa_status if options.driver == "iiwa" else lcmt_panda_status
    measured_field = "joint_position_measured" if options.driver == "iiwa" else "joint_position"
    commanded_field = ("joint_position_commanded" if options.driver == "iiwa"
                       else "joint_position_desired")

    connection = lcm.LCM(options.lcm_url) if options.lcm_url else lcm.LCM()
    latest = []  # the statuses since the last command
    newest = []  # the last status

    def on_status(_channel, data):
        latest.append(status_type.decode(data))
        newest[:] = latest[-1:]

    connection.subscribe(options.channel_prefix + name + "_STATUS", on_status)
    deadline = time.monotonic() + 5.0
    while not newest:
        if time.monotonic() > deadline:
            print(f"move_arm: no status on {options.channel_prefix}{name}_STATUS in 5 s",
                  file=sys.stderr)
            return 1
        connection.handle_timeout(100)
    past_guard = time.monotonic() + GUARD
    while time.monotonic() < past_guard:
        connection.handle_timeout(10)
    start = np.array(getattr(newest[0], measured_field))
    goal = start + options.delta

    errors = []  # |commanded - measured| of each status, both as the status has them
    begin = time.monotonic()
    for k in range(int((options.seconds + 0.5) * COMMAND_RATE) + 1):
        t = k / COMMAND_RATE
        u = min(t / options.seconds, 1.0)
        position = start + (goal - start) * u**3 * (10 - 15 * u + 6 * u * u)  # quintic, rest to rest
        while time.monotonic() < begin + t:
            connection.handle_timeout(1)
        errors += [np.abs(np.subtract(getattr(s, commanded_field), getattr(s, measured_field))).max()
                   for s in latest]
        latest.clear()
        connection.publish(options.channel_prefix + name + "_COMMAND",
                           command(options.driver, position))
    settle = time.monotonic() + 0.05  # the statuses of the last command
    while time.monotonic() < settle:
        connection.handle_timeout(10)
    final = np.abs(goal - getattr(newest[0], measured_field)).max()
    print(f"move_arm: {options.driver}: every joint by {options.delta:g} rad in "
          f"{options.seconds:g} s; tracking error max {max(errors, default=float('nan')):.4f} "
          f"rad; at the goal 0.5 s later {final:.1e} rad")
    return 0


if __name__ == "__main__":
    sys.exit(main())
