"""aldmp.Client against the real aldmpd, over LCM's TCP transport (tcpq) on 127.0.0.1.

tcpq needs LCM's hub (lcm.lcm.TCPService from the lcm wheel's lcm.jar) and sends nothing but
loopback TCP: no multicast, no network namespace needed by this test process itself.
"""
import contextlib
import os
import signal
import socket
import subprocess
import time

import lcm
import numpy as np
import pytest

import aldmp
import aldmp.client
from aldmp.lcmt_phase_command import lcmt_phase_command
from conftest import curve2d

LCM_JAR = os.path.join(os.path.dirname(os.path.dirname(lcm.__file__)), "share", "java", "lcm.jar")
CONFIG = """status_rate: 50
max_catch_up_ticks: 1000
realtime: {scheduling: other, lock_memory: false}
"""


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait_for_port(port, process, seconds=20.0):
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        if process.poll() is not None:
            pytest.fail(f"LCM's TCPService exited with {process.returncode}")
        try:
            socket.create_connection(("127.0.0.1", port), timeout=0.2).close()
            return
        except OSError:
            time.sleep(0.1)
    pytest.fail(f"LCM's TCPService did not listen on port {port} within {seconds} s")


def stop(process):
    if process.poll() is None:
        process.send_signal(signal.SIGTERM)
        try:
            process.wait(10)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait()


@contextlib.contextmanager
def serving(aldmpd, folder, arguments=()):
    """curve2d fitted into `folder`, LCM's hub on a free port and aldmpd on it (with
    `arguments`): yields (url, primitive); both processes stop at the end."""
    t, Y = curve2d()
    primitive = aldmp.fit(t, Y, name="curve2d")
    primitive.save(str(folder / "curve2d.yaml"))
    (folder / "aldmpd.yaml").write_text(CONFIG)
    port = free_port()
    url = f"tcpq://127.0.0.1:{port}"
    hub = subprocess.Popen(["java", "-cp", LCM_JAR, "lcm.lcm.TCPService", str(port)],
                           stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    processes = [hub]
    try:
        wait_for_port(port, hub)
        log = open(folder / "aldmpd.log", "w")
        processes.append(subprocess.Popen(
            [aldmpd, "--config", str(folder / "aldmpd.yaml"), "--primitive",
             str(folder / "curve2d.yaml"), "--lcm-url", url, *arguments],
            stdout=log, stderr=log))
        yield url, primitive
    finally:
        for process in reversed(processes):
            stop(process)


@pytest.fixture(scope="module")
def daemon(aldmpd, tmp_path_factory):
    folder = tmp_path_factory.mktemp("aldmpd")
    with serving(aldmpd, folder) as (url, primitive):
        yield url, primitive, folder


def test_commands_acks_setpoints_and_statuses(daemon):
    url, primitive, folder = daemon
    with aldmp.Client(url=url, timeout=5.0) as client:
        status = client.status(timeout=20.0)  # the daemon is up and subscribed
        assert list(status.primitives) == ["curve2d"]
        assert status.state == aldmp.lcmt_setpoint.IDLE and status.num_dofs == 2
        assert 0 < client.sender < 2**63

        setpoints = client.setpoints(timeout=5.0)
        held = next(setpoints)  # subscribed: the hub forwards every setpoint from here on
        np.testing.assert_array_equal(held.position, primitive.start)
        ack = client.start("curve2d")
        assert ack.accepted, ack.reason
        assert (ack.sender, ack.sequence, ack.command) == (client.sender, 1, "start curve2d")
        # The setpoints after the acknowledged tick: consecutive ticks, on the primitive's path,
        # and continuous (trapezoid rule within a tolerance of the period's curvature terms).
        path = aldmp.evaluate_path(primitive, samples=4001).position
        motion = []
        for setpoint in setpoints:
            if setpoint.tick > ack.tick:
                assert setpoint.sequence == 1 and setpoint.primitive == "curve2d"
                assert setpoint.state == aldmp.lcmt_setpoint.RUNNING
                motion.append(setpoint)
            if len(motion) == 500:
                break
        # The client loses none: every gap is a tick the daemon itself skipped (late wake-ups
        # on a loaded machine; lcmt_setpoint: "a gap = ticks skipped"), which it counts.
        ticks = np.array([s.tick for s in motion])
        gaps = np.diff(ticks)
        assert (gaps >= 1).all()
        assert (gaps - 1).sum() <= client.status().skipped_ticks
        position = np.array([s.position for s in motion])
        velocity = np.array([s.velocity for s in motion])
        distance = np.linalg.norm(position[:, None, :] - path[None, ::4, :], axis=2).min(axis=1)
        assert distance.max() < 2e-3 * primitive.length
        consecutive = gaps == 1
        trapezoid = position[1:] - position[:-1] - 0.5e-3 * (velocity[1:] + velocity[:-1])
        assert np.abs(trapezoid[consecutive]).max() < 1e-6
        assert np.linalg.norm(position[-1] - primitive.start) > 0.01 * primitive.length

        for command, expected in [(client.pause, "pause"), (client.resume, "resume")]:
            ack = command()
            assert ack.accepted and ack.command == expected, ack.reason
        ack = client.set_speed_scale(0.5)
        assert ack.accepted and ack.command.startswith("speed"), ack.reason
        assert client.seek_phase(0.6).accepted
        assert client.seek_arc_length(0.1 * primitive.length).accepted
        assert client.set_goal(primitive.goal + 0.01).accepted
        client.heartbeat()
        assert client.sequence == 7

        rejected = client.set_speed_scale(-1.0)
        assert not rejected.accepted and rejected.reason and rejected.code != 0
        unknown = client.start("no_such_primitive")
        assert not unknown.accepted and "no_such_primitive" in unknown.reason

        assert client.stop().accepted
        running = [s for s in client.statuses(timeout=5.0, count=10)]
        assert all(s.primitive == "curve2d" for s in running)


def test_no_daemon_on_these_channels_times_out(daemon):
    url, _, _ = daemon
    with aldmp.Client(url=url, channel_prefix="NOBODY_", timeout=0.5) as client:
        with pytest.raises(TimeoutError, match="no status came from aldmpd on NOBODY_ALDMP_STATUS"):
            client.pause()
        with pytest.raises(TimeoutError, match="no setpoint"):
            next(client.setpoints(timeout=0.3))
    with pytest.raises(ValueError, match="goal: nan is not finite"):
        aldmp.Client(url=url).set_goal([float("nan"), 0.0])


@pytest.fixture(scope="module")
def signed_daemon(aldmpd, aldmp_cli, tmp_path_factory):
    """aldmpd with a key (aldmp keygen), on a hub of its own."""
    folder = tmp_path_factory.mktemp("aldmpd_auth")
    key = folder / "aldmp.key"
    subprocess.run([aldmp_cli, "keygen", "-o", str(key)], check=True, capture_output=True)
    with serving(aldmpd, folder, ["--auth-key", str(key)]) as (url, _):
        yield url, key, folder


def test_a_key_signs_every_command_and_a_replay_is_refused(signed_daemon, monkeypatch):
    url, key, folder = signed_daemon
    monkeypatch.delenv("ALDMP_AUTH_KEY_FILE", raising=False)
    with aldmp.Client(url=url, timeout=10.0) as unsigned:
        assert unsigned.status().auth_enabled  # aldmpd is up (over tcpq: it listens)
        assert unsigned.session is not None and unsigned.session != 0
        ack = unsigned.start("curve2d")
        assert not ack.accepted
        assert "not authenticated: a MAC is needed" in ack.reason
    with aldmp.Client(url=url, timeout=10.0, auth_key_file=str(key)) as client:
        ack = client.start("curve2d")
        assert ack.accepted, ack.reason
        client.heartbeat()
        assert client.set_speed_scale(0.5).accepted
        # The bytes of a signed command, sent twice: the second is a replay.
        message = lcmt_phase_command()
        message.action = lcmt_phase_command.SPEED
        message.value = 0.7
        client._stamp(message)
        message.mac = bytes(aldmp.client.MAC_BYTES)
        data = aldmp.client.sign(message.encode(), client.session,
                                 *aldmp.client.load_auth_key(str(key)))
        client.lcm.publish(client.channels["phase"], data)
        assert client._wait_ack(message.sequence, None).accepted
        client.lcm.publish(client.channels["phase"], data)
        replayed = client._wait_ack(message.sequence, None)
        assert not replayed.accepted
        assert "replayed" in replayed.reason
        assert client.stop().accepted
        status = client.status(timeout=5.0)
        assert status.auth_no_mac == 1 and status.auth_sequence == 1
    monkeypatch.setenv("ALDMP_AUTH_KEY_FILE", str(key))
    with aldmp.Client(url=url, timeout=10.0) as from_environment:
        assert from_environment.start("curve2d").accepted
        assert from_environment.stop().accepted


def test_a_key_file_others_can_read_is_refused(signed_daemon, tmp_path):
    _, key, _ = signed_daemon
    shared = tmp_path / "shared.key"
    shared.write_bytes(key.read_bytes())
    os.chmod(shared, 0o644)
    with pytest.raises(ValueError, match="readable or writable by group or others"):
        aldmp.Client(auth_key_file=str(shared))
    os.chmod(shared, 0o600)
    shared.write_text("1 abc\n")
    with pytest.raises(ValueError, match="shared.key:1: the key must be 64 hex digits"):
        aldmp.Client(auth_key_file=str(shared))
