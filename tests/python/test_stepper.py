"""aldmp.Stepper: the real-time stepper from Python, against aldmp.rollout and the state machine."""
import inspect

import numpy as np
import pytest

import aldmp
from conftest import curve2d


@pytest.fixture(scope="module")
def primitive():
    t, Y = curve2d()
    return aldmp.fit(t, Y, basis=20, name="curve2d")


def test_keywords_are_the_stepper_options(primitive):
    parameters = inspect.signature(aldmp.Stepper.__init__).parameters
    for name in ("period", "integrator", "erk_order", "acceleration", "start_ramp_time",
                 "speed_ramp_time", "goal_time_constant", "finish_tolerance", "velocity_bound",
                 "acceleration_bound", "blend_min_time", "acceleration_blend_time"):
        assert name in parameters, name
    stepper = aldmp.Stepper(primitive, period=2e-3, integrator="cvode", erk_order=3)
    assert (stepper.options.period, stepper.options.integrator, stepper.options.erk_order) == \
        (2e-3, "cvode", 3)
    with pytest.raises(TypeError, match="unexpected keyword argument 'rate'"):
        aldmp.Stepper(primitive, rate=1000)
    with pytest.raises(aldmp.Error, match="integrator: 'rk4' is not erk or cvode"):
        aldmp.Stepper(primitive, integrator="rk4")
    with pytest.raises(aldmp.Error):
        aldmp.Stepper(primitive, period=-1.0)


def test_steps_equal_the_rollout(primitive):
    trajectory = aldmp.rollout(primitive)
    stepper = aldmp.Stepper(primitive)
    assert stepper.state == "idle"
    stepper.start()
    out = stepper.make_setpoint()
    positions = [primitive.start.copy()]
    for _ in range(len(trajectory) - 1):
        assert stepper.step(out) is out
        positions.append(out.position.copy())
    np.testing.assert_array_equal(np.array(positions), trajectory.position)
    assert out.state == "finished" and trajectory.finished
    assert out.tick == len(trajectory) - 1
    assert out.time == pytest.approx(trajectory.t[-1], abs=1e-12)
    assert not out.position.flags.writeable


def test_commands(primitive):
    stepper = aldmp.Stepper(primitive)
    with pytest.raises(aldmp.CommandRejected, match="pause: not applicable in this state .the stepper is idle"):
        stepper.pause()
    stepper.start(goal=primitive.goal + 0.01)
    out = stepper.make_setpoint()
    for _ in range(300):
        stepper.step(out)
    assert out.state == "running"
    stepper.set_speed_scale(0.5)
    stepper.set_goal(primitive.goal)
    stepper.pause()
    for _ in range(600):
        stepper.step(out)
    assert out.state == "paused"
    paused_at = out.position.copy()
    stepper.step(out)
    np.testing.assert_allclose(out.position, paused_at, atol=1e-12)
    stepper.resume()
    stepper.seek_phase(0.5)
    stepper.seek_arc_length(0.2 * primitive.length)
    stepper.set_speed_cap(2.0)
    stepper.reset_state(out.position, out.velocity)
    for _ in range(50):
        stepper.step(out)
    assert out.state == "running"
    stepper.stop()
    for _ in range(1000):
        stepper.step(out)
    assert out.state == "idle"
    stepper.hold(primitive.start)
    assert stepper.state == "idle"
    assert stepper.time == pytest.approx(out.time + 0.0, abs=1e-9)
    assert stepper.peak_velocity.shape == (2,) and stepper.velocity_bound.shape == (2,)
    assert stepper.solver_errors == 0


def test_command_errors(primitive):
    stepper = aldmp.Stepper(primitive)
    stepper.start()
    with pytest.raises(aldmp.CommandRejected, match="seek_phase: out of range"):
        stepper.seek_phase(1.5)
    with pytest.raises(aldmp.CommandRejected, match="set_goal: non-finite value"):
        stepper.set_goal([np.nan, 0.0])
    with pytest.raises(aldmp.CommandRejected, match="set_speed_scale: out of range"):
        stepper.set_speed_scale(-1.0)
    with pytest.raises(aldmp.Error, match="set_goal: goal: expected 2 values, got 3"):
        stepper.set_goal([0.0, 0.0, 0.0])
    with pytest.raises(aldmp.Error, match="start: goal: expected a 1-D array"):
        stepper.start(goal=[[0.0, 0.0]])
    assert issubclass(aldmp.CommandRejected, aldmp.Error)


def test_step_into_a_foreign_setpoint(primitive):
    t = np.linspace(0, 1, 101)
    other = aldmp.fit(t, np.column_stack([t, t**2, t**3]), basis=8)
    stepper = aldmp.Stepper(primitive)
    with pytest.raises(aldmp.StepFailed, match="wrong sizes"):
        stepper.step(aldmp.Stepper(other).make_setpoint())
    fresh = stepper.step()  # a new setpoint each call
    assert fresh.position.shape == (2,) and fresh.tick == 1


def test_setpoint_fields_and_bounds(primitive):
    stepper = aldmp.Stepper(primitive, velocity_bound=[2.0, 3.0], acceleration_bound=[20.0, 30.0])
    np.testing.assert_array_equal(stepper.velocity_bound, [2.0, 3.0])
    np.testing.assert_array_equal(stepper.acceleration_bound, [20.0, 30.0])
    np.testing.assert_array_equal(stepper.options.velocity_bound, [2.0, 3.0])
    assert aldmp.Stepper(primitive).options.velocity_bound is None
    assert stepper.primitive == primitive
    stepper.start()
    out = stepper.make_setpoint()
    for _ in range(1000):
        stepper.step(out)
    assert 0.0 < out.phase < 1.0 and 0.0 < out.arc_length < primitive.length
    assert out.arc_speed > 0 and out.speed_scale == pytest.approx(1.0)
    assert out.speed_scale_rate == pytest.approx(0.0, abs=1e-9)
    assert out.time == pytest.approx(1.0, abs=1e-9)
    with pytest.raises(aldmp.Error, match="velocity_bound: expected a 1-D array"):
        aldmp.Stepper(primitive, velocity_bound=[[1.0, 1.0]])
    with pytest.raises(aldmp.Error):
        aldmp.Stepper(primitive, velocity_bound=[1.0, 1.0, 1.0])  # 0 or dofs values
