"""The real aldmpd in its Drake driver modes (--driver iiwa, --driver panda; docs/daemon.md,
"With a KUKA iiwa / Franka Panda driver") against aldmp_sim_arm, the physics-simulated arm
behind Drake's driver protocols, over tcpq through LCM's hub on 127.0.0.1 (no multicast).

Each test fits a slow 7-joint reach from the arm's own start pose (aldmp fit), starts aldmpd
before the arm (so that "no command before the first status" is observable), then the arm, and
commands the motion with `aldmp send`. What is checked is what a robot integrator checks: the
driver's start-up rules, one command per status at the driver's rate, the arm following with
the tracking error it reports, a held or pushed arm phase-stopped, a silent driver stopping
the motion, Panda commands on the wall clock.
"""
import os
import subprocess
import time

import numpy as np
import pytest

from aldmp import lcmt_status
from drake import lcmt_iiwa_command, lcmt_panda_command
from test_sim_arm import IIWA_START, PANDA_START, Listener, SimArm, column, url  # noqa: F401

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
ALDMPD = os.environ.get("ALDMPD") or os.path.join(REPO, "build", "release", "daemon", "aldmpd")
ALDMP = os.environ.get("ALDMP_CLI") or os.path.join(REPO, "build", "release", "tools", "aldmp")
# The reach: every joint 0.3 rad (alternating signs) in 3 s, a minimum-jerk profile; its peak
# speed 0.19 rad/s keeps the simulated arm's lag (0.04 s x speed, docs/sim_arm.md) near 0.008
# rad, below the default phase stopping's slow_from 0.02.
REACH = np.array([0.3, -0.3, 0.3, 0.3, -0.3, 0.3, 0.3])
# A stale state is one older than 0.2 s (a loaded 2-core VM stalls processes for tens of ms).
CONFIG = "status_rate: 50\nmax_catch_up_ticks: 1000\nrobot:\n  state_timeout: 0.2\n"


def fit_reach(folder, start):
    """reach.yaml: the reach from `start`, fitted by the aldmp CLI from a 1 kHz CSV."""
    t = np.arange(0.0, 3.0005, 0.001)
    u = t / 3.0
    s = u**3 * (10 - 15 * u + 6 * u * u)
    rows = np.column_stack([t, start + np.outer(s, REACH)])
    csv = os.path.join(folder, "reach.csv")
    np.savetxt(csv, rows, delimiter=",", header="t," + ",".join(f"q{j}" for j in range(1, 8)),
               comments="", fmt="%.9f")
    out = os.path.join(folder, "reach.yaml")
    subprocess.run([ALDMP, "fit", csv, "-o", out], check=True, capture_output=True, text=True)
    return out


class Daemon:
    """aldmpd --driver DRIVER on the arm's channels (its prefix), its statuses and commands."""

    def __init__(self, url, folder, driver, start, prefix, config=CONFIG):
        self.url, self.prefix = url, prefix
        command = (lcmt_iiwa_command, "IIWA_COMMAND") if driver == "iiwa" else \
            (lcmt_panda_command, "PANDA_COMMAND")
        self.commands = Listener(url, prefix + command[1], command[0])
        self.statuses = Listener(url, prefix + "ALDMP_STATUS", lcmt_status)
        config_file = os.path.join(folder, "aldmpd.yaml")
        with open(config_file, "w") as f:
            f.write(config)
        self.log = os.path.join(folder, "aldmpd.log")
        with open(self.log, "w") as log:
            self.process = subprocess.Popen(
                [ALDMPD, "--driver", driver, "--config", config_file, "--primitive",
                 fit_reach(folder, start), "--lcm-url", url, "--channel-prefix", prefix],
                stdout=log, stderr=subprocess.STDOUT)
        self.statuses.wait(1)

    def send(self, *words):
        return subprocess.run(
            [ALDMP, "send", *words, "--lcm-url", self.url, "--timeout", "10",
             "--target-channel", self.prefix + "ALDMP_TARGET",
             "--phase-channel", self.prefix + "ALDMP_PHASE",
             "--status-channel", self.prefix + "ALDMP_STATUS"],
            capture_output=True, text=True)

    def first_command(self, timeout=10.0):
        """The first command (arrival, message), or a failure that says what aldmpd saw."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            commands = self.commands.since(0.0)
            if commands:
                return commands[0]
            time.sleep(0.01)
        status = self.last()
        pytest.fail(f"no command within {timeout} s: aldmpd {status.state_text} "
                    f"({status.reason}), {status.robot_states_received} states, "
                    f"'{status.robot_state_error}'; its log:\n{open(self.log).read()}")

    def last(self):
        return self.statuses.since(0.0)[-1][1]

    def wait_for(self, predicate, timeout):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            samples = self.statuses.since(0.0)
            if samples and predicate(samples[-1][1]):
                return samples[-1][1]
            time.sleep(0.01)
        pytest.fail(f"not within {timeout} s; the last status: {self.last().state_text} "
                    f"({self.last().reason}); aldmpd's log:\n{open(self.log).read()}")

    def close(self):
        if self.process.poll() is None:
            self.process.terminate()
            self.process.wait(10)
        self.commands.close()
        self.statuses.close()
        return self.process.returncode

    def __enter__(self):
        return self

    def __exit__(self, *_):
        if self.process.poll() is None:
            self.process.kill()
            self.process.wait(10)
        self.commands.close()
        self.statuses.close()


def reasons(daemon):
    return {m.reason for _, m in daemon.statuses.since(0.0)}


def wall_clock(arrivals):
    """The wall clock [us] when each message arrived (arrivals are monotonic seconds)."""
    offset = time.time() - time.monotonic()
    return np.array([1e6 * (t + offset) for t in arrivals])


@pytest.mark.parametrize("driver", ["iiwa", "panda"])
def test_aldmpd_drives_the_arm_by_its_drivers_rules_to_the_goal(url, tmp_path, driver):
    start = IIWA_START if driver == "iiwa" else PANDA_START
    prefix = f"D{os.getpid()}_{driver}_"
    period = 0.005 if driver == "iiwa" else 0.001
    with Daemon(url, str(tmp_path), driver, start, prefix) as daemon:
        time.sleep(0.5)
        assert daemon.commands.since(0.0) == [], "no command before the driver's first status"
        assert daemon.last().state_text == "waiting for the robot"
        unsynchronized = ["--sync-samples", "100"] if driver == "iiwa" else []
        with SimArm(url, *unsynchronized, driver=driver, prefix=prefix) as arm:
            first_command = daemon.first_command()
            statuses = arm.listener.since(0.0)
            before = [m for t, m in statuses if t <= first_command[0]]
            assert before, "a command before the first status"
            if driver == "iiwa":
                assert first_command[0] - statuses[0][0] >= 0.25, "drake-iiwa-driver's guard"
                np.testing.assert_array_equal(first_command[1].joint_position,
                                              before[-1].joint_position_commanded)
            else:
                np.testing.assert_allclose(first_command[1].joint_position,
                                           before[-1].joint_position, atol=1e-4)
            sent = daemon.send("start", "reach")
            assert sent.returncode == 0, sent.stdout + sent.stderr
            began = time.monotonic()
            daemon.wait_for(lambda s: s.state_text == "finished", 15.0)
            ended = time.monotonic()
            time.sleep(0.5)  # the arm settles on the goal
            span = ended - began  # since() counts from `began`
            statuses = [t for t, _ in arm.listener.since(began) if t < span]
            commands = daemon.commands.since(began)
            during = [c for c in commands if c[0] < span]
            # One tick per status: the motion's tick count advances by the statuses aldmpd took
            # (exactly, but for the instants its status snapshots them apart).
            motion = [m for t, m in daemon.statuses.since(began) if t < span]
            ticks = motion[-1].tick - motion[0].tick
            taken = motion[-1].robot_states_received - motion[0].robot_states_received
            assert abs(ticks - taken) <= 3, (ticks, taken)
            # A command per wake-up: one for several statuses that came together (the hub
            # delivers in bursts on a busy machine); never more commands than statuses.
            assert len(during) <= len(statuses) + 1
            assert len(during) >= 0.5 * len(statuses), (len(during), len(statuses))
            # At the driver's rate: the ticks per second of the motion are the arm's statuses'.
            seconds = motion[-1].utime - motion[0].utime
            rate = 1e6 * ticks / seconds
            assert abs(rate - 1.0 / period) < 0.2 / period, rate
            final = daemon.last()
            assert final.rate == pytest.approx(1.0 / period)
            assert final.tracking_error < 0.02, final.tracking_error
            last = arm.listener.since(0.0)[-1][1]
            measured = last.joint_position_measured if driver == "iiwa" else last.joint_position
            np.testing.assert_allclose(measured, start + REACH, atol=2e-3)
            if driver == "panda":  # drake-franka-driver drops commands 0.1 s off its wall clock
                utimes = np.array([m.utime for _, m in commands])
                off = np.abs(utimes - wall_clock([began + t for t, _ in commands]))
                # Stamped at the tick, on the wall clock: what the hub adds is transport (up to
                # 110 ms measured on a busy machine, 2 ms typically), so the median is what tells;
                # DriverProcess.Panda... checks each command within 50 ms over udpm.
                assert off.max() < 1e6 and np.median(off) < 20e3, (off.max(), np.median(off))
                assert all(m.control_mode_expected == 1 for _, m in commands)
            assert arm.process.poll() is None, "the arm broke off: " + arm.process.stderr.read()
            arm.stop()
        assert daemon.close() == 0


def test_a_held_iiwa_stops_the_phase_and_the_motion_goes_on(url, tmp_path):
    prefix = f"D{os.getpid()}_hold_"
    with Daemon(url, str(tmp_path), "iiwa", IIWA_START, prefix) as daemon:
        # Held 1.2 s after the first command (0.4 s into the motion below) for 1 s.
        with SimArm(url, "--hold-at", "1.2", "--hold-for", "1.0", prefix=prefix) as arm:
            daemon.first_command()
            time.sleep(0.8)
            sent = daemon.send("start", "reach")
            assert sent.returncode == 0, sent.stdout + sent.stderr
            final = daemon.wait_for(lambda s: s.state_text == "finished", 20.0)
            factors = [m.phase_stop_factor for _, m in daemon.statuses.since(0.0)]
            assert min(factors) == 0.0, "the phase stopped while the arm was held"
            assert any("phase stopping" in r for r in reasons(daemon)), reasons(daemon)
            assert final.tracking_error < 0.02
            arm.stop()


def test_a_pushed_iiwa_slows_by_its_external_torque(url, tmp_path):
    prefix = f"D{os.getpid()}_push_"
    config = CONFIG + "  torque: {slow_from: 5, halt_at: 15}\n"
    with Daemon(url, str(tmp_path), "iiwa", IIWA_START, prefix, config) as daemon:
        # 60 N down on the end effector: about 39 N m at joint 1 (docs/sim_arm.md), for 1 s.
        with SimArm(url, "--push-at", "1.2", "--push-for", "1.0", "--push-force", "0,0,-60",
                    prefix=prefix) as arm:
            daemon.first_command()
            time.sleep(0.8)
            sent = daemon.send("start", "reach")
            assert sent.returncode == 0, sent.stdout + sent.stderr
            daemon.wait_for(lambda s: s.state_text == "finished", 20.0)
            assert any("external torque" in r for r in reasons(daemon)), reasons(daemon)
            factors = [m.phase_stop_factor for _, m in daemon.statuses.since(0.0)]
            assert min(factors) < 0.5, min(factors)
            arm.stop()


def test_a_silent_iiwa_stops_the_motion(url, tmp_path):
    prefix = f"D{os.getpid()}_silent_"
    with Daemon(url, str(tmp_path), "iiwa", IIWA_START, prefix) as daemon:
        with SimArm(url, "--silent-after", "2.0", prefix=prefix):
            daemon.first_command()
            time.sleep(0.5)
            sent = daemon.send("start", "reach")
            assert sent.returncode == 0, sent.stdout + sent.stderr
            status = daemon.wait_for(lambda s: "stale" in s.reason, 10.0)
            assert status.state_text not in ("running", "finished"), status.state_text
            time.sleep(1.0)
            assert daemon.last().state_text != "finished", "stopped, not run to its end"
