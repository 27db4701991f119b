"""aldmp: arc-length dynamic movement primitives (Ude et al., IROS 2016) over the real-time C++ core.

The same library as the daemon aldmpd and the `aldmp` CLI, from Python with NumPy:

    import aldmp
    p = aldmp.fit(t, Y, basis=30)            # Y: samples x dofs; every FitOptions field a keyword
    p.weights                                # dofs x N, a read-only view of the primitive
    p.save("curve.yaml"); aldmp.load("curve.yaml")
    trajectory = aldmp.rollout(p)            # .t .phase .s .sdot .position .velocity .acceleration
    stepper = aldmp.Stepper(p, period=1e-3)  # the real-time stepper, one period per step()
    stepper.start(); out = stepper.make_setpoint(); stepper.step(out)

Errors of the library (bad input, files) raise aldmp.Error (a ValueError) with the library's
message; commands a Stepper does not accept raise aldmp.CommandRejected. docs/python.md has
the whole tour; aldmp.Client talks to a running aldmpd over LCM.
"""
import inspect as _inspect

import numpy as _np

from . import _core
from ._core import (  # noqa: F401
    CommandRejected,
    Demonstration,
    Error,
    FitOptions,
    GeneralizerOptions,
    LibraryEntry,
    PathSamples,
    PoseFitOptions,
    PosePrimitive,
    PoseSetpoint,
    PoseStepper,
    PoseTrajectory,
    Primitive,
    Reproduction,
    RolloutOptions,
    Setpoint,
    StepFailed,
    StepperOptions,
    Trajectory,
    evaluate_path,
    from_yaml,
    load_any,
    load_library,
    load_pose,
    read_csv,
    read_pose_csv,
    save_library,
    smooth,
)

# The LCM types of aldmpd (lcmtypes/*.lcm, by lcm-gen --python), as lcm-gen's own package
# exports them: `from aldmp import lcmt_setpoint` is the class.
from .lcmt_ack import lcmt_ack  # noqa: E402,F401
from .lcmt_phase_command import lcmt_phase_command  # noqa: E402,F401
from .lcmt_pose_setpoint import lcmt_pose_setpoint  # noqa: E402,F401
from .lcmt_pose_target import lcmt_pose_target  # noqa: E402,F401
from .lcmt_robot_state import lcmt_robot_state  # noqa: E402,F401
from .lcmt_setpoint import lcmt_setpoint  # noqa: E402,F401
from .lcmt_status import lcmt_status  # noqa: E402,F401
from .lcmt_target_command import lcmt_target_command  # noqa: E402,F401

__version__ = _core.__version__

__all__ = [
    "Client", "CommandRejected", "Demonstration", "Error", "FitOptions", "Generalizer",
    "GeneralizerOptions", "LibraryEntry", "PathSamples", "PoseFitOptions", "PosePrimitive",
    "PoseSetpoint", "PoseStepper", "PoseTrajectory", "Primitive", "Reproduction",
    "RolloutOptions", "Setpoint", "StepFailed", "Stepper", "StepperOptions", "Trajectory",
    "assess", "assess_pose", "evaluate_path", "features", "fit", "fit_pose", "from_yaml",
    "load", "load_any", "load_library", "load_pose", "read_csv", "read_pose_csv", "rollout",
    "rollout_pose", "save_library", "smooth",
]


# Keyword options: an option class's properties (bound one per line in python/src/) are the
# keywords, their defaults those of a default-constructed instance, their docs the properties'.
def _keywords(options_type):
    return [name for name, value in vars(options_type).items()
            if isinstance(value, property) and not name.startswith("_")]


def _options(options_type, function, keywords, exclude=()):
    valid = [name for name in _keywords(options_type) if name not in exclude]
    options = options_type()
    for name, value in keywords.items():
        if name not in valid:
            raise TypeError(f"{function}() got an unexpected keyword argument {name!r} "
                            f"(valid: {', '.join(valid)})")
        setattr(options, name, value)
    return options


def _document(function, positional, option_types, exclude=()):
    """Gives `function` a signature and a docstring listing the keywords of option_types."""
    parameters = [_inspect.Parameter(name, _inspect.Parameter.POSITIONAL_OR_KEYWORD, default=default)
                  for name, default in positional]
    lines = []
    for options_type in option_types:
        defaults = options_type()
        for name in _keywords(options_type):
            if name in exclude:
                continue
            default = getattr(defaults, name)
            parameters.append(_inspect.Parameter(name, _inspect.Parameter.KEYWORD_ONLY, default=default))
            doc = (vars(options_type)[name].__doc__ or "").strip()
            lines.append(f"    {name} = {default!r}: {doc}" if doc else f"    {name} = {default!r}")
    function.__signature__ = _inspect.Signature(parameters)
    function.__doc__ = (_inspect.cleandoc(function.__doc__ or "") + "\n\nKeywords:\n"
                        + "\n".join(lines) + "\n")
    return function


_REQUIRED = _inspect.Parameter.empty


def fit(t, Y, **options):
    """Fits a primitive to a demonstration: time stamps t (K, strictly increasing) and positions
    Y (K x dofs). Returns an aldmp.Primitive; raises aldmp.Error for bad input (shapes, NaN,
    non-increasing time, zero path length) with the library's message."""
    return _core._fit(t, Y, _options(FitOptions, "fit", options))


_document(fit, [("t", _REQUIRED), ("Y", _REQUIRED)], [FitOptions])

_ROLLOUT_OWN = ("stepper",)


def _rollout_options(function, keywords):
    stepper_names = set(_keywords(StepperOptions))
    stepper = _options(StepperOptions, function,
                       {k: v for k, v in keywords.items() if k in stepper_names})
    options = _options(RolloutOptions, function,
                       {k: v for k, v in keywords.items() if k not in stepper_names},
                       exclude=_ROLLOUT_OWN)
    options.stepper = stepper
    return options


def rollout(primitive, **options):
    """Executes `primitive` offline with the same Stepper as the daemon, from its start (at
    rest) until it finished (or max_time). Returns an aldmp.Trajectory whose arrays t, phase,
    s, sdot (samples) and position, velocity, acceleration (samples x dofs) are read-only views.
    A PosePrimitive goes to rollout_pose() (its keywords)."""
    if isinstance(primitive, PosePrimitive):
        return rollout_pose(primitive, **options)
    return _core._rollout(primitive, _rollout_options("rollout", options))


_document(rollout, [("primitive", _REQUIRED)], [RolloutOptions, StepperOptions], exclude=_ROLLOUT_OWN)


def assess(primitive, t, Y, arrival_tolerance=1e-3, **options):
    """How well `primitive` reproduces the demonstration (t, Y): an aldmp.Reproduction with
    temporal and spatial RMS errors, goal error and arrival times (what `aldmp fit` reports).
    Takes the keywords of rollout()."""
    return _core._assess(primitive, t, Y, _rollout_options("assess", options), arrival_tolerance)


_document(assess, [("primitive", _REQUIRED), ("t", _REQUIRED), ("Y", _REQUIRED),
                   ("arrival_tolerance", 1e-3)], [RolloutOptions, StepperOptions],
          exclude=_ROLLOUT_OWN)


def load(path):
    """Reads a primitive file of either kind (the file's `space` key tells them apart): an
    aldmp.Primitive (joint space) or an aldmp.PosePrimitive."""
    return _core.load_any(path)


def fit_pose(t, positions, orientations, **options):
    """Fits a pose primitive to a recording: time stamps t (K), positions (K x 3) and unit
    quaternions (K x 4, w x y z; signs made continuous, | |q| - 1 | <= 1e-3 normalized, beyond
    refused). Returns an aldmp.PosePrimitive; raises aldmp.Error for bad input."""
    return _core._fit_pose(t, positions, orientations, _options(PoseFitOptions, "fit_pose", options))


_document(fit_pose, [("t", _REQUIRED), ("positions", _REQUIRED), ("orientations", _REQUIRED)],
          [PoseFitOptions])


def rollout_pose(primitive, period=1e-3, speed_scale=1.0, max_time=None, goal_position=None,
                 goal_orientation=None):
    """Executes a PosePrimitive offline with the PoseStepper (the daemon's), from its start at
    rest, towards its own goal or (goal_position, goal_orientation w x y z). Returns an
    aldmp.PoseTrajectory: t, phase, s, sdot (samples), position, linear/angular velocity and
    acceleration (samples x 3) and orientation (samples x 4, unit, sign continuous)."""
    return _core._rollout_pose(primitive, period, speed_scale, max_time, goal_position, goal_orientation)


def assess_pose(primitive, t, positions, orientations, period=1e-3):
    """How well a PosePrimitive reproduces the recording (t, positions, orientations): a dict of
    position errors [m] and angle errors [rad], temporal (at the time stamps) and spatial (to the
    executed path), the goal errors and the recording's path length, rotation and pose length."""
    return _core._assess_pose(primitive, t, positions, orientations, period)


class Stepper(_core._Stepper):
    """The real-time stepper: one control period of Eqs. (35)-(38) per step(), as in aldmpd.

    stepper = aldmp.Stepper(primitive, period=1e-3)  # every StepperOptions field a keyword
    stepper.start()                                  # from the primitive's start, at rest
    out = stepper.make_setpoint()
    while stepper.step(out).state != "finished": use(out.position, out.velocity, out.acceleration)

    Commands: start, set_goal, set_speed_scale, pause, resume, stop, seek_phase,
    seek_arc_length, reset_state, hold, set_speed_cap; one not accepted raises
    aldmp.CommandRejected with the reason and the state.
    """

    def __init__(self, primitive, **options):
        super().__init__(primitive, _options(StepperOptions, "Stepper", options))


_document(Stepper.__init__, [("self", _REQUIRED), ("primitive", _REQUIRED)], [StepperOptions])


class Generalizer(_core._Generalizer):
    """Statistical generalization over a library (paper Section V-A): entries are
    aldmp.LibraryEntry (aldmp.load_library(path)) or (primitive, query) pairs;
    generalize(query) gives the primitive for a new query."""

    def __init__(self, entries, **options):
        entries = [entry if isinstance(entry, LibraryEntry) else LibraryEntry(*entry)
                   for entry in entries]
        super().__init__(entries, _options(GeneralizerOptions, "Generalizer", options))


_document(Generalizer.__init__, [("self", _REQUIRED), ("entries", _REQUIRED)], [GeneralizerOptions])


def features(primitives):
    """The shape weights of primitives as one matrix, a row per primitive: w_j_i for dof j,
    basis function i (the columns of `aldmp features`, Section V-B's feature vector), shape
    (len(primitives), dofs * N). All primitives must agree in dofs, basis, kind, gains and
    scaling (raises aldmp.Error naming the first that does not)."""
    primitives = list(primitives)
    if not primitives:
        raise Error("features: no primitive given")
    first = primitives[0]
    for index, p in enumerate(primitives[1:], start=1):
        if (p.dofs, p.basis_count) != (first.dofs, first.basis_count):
            raise Error(f"features: primitive {index} ('{p.name}') has {p.dofs} dofs and "
                        f"{p.basis_count} basis functions, but primitive 0 ('{first.name}') has "
                        f"{first.dofs} and {first.basis_count} (all primitives of a table must agree)")
        if (p.kind != first.kind or p.scaling != first.scaling
                or (p.alpha_z, p.beta_z, p.alpha_x) != (first.alpha_z, first.beta_z, first.alpha_x)
                or not _np.array_equal(p.centers, first.centers)
                or not _np.array_equal(p.widths, first.widths)):
            raise Error(f"features: primitive {index} ('{p.name}'): kind, basis, gains or scaling "
                        f"differ from primitive 0 ('{first.name}') (the weights of a table must "
                        "mean the same thing)")
    table = _np.empty((len(primitives), first.dofs * first.basis_count))
    for row, p in enumerate(primitives):
        table[row] = p.weights.reshape(-1)  # row-major: w_1_1 .. w_1_N, w_2_1 ..
    return table


def __getattr__(name):
    # The LCM client loads the lcm package only when it is asked for.
    if name == "Client":
        from .client import Client
        return Client
    raise AttributeError(f"module 'aldmp' has no attribute {name!r}")
