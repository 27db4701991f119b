#!/usr/bin/env python3
"""aldmp_sim_arm: a physics-simulated robot arm behind Drake's LCM driver protocol.

A headless PyBullet arm (the KUKA iiwa or the Franka Panda of the pybullet wheel) that speaks
what drake-iiwa-driver (--driver iiwa: lcmt_iiwa_status on <P>IIWA_STATUS every 5 ms,
lcmt_iiwa_command on <P>IIWA_COMMAND) or drake-franka-driver in position mode (--driver panda:
lcmt_panda_status on <P>PANDA_STATUS every 1 ms, lcmt_panda_command on <P>PANDA_COMMAND)
speaks, with their rules (drivers.py), so that a controller can be run against a robot with
inertia, torque limits and gravity. Scripted disturbances as aldmp_sim_robot's: a hold, a push
(an external force on a link), silence. docs/sim_arm.md has the options, the rules and the
measured timing.

The status comes from the program's own clock at absolute deadlines, as the real drivers' come
from the robot's: each period it publishes the arm as it is, then takes the latest command and
simulates one period of physics in fixed sub-steps of at most 1 ms.

Exit status: 0 at --duration or on SIGTERM/SIGINT, 1 when a command breaks the protocol (the
real driver throws), 2 for a wrong option.
"""
import argparse
import math
import os
import signal
import sys
import threading
import time

# The modules beside this file (installed together, see tools/CMakeLists.txt), and the generated
# `drake` LCM types when they were installed beside it too (else from PYTHONPATH).
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import lcm  # noqa: E402
import numpy as np  # noqa: E402

from arm import MODELS, NUM_JOINTS, Arm  # noqa: E402
from drivers import IiwaDriver, PandaDriver, ProtocolError  # noqa: E402

MAX_SIM_STEP = 0.001  # [s] the physics' fixed sub-step is the period over ceil(period / 1 ms)
CATCH_UP_PERIODS = 20  # at most this much physics after a late wake-up; beyond it the robot's
#                        clock falls behind (the process was stopped, not merely late)


def number(low, high):
    def parse(text):
        try:
            value = float(text)
        except ValueError:
            value = math.nan
        if not (low <= value <= high):
            raise argparse.ArgumentTypeError(f"'{text}' is not a number in [{low:g}, {high:g}]")
        return value
    return parse


def count(low, high):
    def parse(text):
        if not text.isdigit() or not (low <= int(text) <= high):
            raise argparse.ArgumentTypeError(f"'{text}' is not a whole number in [{low}, {high}]")
        return int(text)
    return parse


def numbers(size):
    def parse(text):
        items = text.split(",")
        values = [number(-1e6, 1e6)(item) for item in items] if len(items) == size else None
        if values is None:
            raise argparse.ArgumentTypeError(f"'{text}' is not {size} comma-separated numbers")
        return np.array(values)
    return parse


def parse_options(argv):
    parser = argparse.ArgumentParser(
        prog="aldmp_sim_arm",
        description="A PyBullet arm behind Drake's iiwa or Panda LCM driver protocol "
                    "(docs/sim_arm.md). Times T of --hold-at and --push-at are seconds since "
                    "the first command; --silent-after and --duration since start.")
    parser.add_argument("--driver", choices=["iiwa", "panda"], default="iiwa",
                        help="the driver to mimic and its arm (default iiwa)")
    parser.add_argument("--period", type=number(0.0005, 0.1),
                        help="status period [s] (default 0.005 iiwa, 0.001 panda)")
    parser.add_argument("--lcm-url", default="", help="LCM URL (default: LCM's default)")
    parser.add_argument("--channel-prefix", default="", metavar="P",
                        help="prefix of the channel names")
    parser.add_argument("--initial", type=numbers(NUM_JOINTS), metavar="Q0,...,Q6",
                        help="start pose [rad] (default: the model's, docs/sim_arm.md)")
    parser.add_argument("--start-guard", type=number(0.0, 60.0), metavar="S",
                        help="iiwa: a command within S s after the first status aborts "
                             "(default 0.25)")
    parser.add_argument("--sync-samples", type=count(0, 1000000), metavar="N",
                        help="iiwa: statuses with utime -1 until the N-th (default 200; "
                             "0 = stamped from the start)")
    parser.add_argument("--ext-torque-limit", type=number(0.0, 1e4), metavar="NM",
                        help="iiwa: stop (exit 1) when an external torque exceeds NM times "
                             "the real driver's per-joint scale 1,1,1,.5,.2,.2,.1 (its "
                             "default is 60; here off unless given)")
    parser.add_argument("--expire", type=number(0.0, 10.0), metavar="S",
                        help="panda: a command whose utime is more than S s from the host "
                             "clock is dropped (default 0.1)")
    parser.add_argument("--hold-at", type=number(0.0, 1e6), metavar="T",
                        help="lock the arm where it is at T ...")
    parser.add_argument("--hold-for", type=number(0.0, 1e6), default=0.0, metavar="D",
                        help="... for D s")
    parser.add_argument("--push-at", type=number(0.0, 1e6), metavar="T",
                        help="push a link from T ...")
    parser.add_argument("--push-for", type=number(0.0, 1e6), default=0.5, metavar="D",
                        help="... for D s (default 0.5) ...")
    parser.add_argument("--push-force", type=numbers(3), metavar="FX,FY,FZ",
                        help="... with this world-frame force [N] at its centre of mass ...")
    parser.add_argument("--push-link", metavar="NAME",
                        help="... on this link (default the last arm link)")
    parser.add_argument("--silent-after", type=number(0.0, 1e6), metavar="T",
                        help="stop publishing statuses at T (the arm runs on)")
    parser.add_argument("--duration", type=number(0.0, 1e6), metavar="T",
                        help="exit 0 at T (default: at SIGTERM or SIGINT)")
    parser.add_argument("--realtime", type=count(1, 99), metavar="PRIORITY",
                        help="run under SCHED_FIFO at this priority (refused: says so and "
                             "runs on under SCHED_OTHER)")
    parser.add_argument("--render", metavar="FILE.png",
                        help="at exit, write one frame of the arm (software renderer)")
    options = parser.parse_args(argv)

    iiwa = options.driver == "iiwa"
    for name, only_iiwa in (("start_guard", True), ("sync_samples", True),
                            ("ext_torque_limit", True), ("expire", False)):
        if getattr(options, name) is not None and only_iiwa != iiwa:
            parser.error(f"--{name.replace('_', '-')} applies to --driver "
                         f"{'iiwa' if only_iiwa else 'panda'} only")
    defaults = dict(period=IiwaDriver.default_period if iiwa else PandaDriver.default_period,
                    start_guard=0.25, sync_samples=200, expire=0.1)
    for name, value in defaults.items():
        if getattr(options, name) is None:
            setattr(options, name, value)
    if (options.push_at is None) != (options.push_force is None):
        parser.error("--push-at and --push-force go together")
    if options.push_link is not None and options.push_at is None:
        parser.error("--push-link needs --push-at and --push-force")
    if options.render and not options.render.endswith(".png"):
        parser.error(f"--render: '{options.render}' does not end in .png")
    return options


def within(since, start, length):
    return start is not None and since is not None and start <= since < start + length


class Timing:
    """The achieved status period and the physics' cost, reported at exit."""

    def __init__(self):
        self.published = []  # monotonic ns of each publication
        self.physics = []  # ns of each period's simulation
        self.missed = 0  # periods skipped after late wake-ups

    def report(self, driver, period):
        if len(self.published) < 2:
            return f"aldmp_sim_arm: {driver}: {len(self.published)} statuses"
        spacing = np.diff(np.array(self.published)) / 1e6
        physics = np.array(self.physics) / 1e6
        p50, p99 = np.percentile(spacing, [50, 99])
        return (f"aldmp_sim_arm: {driver}: {len(self.published)} statuses at period "
                f"{period * 1e3:g} ms: spacing p50 {p50:.3f} ms, p99 {p99:.3f} ms, max "
                f"{spacing.max():.3f} ms; {self.missed} periods missed; physics per period "
                f"p50 {np.percentile(physics, 50):.3f} ms, max {physics.max():.3f} ms")


def run(options):
    model = MODELS[options.driver]
    period = options.period
    arm = Arm(model, model.initial if options.initial is None else options.initial,
              sim_step=period / math.ceil(period / MAX_SIM_STEP - 1e-9))
    try:
        push_link = arm.link_index(options.push_link or model.push_link)
        if options.driver == "iiwa":
            driver = IiwaDriver(arm, options.start_guard, options.sync_samples,
                                options.ext_torque_limit)
        else:
            driver = PandaDriver(arm, options.expire, period)
        return loop(options, arm, driver, push_link)
    finally:
        if options.render:
            arm.render(options.render)
        arm.close()


def loop(options, arm, driver, push_link):
    period_ns = int(round(options.period * 1e9))

    def connect():
        return lcm.LCM(options.lcm_url) if options.lcm_url else lcm.LCM()

    # Commands are read in a thread of their own, from a connection of their own: over tcpq a
    # hub that writes a message in parts stalls the read until the rest comes, and that must
    # not hold up the statuses. The thread hands the driver each command as it arrives (the
    # guard sees each at its arrival); the loop reads the latest at its period.
    receiver, publisher = connect(), connect()
    errors = []
    stopping = []

    def on_command(_channel, data):
        if not errors:  # the first violation ends the program; nothing after it counts
            try:
                driver.on_command(data, time.monotonic_ns() / 1e9)
            except ProtocolError as error:
                errors.append(error)

    def receive():
        while not stopping and not errors:
            receiver.handle_timeout(50)

    receiver.subscribe(options.channel_prefix + driver.command_channel, on_command)
    status_channel = options.channel_prefix + driver.status_channel
    for signum in (signal.SIGTERM, signal.SIGINT):
        signal.signal(signum, lambda *_: stopping.append(True))
    if options.realtime:
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(options.realtime))
        except OSError as error:
            print(f"aldmp_sim_arm: --realtime {options.realtime}: SCHED_FIFO refused "
                  f"({error.strerror}); running under SCHED_OTHER", file=sys.stderr)
    reader = threading.Thread(target=receive, name="commands", daemon=True)
    reader.start()

    timing = Timing()
    start = time.monotonic_ns()
    epoch_at_start_us = time.time_ns() // 1000
    deadline = start
    try:
        while not stopping:
            remaining = deadline - time.monotonic_ns()
            if remaining > 0:
                time.sleep(remaining / 1e9)  # resumed after a signal's handler (PEP 475)
            if errors:
                raise errors[0]
            if stopping:
                break
            # Woken a period or more late (the machine was busy): the arm moved all along, so
            # the physics catches up and the statuses of the missed periods are not sent.
            missed = (time.monotonic_ns() - deadline) // period_ns
            if missed > 0:
                arm.step(min(missed, CATCH_UP_PERIODS) * options.period)
                deadline += missed * period_ns
                timing.missed += missed
            elapsed = (deadline - start) / 1e9
            if options.duration is not None and elapsed >= options.duration:
                break
            now = deadline / 1e9
            since = None if driver.first_command_time is None else now - driver.first_command_time
            arm.set_hold(within(since, options.hold_at, options.hold_for))
            arm.set_push(options.push_force if within(since, options.push_at, options.push_for)
                         else None, push_link)

            if driver.stamps_at_publication:
                host_utime = time.time_ns() // 1000
            else:
                host_utime = epoch_at_start_us + (deadline - start) // 1000
            driver.count_tick(missed)
            message = driver.status(now, host_utime)
            if options.silent_after is None or elapsed < options.silent_after:
                publisher.publish(status_channel, message.encode())
                timing.published.append(time.monotonic_ns())

            begin = time.monotonic_ns()
            driver.apply_command(now, host_utime)
            arm.step(options.period)
            timing.physics.append(time.monotonic_ns() - begin)
            deadline += period_ns
    finally:
        stopping.append(True)
        reader.join(1.0)
        print(timing.report(options.driver, options.period), file=sys.stderr)
    return 0


def main(argv=None):
    options = parse_options(sys.argv[1:] if argv is None else argv)
    try:
        return run(options)
    except ProtocolError as error:
        print(f"aldmp_sim_arm: error: {error}", file=sys.stderr)
        return 1
    except ValueError as error:  # an option the model refuses (--initial, --push-link)
        print(f"aldmp_sim_arm: error: {error}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
