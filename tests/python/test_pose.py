"""Pose primitives from Python (issue 15): fit_pose, files, rollout, assessment, and
aldmp.Client receiving lcmt_pose_setpoint from the real aldmpd over tcpq (as test_client.py).

Recordings: examples/poses/*.csv (examples/poses/generate.py).
"""
import os
import pickle
import subprocess

import numpy as np
import pytest

import aldmp
from conftest import REPO
from test_client import LCM_JAR, free_port, stop, wait_for_port

POSES = os.path.join(REPO, "examples", "poses")


def recording(name):
    return aldmp.read_pose_csv(os.path.join(POSES, name + ".csv"))


def angle(q1, q2):
    """Rotation angle between unit quaternions (rows, w x y z), sign-blind; 4 atan2(|a - b|, |a + b|)
    is accurate near 0, where 2 acos(|a.b|) loses half the digits."""
    a, b = np.atleast_2d(q1), np.atleast_2d(q2)
    b = b * np.where(np.sum(a * b, axis=1) < 0.0, -1.0, 1.0)[:, None]
    return 4.0 * np.arctan2(np.linalg.norm(a - b, axis=1), np.linalg.norm(a + b, axis=1))


def test_read_pose_csv_makes_signs_continuous_and_unit():
    t, P, Q = recording("reach_flips")
    assert P.shape == (len(t), 3) and Q.shape == (len(t), 4)
    assert np.max(np.abs(np.linalg.norm(Q, axis=1) - 1.0)) <= 1e-12
    assert np.all(np.sum(Q[1:] * Q[:-1], axis=1) > 0.0), "no sign flip left"
    t0, P0, Q0 = recording("reach")
    assert np.max(angle(Q, Q0)) <= 1e-9, "the same rotations as the unflipped recording"


# Measured (N = 30): spatial max 8 um / 3e-5 rad (reach), 6 um / 2e-5 rad (turn180), 0 / 1e-11 rad
# (spin); temporal max below 3e-4 rad; the end pose within 2e-8 m and 2e-7 rad.
@pytest.mark.parametrize("name, position_tolerance, angle_tolerance", [
    ("reach", 5e-5, 2e-4), ("turn180", 5e-5, 2e-4), ("spin", 5e-5, 2e-4),
])
def test_fit_and_rollout_reproduce_the_recording(name, position_tolerance, angle_tolerance):
    t, P, Q = recording(name)
    p = aldmp.fit_pose(t, P, Q, basis=30, name=name)
    assert isinstance(p, aldmp.PosePrimitive) and p.name == name and p.kind == "al-dmp"
    assert p.weights.shape == (6, 30)
    assert p.length > 0.0, "a pure rotation is a path too"
    r = aldmp.rollout(p)
    assert isinstance(r, aldmp.PoseTrajectory) and r.finished
    assert r.orientation.shape == (len(r.t), 4)
    assert np.max(np.abs(np.linalg.norm(r.orientation, axis=1) - 1.0)) <= 1e-12
    assert np.all(np.sum(r.orientation[1:] * r.orientation[:-1], axis=1) >= 0.0)
    assert np.all(np.isfinite(r.angular_velocity)) and np.all(np.isfinite(r.linear_acceleration))
    # The end pose is the recording's last one.
    assert np.linalg.norm(r.position[-1] - P[-1]) <= position_tolerance
    assert angle(r.orientation[-1], Q[-1])[0] <= angle_tolerance
    errors = aldmp.assess_pose(p, t, P, Q)
    assert errors["position_spatial_max"] <= position_tolerance, errors
    assert errors["angle_spatial_max"] <= angle_tolerance, errors
    assert errors["angle_temporal_max"] <= 1e-3, errors
    assert errors["length"] > 0.0


def test_files_pickles_and_load_tell_the_kinds_apart(tmp_path):
    t, P, Q = recording("turn180")
    p = aldmp.fit_pose(t, P, Q, basis=20, name="turn")
    path = str(tmp_path / "turn.yaml")
    p.save(path)
    assert aldmp.load_pose(path) == p
    loaded = aldmp.load(path)
    assert isinstance(loaded, aldmp.PosePrimitive) and loaded == p
    assert pickle.loads(pickle.dumps(p)) == p
    from conftest import curve2d
    tj, Y = curve2d()
    joint = aldmp.fit(tj, Y, name="curve2d")
    joint.save(str(tmp_path / "curve2d.yaml"))
    assert isinstance(aldmp.load(str(tmp_path / "curve2d.yaml")), aldmp.Primitive)


def test_rollout_to_a_new_goal_and_bad_input():
    t, P, Q = recording("reach")
    p = aldmp.fit_pose(t, P, Q, basis=20)
    goal_q = np.array([0.0, 0.0, 0.0, 1.0])
    r = aldmp.rollout(p, goal_position=P[-1] + [0.05, 0.0, -0.05], goal_orientation=goal_q)
    assert np.linalg.norm(r.position[-1] - (P[-1] + [0.05, 0.0, -0.05])) <= 1e-3
    assert angle(r.orientation[-1], goal_q)[0] <= 1e-3
    with pytest.raises(aldmp.Error, match=r"orientations\[5\]: \|q\| = 2"):
        bad = Q.copy()
        bad[5] *= 2.0
        aldmp.fit_pose(t, P, bad)
    with pytest.raises(aldmp.Error, match="positions: expected K x 3"):
        aldmp.fit_pose(t, P[:, :2], Q)
    with pytest.raises(TypeError, match="unexpected keyword argument 'basis_count'"):
        aldmp.fit_pose(t, P, Q, basis_count=3)


CONFIG = """status_rate: 50
max_catch_up_ticks: 1000
realtime: {scheduling: other, lock_memory: false}
frame_id: base
child_frame_id: tool0
pose_limits: {linear_velocity: 0.5, angular_velocity: 2.0}
"""


def test_client_receives_pose_setpoints_from_aldmpd(aldmpd, tmp_path):
    t, P, Q = recording("reach")
    p = aldmp.fit_pose(t, P, Q, name="reach")
    p.save(str(tmp_path / "reach.yaml"))
    (tmp_path / "aldmpd.yaml").write_text(CONFIG)
    port = free_port()
    url = f"tcpq://127.0.0.1:{port}"
    hub = subprocess.Popen(["java", "-cp", LCM_JAR, "lcm.lcm.TCPService", str(port)],
                           stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    processes = [hub]
    try:
        wait_for_port(port, hub)
        log = open(tmp_path / "aldmpd.log", "w")
        processes.append(subprocess.Popen(
            [aldmpd, "--config", str(tmp_path / "aldmpd.yaml"), "--primitive",
             str(tmp_path / "reach.yaml"), "--lcm-url", url], stdout=log, stderr=log))
        with aldmp.Client(url, timeout=5.0) as client:
            client.status(timeout=10.0)
            first = next(client.pose_setpoints(timeout=5.0))
            assert first.frame_id == "base" and first.child_frame_id == "tool0"
            assert first.state == aldmp.lcmt_setpoint.IDLE
            ack = client.start_pose("reach")
            assert ack.accepted, ack.reason
            goal_q = [np.cos(0.3), 0.0, 0.0, np.sin(0.3)]
            ack = client.set_pose_goal(P[-1] + [0.0, 0.05, 0.0], goal_q)
            assert ack.accepted, ack.reason
            refused = client.set_pose_goal(P[-1], [0.0, 0.0, 0.0, 0.0])
            assert not refused.accepted and "|q| = 0" in refused.reason
            received = []
            for message in client.pose_setpoints(timeout=5.0):
                received.append(message)
                if message.state == aldmp.lcmt_setpoint.FINISHED:
                    break
        q = np.array([m.orientation for m in received])
        assert np.max(np.abs(np.linalg.norm(q, axis=1) - 1.0)) <= 1e-12
        speeds = np.linalg.norm([m.linear_velocity for m in received], axis=1)
        assert np.max(speeds) <= 0.5 * (1 + 1e-6)
        assert np.linalg.norm(np.array(received[-1].position) - (P[-1] + [0.0, 0.05, 0.0])) <= 1e-3
        assert angle(q[-1], np.array(goal_q))[0] <= 2e-3
    finally:
        for process in reversed(processes):
            stop(process)
