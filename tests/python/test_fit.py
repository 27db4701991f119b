"""aldmp.fit and aldmp.Primitive: keywords, read-only views, files, errors."""
import inspect
import pickle

import numpy as np
import pytest

import aldmp
from conftest import curve2d, seven_dof


def test_fit_keywords_are_the_fit_options():
    parameters = inspect.signature(aldmp.fit).parameters
    assert list(parameters)[:2] == ["t", "Y"]
    for name in ("kind", "basis", "alpha_z", "beta_z", "alpha_x", "scaling", "min_arc_step",
                 "smoothing", "metric", "timing", "timing_basis", "name"):
        assert name in parameters, name
        assert name in aldmp.fit.__doc__
    assert parameters["basis"].default == 30 and parameters["kind"].default == "al-dmp"
    assert parameters["timing"].default == "time-phase"


def test_fit_al_dmp_fields():
    t, Y = curve2d()
    p = aldmp.fit(t, Y, basis=25, name="curve")
    assert (p.name, p.kind, p.dofs, p.basis_count, p.scaling) == ("curve", "al-dmp", 2, 25, "similarity")
    assert p.weights.shape == (2, 25)
    # The timing basis has its own count: automatic, at least 30 (FitOptions.timing_basis).
    n_t = p.timing_basis_count
    assert n_t >= 30
    assert p.speed_weights.shape == (n_t,) and p.accel_weights.shape == (n_t,)
    assert aldmp.fit(t, Y, basis=25, timing_basis=40).speed_weights.shape == (40,)
    np.testing.assert_array_equal(p.start, Y[0])
    np.testing.assert_array_equal(p.goal, Y[-1])
    # The demonstration's duration and its Euclidean path length (metric all ones).
    assert p.duration == pytest.approx(t[-1] - t[0], rel=1e-12)
    polyline = np.linalg.norm(np.diff(Y, axis=0), axis=1).sum()
    assert p.length == pytest.approx(polyline, rel=1e-3)
    assert p.end_phase == pytest.approx(np.exp(-p.alpha_x), rel=1e-15)


def test_primitive_arrays_are_read_only_views():
    t, Y = curve2d()
    p = aldmp.fit(t, Y, basis=10)
    w = p.weights
    assert not w.flags.writeable
    with pytest.raises(ValueError):
        w[0, 0] = 1.0
    # A view of the primitive's own storage (no copy): two reads share memory.
    assert np.shares_memory(p.weights, p.weights)
    assert w.base is not None
    del p
    assert np.isfinite(w).all()  # the view keeps the primitive alive


def test_every_keyword_reaches_the_library():
    t, Y = curve2d()
    p = aldmp.fit(t, Y, kind="dmp", basis=12, alpha_z=40.0, beta_z=10.0, alpha_x=3.0,
                  scaling="goal-offset", name="d")
    assert (p.kind, p.basis_count, p.alpha_z, p.beta_z, p.alpha_x, p.scaling) == \
        ("dmp", 12, 40.0, 10.0, 3.0, "goal-offset")
    metric = aldmp.fit(t, Y, basis=12, metric=[4.0, 1.0], min_arc_step=1e-4, smoothing=0.01)
    np.testing.assert_array_equal(metric.metric, [4.0, 1.0])
    assert metric.length != aldmp.fit(t, Y, basis=12).length


def test_timing_keyword():
    t, Y = curve2d()
    default = aldmp.fit(t, Y, basis=12)
    paper = aldmp.fit(t, Y, basis=12, timing="arc-phase")
    assert (default.timing, paper.timing) == ("time-phase", "arc-phase")
    # The timing changes the speed profile, never the shape weights.
    np.testing.assert_array_equal(default.weights, paper.weights)
    assert not np.array_equal(default.speed_weights, paper.speed_weights)
    with pytest.raises(aldmp.Error, match="timing: 'fast' is not time-phase or arc-phase"):
        aldmp.fit(t, Y, timing="fast")


def test_option_errors():
    t, Y = curve2d()
    with pytest.raises(TypeError, match="unexpected keyword argument 'basis_count'"):
        aldmp.fit(t, Y, basis_count=10)
    with pytest.raises(aldmp.Error, match="kind: 'spline' is not al-dmp or dmp"):
        aldmp.fit(t, Y, kind="spline")
    with pytest.raises(aldmp.Error, match="scaling: 'big'"):
        aldmp.fit(t, Y, scaling="big")
    with pytest.raises(aldmp.Error, match="metric: expected 2 values|metric"):
        aldmp.fit(t, Y, metric=[1.0, 2.0, 3.0])


@pytest.mark.parametrize("t_shape, y_shape, message", [
    ((100,), (100,), r"Y: expected a 2-D array \(samples x dofs\), got shape \(100,\)"),
    ((100,), (99, 2), "Y: 99 rows, but there are 100 time stamps"),
    ((100, 1), (100, 2), r"t: expected a 1-D array, got shape \(100, 1\)"),
    ((100,), (100, 2, 1), "Y: expected a 2-D array"),
])
def test_wrong_shapes(t_shape, y_shape, message):
    t = np.linspace(0, 1, 100).reshape(t_shape)
    Y = np.linspace(0, 1, int(np.prod(y_shape))).reshape(y_shape)
    with pytest.raises(aldmp.Error, match=message):
        aldmp.fit(t, Y)


def test_nan_and_time_errors_carry_the_library_message():
    t, Y = curve2d()
    bad = Y.copy()
    bad[7, 1] = np.nan
    with pytest.raises(aldmp.Error, match="sample 7, degree of freedom 1: value nan is not finite"):
        aldmp.fit(t, bad)
    backwards = t.copy()
    backwards[5] = backwards[4]
    with pytest.raises(aldmp.Error, match="sample 5: time"):
        aldmp.fit(backwards, Y)
    with pytest.raises(aldmp.Error, match="not an array of numbers"):
        aldmp.fit(t, [["a", "b"]] * len(t))
    with pytest.raises(aldmp.Error):  # zero path length
        aldmp.fit(t, np.ones_like(Y))
    assert issubclass(aldmp.Error, ValueError)


def test_inputs_of_any_layout_and_type():
    t, Y = curve2d()
    reference = aldmp.fit(t, Y, basis=10)
    fortran = np.asfortranarray(Y)
    strided = np.repeat(Y, 2, axis=1)[:, ::2]
    assert aldmp.fit(t, fortran, basis=10) == reference
    assert aldmp.fit(t, strided, basis=10) == reference
    assert aldmp.fit(list(t), Y.tolist(), basis=10) == reference


def test_save_load_yaml_pickle(tmp_path):
    t, Y = seven_dof(2.0)
    p = aldmp.fit(t, Y, basis=20, name="arm")
    path = tmp_path / "arm.yaml"
    p.save(str(path))
    loaded = aldmp.load(str(path))
    assert loaded == p
    assert path.read_text() == p.to_yaml()
    assert aldmp.from_yaml(p.to_yaml()) == p
    assert pickle.loads(pickle.dumps(p)) == p
    with pytest.raises(aldmp.Error, match="missing.yaml"):
        aldmp.load(str(tmp_path / "missing.yaml"))
    with pytest.raises(aldmp.Error, match="<string>"):
        aldmp.from_yaml("format: aldmp-primitive/1\n")


def test_evaluations_and_plausibility():
    t, Y = curve2d()
    p = aldmp.fit(t, Y, basis=20)
    assert p.forcing_weights_at(0.5).shape == (2,)
    assert p.executed_speed_at(0.5) > 0
    assert np.isfinite(p.acceleration_at(0.5)) and np.isfinite(p.speed_at(0.5))
    p.check_plausible()


def test_read_csv_and_smooth():
    demo = aldmp.read_csv(f"{__import__('conftest').DATA}/curve2d.csv")
    t, Y = curve2d()
    np.testing.assert_array_equal(demo.time, t)
    np.testing.assert_array_equal(demo.positions, Y)
    assert demo.names == ["q1", "q2"]
    smoothed = aldmp.smooth(t, Y, 0.01)
    assert smoothed.shape == Y.shape and smoothed.flags.writeable
    assert np.abs(smoothed - Y).max() < 1e-2
    with pytest.raises(aldmp.Error, match="nothing.csv: cannot open"):
        aldmp.read_csv("nothing.csv")
