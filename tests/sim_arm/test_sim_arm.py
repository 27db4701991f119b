"""aldmp_sim_arm (tools/sim_arm, docs/sim_arm.md) as a separate process, over LCM's TCP
transport (tcpq) through LCM's hub on 127.0.0.1: no multicast anywhere.

Each test starts the arm with its own channel prefix, listens to its statuses in a thread (the
arrival times on this machine's monotonic clock, which the arm's disturbance schedule also
runs on) and sends it commands as a controller would. Tolerances come from measurements on a
loaded 2-core VM and are stated where they are used; the timing checks count and compare
spacings with margins for a busy machine, not exact instants.
"""
import os
import signal
import socket
import subprocess
import sys
import threading
import time

import lcm
import numpy as np
import pybullet
import pybullet_data
import pytest

from drake import lcmt_iiwa_command, lcmt_iiwa_status, lcmt_panda_command, lcmt_panda_status

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SIM_ARM = os.environ.get("ALDMP_SIM_ARM") or os.path.join(REPO, "tools", "sim_arm",
                                                          "aldmp_sim_arm.py")
LCM_JAR = os.path.join(os.path.dirname(os.path.dirname(lcm.__file__)), "share", "java", "lcm.jar")
IIWA_START = np.array([0.0, 0.5, 0.0, -1.2, 0.0, 0.8, 0.0])  # the documented default poses
PANDA_START = np.array([0.0, -0.6, 0.0, -2.2, 0.0, 1.6, 0.8])
# SCHED_FIFO for the arm where the machine grants it (else it says so and runs on): the timing
# checks keep margins for a busy machine either way (docs/sim_arm.md, "Timing").
REALTIME = ["--realtime", "10"]
IIWA_EFFORT_LIMIT = 300.0  # kuka_iiwa/model.urdf, every joint
IIWA_VELOCITY_LIMIT = 10.0  # the same file's velocity limit


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def url():
    port = free_port()
    hub = subprocess.Popen(["java", "-cp", LCM_JAR, "lcm.lcm.TCPService", str(port)],
                           stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 20.0
        while True:
            assert hub.poll() is None, f"LCM's TCPService exited with {hub.returncode}"
            try:
                socket.create_connection(("127.0.0.1", port), timeout=0.2).close()
                break
            except OSError:
                assert time.monotonic() < deadline, "LCM's TCPService did not listen"
                time.sleep(0.1)
        yield f"tcpq://127.0.0.1:{port}"
    finally:
        hub.terminate()
        hub.wait(10)


class Listener:
    """The statuses on one channel with their arrival times, received in a thread."""

    def __init__(self, url, channel, message_type):
        self.connection = lcm.LCM(url)
        self.messages = []  # (monotonic arrival [s], decoded status)
        self.lock = threading.Lock()
        self.running = True
        self.connection.subscribe(channel, lambda _c, data: self._add(message_type.decode(data)))
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.thread.start()

    def _add(self, message):
        with self.lock:
            self.messages.append((time.monotonic(), message))

    def _spin(self):
        while self.running:
            self.connection.handle_timeout(50)

    def wait(self, count, timeout=15.0):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            with self.lock:
                if len(self.messages) >= count:
                    return self.messages[count - 1]
            time.sleep(0.002)
        pytest.fail(f"{count} statuses did not come within {timeout} s (got {len(self.messages)})")

    def since(self, start):
        with self.lock:
            return [(t - start, m) for t, m in self.messages if t >= start]

    def close(self):
        self.running = False
        self.thread.join(5)


class SimArm:
    """aldmp_sim_arm in its own process, its statuses heard by a Listener."""

    counter = 0

    def __init__(self, url, *arguments, driver="iiwa", prefix=None):
        SimArm.counter += 1
        self.prefix = prefix or f"T{os.getpid()}_{SimArm.counter}_"
        self.url = url
        self.driver = driver
        status = (lcmt_iiwa_status, "IIWA_STATUS") if driver == "iiwa" else \
            (lcmt_panda_status, "PANDA_STATUS")
        self.command_channel = self.prefix + ("IIWA_COMMAND" if driver == "iiwa"
                                              else "PANDA_COMMAND")
        self.listener = Listener(url, self.prefix + status[1], status[0])
        self.publisher = lcm.LCM(url)
        # The hub is slow with a new client's first message (about 0.1 s measured): one on a
        # channel of no one's first, so that the commands arrive when they are sent.
        self.publisher.publish(self.prefix + "WARM_UP", b"")
        time.sleep(0.3)  # and the hub has the subscription before the first status
        self.process = subprocess.Popen(
            [sys.executable, SIM_ARM, "--driver", driver, "--lcm-url", url,
             "--channel-prefix", self.prefix, "--duration", "30", *REALTIME, *arguments],
            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)

    def send(self, position, utime=None, **fields):
        """One command of `position` stamped `utime` (default now), `fields` set over it."""
        values = dict(utime=int(time.time() * 1e6) if utime is None else utime)
        position = list(position)
        if self.driver == "iiwa":
            command = lcmt_iiwa_command()
            values.update(num_joints=len(position), joint_position=position, num_torques=0,
                          joint_torque=[])
        else:
            command = lcmt_panda_command()
            values.update(num_joint_position=len(position), joint_position=position,
                          num_joint_velocity=0, joint_velocity=[], num_joint_torque=0,
                          joint_torque=[],
                          control_mode_expected=lcmt_panda_status.CONTROL_MODE_POSITION)
        values.update(fields)
        for name, value in values.items():
            setattr(command, name, value)
        self.publisher.publish(self.command_channel, command.encode())

    def send_for(self, seconds, position_at, rate=200.0, **fields):
        """Commands position_at(t) at `rate` for `seconds` from now (absolute deadlines)."""
        start = time.monotonic()
        k = 0
        while True:
            t = k / rate
            if t > seconds:
                return start
            delay = start + t - time.monotonic()
            if delay > 0:
                time.sleep(delay)
            self.send(position_at(t), **fields)
            k += 1

    def exit(self, timeout=10.0):
        """Waits for the process to end by itself; (return code, stderr)."""
        try:
            _, stderr = self.process.communicate(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.process.kill()
            _, stderr = self.process.communicate()
            pytest.fail(f"aldmp_sim_arm did not exit within {timeout} s: {stderr}")
        self.listener.close()
        return self.process.returncode, stderr

    def stop(self):
        """SIGTERM; it must end cleanly (exit 0)."""
        if self.process.poll() is None:
            self.process.send_signal(signal.SIGTERM)
        code, stderr = self.exit()
        assert code == 0, stderr
        return stderr

    def __enter__(self):
        return self

    def __exit__(self, *_):
        if self.process.poll() is None:
            self.process.kill()
            self.process.communicate()
        self.listener.close()


def column(samples, field):
    return np.array([getattr(m, field) for _, m in samples])


def quintic(start, goal, duration):
    def position(t):
        u = min(max(t / duration, 0.0), 1.0)
        return start + (goal - start) * u**3 * (10 - 15 * u + 6 * u * u)
    return position


def test_iiwa_statuses_at_its_period_unstamped_until_synchronized(url):
    with SimArm(url, "--sync-samples", "40", "--duration", "1.5") as arm:
        code, stderr = arm.exit()
        assert code == 0, stderr
        samples = arm.listener.since(0.0)
    nominal = 1.5 / 0.005
    # Late wake-ups on a busy machine skip statuses (the arm never sends a burst): at least 60 %
    # of them, never more than the clock allows.
    assert 0.6 * nominal <= len(samples) <= nominal + 1, len(samples)
    arrivals = np.diff([t for t, _ in samples])
    assert 0.004 <= np.median(arrivals) <= 0.006, np.median(arrivals)
    utimes = column(samples, "utime")
    assert np.all(utimes[:39] == -1) and np.all(utimes[39:] > 0), utimes[:45]
    # Stamped with the instant each state is of: on the period's grid exactly (1 us rounding).
    steps = np.diff(utimes[39:]) / 5000.0
    assert np.all(np.abs(steps - np.round(steps)) < 1e-3) and np.all(np.round(steps) >= 1)
    assert abs(utimes[-1] / 1e6 - time.time()) < 5.0
    # Before any command: commanded is the measured pose (the start pose, held), ipo unknown.
    first = samples[0][1]
    assert first.num_joints == 7
    measured = column(samples, "joint_position_measured")
    commanded = column(samples, "joint_position_commanded")
    np.testing.assert_allclose(commanded, measured, atol=1e-6)
    np.testing.assert_allclose(measured, np.tile(IIWA_START, (len(samples), 1)), atol=1e-6)
    assert np.all(np.isnan(column(samples, "joint_position_ipo")))
    assert "statuses at period 5 ms" in stderr


def test_iiwa_command_within_the_start_guard_aborts(url):
    with SimArm(url) as arm:
        arm.listener.wait(1)
        arm.send(IIWA_START)
        code, stderr = arm.exit()
    assert code == 1
    assert "start-up guard" in stderr and "--start-guard 0.25 s" in stderr, stderr


def test_iiwa_clamps_to_the_limits_and_takes_utime_minus_1_as_no_command(url):
    beyond = IIWA_START.copy()
    beyond[6] = 3.2  # joint 7's limit is 175 degrees = 3.0543 rad
    with SimArm(url, "--sync-samples", "0") as arm:
        arm.listener.wait(1)
        time.sleep(0.35)
        start = arm.send_for(0.3, lambda t: beyond, rate=100.0)
        arm.send_for(0.3, lambda t: beyond + 0.1, rate=100.0, utime=-1)
        arm.stop()
        samples = arm.listener.since(start)
    times = np.array([t for t, _ in samples])
    commanded = column(samples, "joint_position_commanded")
    clamped = commanded[(times > 0.1) & (times < 0.3)]
    np.testing.assert_allclose(clamped[:, 6], np.radians(175.0 - 1.0), atol=1e-4)
    np.testing.assert_allclose(clamped[:, :6], np.tile(IIWA_START[:6], (len(clamped), 1)))
    # utime -1: no command, so the pose commanding began with (the start pose), not the last.
    none = commanded[times > 0.45]
    np.testing.assert_allclose(none, np.tile(IIWA_START, (len(none), 1)))


def test_iiwa_follows_a_smooth_move(url):
    goal = IIWA_START + np.array([0.3, -0.3, 0.3, 0.3, -0.3, 0.3, 0.3])
    with SimArm(url, "--sync-samples", "0") as arm:
        arm.listener.wait(1)
        time.sleep(0.35)  # past the start-up guard
        start = arm.send_for(1.0, quintic(IIWA_START, goal, 1.0))
        arm.send_for(0.6, lambda t: goal)
        arm.stop()
        samples = arm.listener.since(start)
    error = np.abs(column(samples, "joint_position_commanded")
                   - column(samples, "joint_position_measured"))
    during = np.array([t < 1.0 for t, _ in samples])
    settled = np.array([t > 1.4 for t, _ in samples])
    # Measured: 0.026 rad at most during the move (the damping's lag D/K qdot, 0.04 s times the
    # peak speed 0.56 rad/s at joints 1 and 2, plus a period of the command's steps; 0.046 rad
    # with this test's commands late on a busy machine, each late one a step), 3e-5 rad 0.4 s
    # after it. Bounds: 0.06 rad and 1e-3 rad.
    assert error[during].max() < 0.06, error[during].max(axis=0)
    assert error[settled].max() < 1e-3, error[settled].max(axis=0)
    np.testing.assert_allclose(column(samples, "joint_position_measured")[-1], goal, atol=1e-3)
    assert error[during].max() > 1e-4  # physics: the arm lags, it is not placed on the command


def test_iiwa_step_command_is_a_jolt_bounded_by_the_torque_limit(url):
    target = IIWA_START + np.array([0.2, 0, 0, 0, 0, 0, 0])
    with SimArm(url, "--sync-samples", "0") as arm:
        arm.listener.wait(1)
        time.sleep(0.35)
        start = arm.send_for(1.0, lambda t: target, rate=100.0)
        arm.stop()
        samples = arm.listener.since(start)
    commanded = column(samples, "joint_position_commanded")[:, 0]
    measured = column(samples, "joint_position_measured")[:, 0]
    velocity = column(samples, "joint_velocity_estimated")[:, 0]
    torque = column(samples, "joint_torque_commanded")
    stepped = np.flatnonzero(np.abs(commanded - target[0]) < 1e-9)[0]
    # The arm takes time to get there: 90 % of the step in 0.1 s measured, on the arm's own
    # stamps (the instant each state is of, late wake-ups included; the command acts from the
    # period before the first status that shows it). Bounds: 15 ms and 0.5 s.
    utime = column(samples, "utime") / 1e6
    reached = np.flatnonzero(np.abs(measured - IIWA_START[0]) >= 0.9 * 0.2)[0]
    rise = utime[reached] - (utime[stepped] - 0.005)
    assert 0.015 <= rise <= 0.5, rise
    # The torque large (the controller asks K 0.2 = 400 Nm at the step; a status shows its
    # period's last sub-step, 220 Nm measured, the first sub-steps saturate) and never beyond
    # the limit; the speed finite and below the model's limit (2.3 rad/s measured); the arm
    # there within the second.
    assert np.abs(torque).max() <= IIWA_EFFORT_LIMIT + 1e-9
    assert np.abs(torque[stepped:stepped + 10, 0]).max() > 0.5 * IIWA_EFFORT_LIMIT
    assert 0.5 < np.abs(velocity).max() < IIWA_VELOCITY_LIMIT
    assert abs(measured[-1] - target[0]) < 2e-3, measured[-1]


def test_iiwa_hold_keeps_the_arm_still(url):
    goal = IIWA_START + np.array([0.3, 0, 0, 0, 0, 0, 0])
    with SimArm(url, "--sync-samples", "0", "--hold-at", "0.2", "--hold-for", "0.5") as arm:
        arm.listener.wait(1)
        time.sleep(0.35)
        start = arm.send_for(1.2, lambda t: IIWA_START + (goal - IIWA_START) * t / 1.2)
        arm.stop()
        samples = arm.listener.since(start)
    times = np.array([t for t, _ in samples])
    measured = column(samples, "joint_position_measured")[:, 0]
    commanded = column(samples, "joint_position_commanded")[:, 0]
    external = column(samples, "joint_torque_external")[:, 0]
    held = (times > 0.25) & (times < 0.65)  # the hold, 50 ms inside either end
    assert np.ptp(measured[held]) < 1e-9, np.ptp(measured[held])
    assert np.ptp(commanded[held]) > 0.05  # while the command went on
    assert np.abs(external[held]).max() > 1.0  # the lock takes the controller's torque
    before = (times > 0.05) & (times < 0.18)
    after = times > 0.8
    assert np.ptp(measured[before]) > 0.002 and np.ptp(measured[after]) > 0.05


def jacobian_transpose_force(position, force, link_name="lbr_iiwa_link_7"):
    """J^T F at the link's centre of mass, from a model of the test's own."""
    client = pybullet.connect(pybullet.DIRECT)
    try:
        body = pybullet.loadURDF(pybullet_data.getDataPath() + "/kuka_iiwa/model.urdf",
                                 useFixedBase=True, physicsClientId=client)
        names = [pybullet.getJointInfo(body, j, physicsClientId=client)[12].decode()
                 for j in range(7)]
        zeros = [0.0] * 7
        linear, _ = pybullet.calculateJacobian(body, names.index(link_name), [0, 0, 0],
                                               list(position), zeros, zeros,
                                               physicsClientId=client)
        return np.array(linear).T @ np.array(force)
    finally:
        pybullet.disconnect(physicsClientId=client)


def test_iiwa_push_shows_as_external_torque_and_moves_the_arm(url):
    force = [0.0, 60.0, 0.0]
    with SimArm(url, "--sync-samples", "0", "--push-at", "0.3", "--push-for", "0.5",
                "--push-force", ",".join(map(str, force))) as arm:
        arm.listener.wait(1)
        time.sleep(0.35)
        start = arm.send_for(1.5, lambda t: IIWA_START, rate=100.0)
        arm.stop()
        samples = arm.listener.since(start)
    times = np.array([t for t, _ in samples])
    external = column(samples, "joint_torque_external")
    deviation = np.abs(column(samples, "joint_position_measured") - IIWA_START).max(axis=1)
    before = times < 0.25
    during = (times > 0.45) & (times < 0.75)
    after = times > 1.3
    assert np.abs(external[before]).max() < 1e-9 and np.abs(external[after]).max() < 1e-9
    # During the push: J^T F at the measured pose; the pose moves by 0.2 mrad at most within a
    # period (it has settled), which changes J^T F by well under 0.1 Nm.
    t, status = next((t, m) for t, m in samples if 0.6 < t < 0.75)
    expected = jacobian_transpose_force(status.joint_position_measured, force)
    np.testing.assert_allclose(status.joint_torque_external, expected, atol=0.1)
    assert np.abs(expected).max() > 10.0
    assert np.all(np.abs(external[during]).max(axis=1) > 10.0)
    # Measured deflection: 0.02 rad (39 Nm on joint 1 over K = 2000 Nm/rad); it returns after.
    assert deviation[during].min() > 5e-3, deviation[during].min()
    assert deviation[after].max() < 1e-3, deviation[after].max()


def test_iiwa_external_torque_limit_stops_it_as_unsafe(url):
    # The push of the test above puts 39 Nm on joint 1: beyond a limit of 20 Nm (scale 1).
    with SimArm(url, "--sync-samples", "0", "--push-at", "0.2", "--push-force", "0,60,0",
                "--ext-torque-limit", "20") as arm:
        arm.listener.wait(1)
        time.sleep(0.35)
        arm.send_for(0.5, lambda t: IIWA_START, rate=100.0)
        code, stderr = arm.exit()
    assert code == 1 and "unsafe state: external torque" in stderr, (code, stderr)
    assert "on joint 1, beyond its limit 20 Nm" in stderr, stderr


def test_silence_stops_the_statuses_and_render_writes_a_picture(url, tmp_path):
    from PIL import Image

    picture = tmp_path / "arm.png"
    with SimArm(url, "--silent-after", "0.5", "--duration", "1.5",
                "--render", str(picture)) as arm:
        first, _ = arm.listener.wait(1)
        time.sleep(1.0)
        assert arm.process.poll() is None  # silent, not gone
        code, stderr = arm.exit()
        assert code == 0, stderr
        samples = arm.listener.since(0.0)
    last = samples[-1][0]
    assert last - first < 0.6, last - first  # 0.5 s of statuses, then none
    assert len(samples) <= 0.5 / 0.005 + 1
    image = np.asarray(Image.open(picture))
    assert image.shape == (360, 480, 3)
    assert image.std() > 5.0  # an arm on the background, not a blank frame


def test_panda_statuses_at_1khz_idle_before_a_command(url):
    with SimArm(url, "--duration", "1.5", driver="panda") as arm:
        code, stderr = arm.exit()
        assert code == 0, stderr
        samples = arm.listener.since(0.0)
    nominal = 1.5 / 0.001
    assert 0.5 * nominal <= len(samples) <= nominal + 1, len(samples)
    robot_steps = np.diff(column(samples, "robot_utime")) / 1000.0
    assert np.all(robot_steps >= 1) and np.all(robot_steps == np.round(robot_steps))
    assert np.median(robot_steps) == 1  # one status per millisecond of robot time
    assert abs(samples[-1][1].utime / 1e6 - time.time()) < 5.0
    assert np.all(column(samples, "robot_mode") == lcmt_panda_status.kIdle)
    assert np.all(column(samples, "control_mode") == lcmt_panda_status.CONTROL_MODE_POSITION)
    measured = column(samples, "joint_position")
    np.testing.assert_allclose(column(samples, "joint_position_desired"), measured, atol=1e-6)
    np.testing.assert_allclose(measured[-1], PANDA_START, atol=1e-6)
    rate = column(samples, "control_command_success_rate")
    assert np.all((rate >= 0) & (rate <= 1))
    assert "statuses at period 1 ms" in stderr


def test_panda_drops_a_stale_command_and_keeps_the_last(url):
    fresh = PANDA_START + np.array([0.1, 0, 0, 0, 0, 0, 0])
    stale = PANDA_START - np.array([0.3, 0, 0, 0, 0, 0, 0])
    with SimArm(url, driver="panda") as arm:
        arm.listener.wait(1)
        arm.send_for(0.6, lambda t: fresh, rate=100.0)
        start = arm.send_for(0.4, lambda t: stale, rate=100.0,
                             utime=int((time.time() - 0.5) * 1e6))
        time.sleep(0.1)
        stderr = arm.stop()
        samples = arm.listener.since(start)
    desired = column(samples, "joint_position_desired")
    np.testing.assert_allclose(desired, np.tile(fresh, (len(samples), 1)), atol=1e-12)
    assert np.abs(column(samples, "joint_position")[:, 0] - fresh[0]).max() < 5e-3
    assert np.all(column(samples, "robot_mode") == lcmt_panda_status.kMove)
    assert "beyond --expire 0.1 s: dropped" in stderr, stderr


@pytest.mark.parametrize("fields, message", [
    (dict(control_mode_expected=lcmt_panda_status.CONTROL_MODE_VELOCITY),
     "control_mode_expected 2"),
    (dict(num_joint_position=6, joint_position=list(PANDA_START[:6])), "num_joint_position 6"),
])
def test_panda_refuses_a_command_it_cannot_execute(url, fields, message):
    with SimArm(url, driver="panda") as arm:
        arm.listener.wait(1)
        arm.send(PANDA_START, **fields)
        code, stderr = arm.exit()
    assert code == 1 and message in stderr, (code, stderr)


@pytest.mark.parametrize("arguments, message", [
    (["--period", "abc"], "argument --period: 'abc' is not a number"),
    (["--push-at", "1", "--push-force", "1,2"], "argument --push-force: '1,2' is not 3"),
    (["--push-at", "1", "--push-force", "1,2,3", "--push-link", "hand"],
     "--push-link: 'hand' is not a link"),
    (["--initial", "0,0,0,0,0,0,4"], "--initial: joint 7 at 4 rad is outside"),
    (["--driver", "panda", "--start-guard", "1"], "--start-guard applies to --driver iiwa"),
])
def test_wrong_options_are_named(arguments, message):
    result = subprocess.run([sys.executable, SIM_ARM, *arguments], capture_output=True,
                            text=True, timeout=30)
    assert result.returncode == 2 and message in result.stderr, result.stderr
