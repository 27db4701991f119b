"""aldmp.rollout, aldmp.assess and aldmp.evaluate_path."""
import numpy as np
import pytest

import aldmp
from conftest import curve2d


@pytest.fixture(scope="module")
def fitted():
    t, Y = curve2d()
    return t, Y, aldmp.fit(t, Y, basis=30)


def test_rollout_arrays(fitted):
    t, Y, p = fitted
    r = aldmp.rollout(p)
    n = len(r)
    assert r.t.shape == r.phase.shape == r.s.shape == r.sdot.shape == (n,)
    assert r.position.shape == r.velocity.shape == r.acceleration.shape == (n, 2)
    assert not r.position.flags.writeable
    np.testing.assert_allclose(np.diff(r.t), 1e-3, rtol=1e-9)
    np.testing.assert_array_equal(r.position[0], p.start)
    assert r.finished
    assert np.linalg.norm(r.position[-1] - p.goal) < 1e-6 * p.length * 10
    assert r.path_end_time == pytest.approx(p.duration, rel=0.02)
    assert r.s[-1] == pytest.approx(p.length, rel=1e-3)


def test_rollout_options(fitted):
    t, Y, p = fitted
    fast = aldmp.rollout(p, speed_scale=2.0)
    assert fast.path_end_time == pytest.approx(aldmp.rollout(p).path_end_time / 2, rel=0.02)
    goal = p.goal + np.array([0.05, -0.05])
    moved = aldmp.rollout(p, goal=goal, period=2e-3, max_time=5.0)
    np.testing.assert_allclose(moved.position[-1], goal, atol=1e-5)
    np.testing.assert_allclose(np.diff(moved.t), 2e-3, rtol=1e-9)
    short = aldmp.rollout(p, max_time=0.5)
    assert short.t[-1] == pytest.approx(0.5, abs=1e-9) and not short.finished
    with pytest.raises(TypeError, match="'stepper'"):
        aldmp.rollout(p, stepper=None)
    with pytest.raises(aldmp.Error):
        aldmp.rollout(p, goal=[1.0, 2.0, 3.0])


def test_assess_matches_the_demonstration(fitted):
    t, Y, p = fitted
    r = aldmp.assess(p, t, Y)
    length = np.linalg.norm(np.diff(Y, axis=0), axis=1).sum()
    assert r.length == pytest.approx(length, rel=1e-9)
    assert r.spatial_rms < 0.01 * length
    assert r.temporal_rms < 0.05 * length
    assert abs(r.duration_error) < 0.1 * p.duration


def test_evaluate_path(fitted):
    t, Y, p = fitted
    path = aldmp.evaluate_path(p, samples=201)
    assert path.position.shape == (201, 2) and path.tangent.shape == (201, 2)
    np.testing.assert_allclose(path.arc_length[[0, -1]], [0.0, p.length])
    np.testing.assert_allclose(path.position[-1], p.goal, atol=0.01 * p.length)
    with pytest.raises(aldmp.Error):
        aldmp.evaluate_path(p, samples=1)
    dmp = aldmp.fit(t, Y, kind="dmp", basis=10)
    with pytest.raises(aldmp.Error):
        aldmp.evaluate_path(dmp)


def test_similarity_turns_and_scales_the_shape_to_a_new_goal():
    """The default scaling (docs/design.md, "Spatial scaling"): the issue's reach rolled out to a
    goal turned by 90 degrees and 1.5 times as far is its own rollout turned and scaled, with the
    same schedule; its arc length scales with it; a goal at the start is translated only."""
    t = np.linspace(0.0, 1.0, 1001)
    p = t ** 3 * (10 - 15 * t + 6 * t ** 2)
    Y = np.column_stack([p, 0.3 * np.sin(np.pi * p)])
    primitive = aldmp.fit(t, Y)
    assert primitive.scaling == "similarity"
    own = aldmp.rollout(primitive)
    run = aldmp.rollout(primitive, goal=[0.0, 1.5])
    assert run.scaling_note == "exact"
    assert abs(run.length_ratio - 1.5) < 1e-12
    turned = 1.5 * np.array([[0.0, -1.0], [1.0, 0.0]])
    expected = own.position @ turned.T
    n = min(len(own), len(run))
    assert np.max(np.linalg.norm(run.position[:n] - expected[:n], axis=1)) < 1e-6
    assert abs(run.path_end_time - own.path_end_time) < 1.5e-3
    assert abs(run.s[-1] - 1.5 * own.s[-1]) < 1e-6 * own.s[-1]
    home = aldmp.rollout(primitive, goal=[0.0, 0.0])
    assert home.scaling_note == "small-offset" and home.length_ratio == 1.0
