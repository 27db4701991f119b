#!/usr/bin/env python3
"""aldmp's pose primitives beside movement_primitives' CartesianDMP (docs/benchmarks.md, issue 15).

A manual comparison, not part of CI (CI does not install movement_primitives). Run it with a
Python that has both the aldmp package (built from this tree) and movement_primitives:

    python3 -m venv --system-site-packages /work/venv-mp
    /work/venv-mp/bin/pip install movement_primitives==0.9.1 pytransform3d scipy numpy==1.26.4 \
        lcm==1.5.3 scikit-build-core==1.1.2 nanobind==3.1.0
    /work/venv-mp/bin/pip install --no-build-isolation .
    /work/venv-mp/bin/python bench/bench_pose_movement_primitives.py

Recordings: those of examples/poses/generate.py (seed 15, 100 Hz): rest to rest (reach), a
180-degree turn (turn180), a pure rotation in place (spin), and reach / turn180 with noise
(0.5 mm, 0.3 deg) and reach with quaternion sign flips; the noisy and flipped ones are scored
against the clean recording. Both libraries get the same basis count per dimension (--basis)
and run at 1 kHz:
  aldmp:                 aldmp.fit_pose(t, P, Q, basis=N) (AL-DMP, and kind="dmp"), rolled out
                         with the PoseStepper (aldmp.rollout), stepped with aldmp.PoseStepper;
  movement_primitives:   CartesianDMP(execution_time=T, dt=1e-3, n_weights_per_dim=N,
                         int_dt=1e-3).imitate(t, [P Q]), open_loop(), step(y, yd).
Errors, at the recording's time stamps (rollouts interpolated linearly, quaternions then
normalized): position |p - p_ref| (max and RMS, in mm and in % of the recording's path length),
angle between the orientations (max, degrees), and at the end (goal). Fit time: median of
--repeat fits; step time: every step() call of --rounds whole motions timed with
time.perf_counter_ns, p50 / p99 / max (both are Python calls: aldmp's into its C++ tick,
movement_primitives' into its Cython steps).
"""
import argparse
import importlib.util
import os
import platform
import time

import numpy as np

import aldmp
from movement_primitives.dmp import CartesianDMP

HERE = os.path.dirname(os.path.abspath(__file__))
CASES = [  # (recording, reference recording)
    ("reach", "reach"), ("turn180", "turn180"), ("spin", "spin"),
    ("reach_noisy", "reach"), ("turn180_noisy", "turn180"), ("reach_flips", "reach"),
]
PERIOD = 1e-3


def recordings():
    path = os.path.join(HERE, "..", "examples", "poses", "generate.py")
    spec = importlib.util.spec_from_file_location("pose_recordings", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.recordings(np.random.default_rng(15))


def continuous(Q):
    Q = np.array(Q, dtype=float)
    for k in range(1, len(Q)):
        if np.dot(Q[k], Q[k - 1]) < 0.0:
            Q[k] = -Q[k]
    return Q


def at(t_ref, t, P, Q):
    """The rollout (t, P, Q) at the times t_ref (held at its ends)."""
    P_at = np.column_stack([np.interp(t_ref, t, P[:, i]) for i in range(3)])
    Qc = continuous(Q)
    Q_at = np.column_stack([np.interp(t_ref, t, Qc[:, i]) for i in range(4)])
    return P_at, Q_at / np.linalg.norm(Q_at, axis=1, keepdims=True)


def angles(Q1, Q2):
    """Rotation angles between unit quaternions (rows), sign-blind, accurate near 0."""
    Q2 = Q2 * np.where(np.sum(Q1 * Q2, axis=1) < 0.0, -1.0, 1.0)[:, None]
    return 4.0 * np.arctan2(np.linalg.norm(Q1 - Q2, axis=1), np.linalg.norm(Q1 + Q2, axis=1))


def errors(t_ref, P_ref, Q_ref, t, P, Q):
    P_at, Q_at = at(t_ref, t, P, Q)
    position = np.linalg.norm(P_at - P_ref, axis=1)
    angle = angles(Q_at, Q_ref)
    length = np.sum(np.linalg.norm(np.diff(P_ref, axis=0), axis=1))
    return {
        "position_max_mm": 1e3 * position.max(),
        "position_rms_mm": 1e3 * np.sqrt(np.mean(position ** 2)),
        "position_max_pct": 100.0 * position.max() / length if length > 1e-9 else float("nan"),
        "angle_max_deg": np.degrees(angle.max()),
        "angle_rms_deg": np.degrees(np.sqrt(np.mean(angle ** 2))),
        "goal_mm": 1e3 * np.linalg.norm(P[-1] - P_ref[-1]),
        "goal_deg": np.degrees(angles(Q[-1:], Q_ref[-1:])[0]),
    }


def median_time(function, repeat):
    times = []
    for _ in range(repeat):
        begin = time.perf_counter()
        function()
        times.append(time.perf_counter() - begin)
    return float(np.median(times))


def percentiles(samples_ns):
    values = np.array(samples_ns, dtype=float) * 1e-3
    return np.percentile(values, 50), np.percentile(values, 99), values.max()


class Aldmp:
    def __init__(self, kind, basis):
        self.kind, self.basis = kind, basis
        self.label = f"aldmp {'AL-DMP' if kind == 'al-dmp' else 'DMP'}"

    def fit(self, t, P, Q):
        self.primitive = aldmp.fit_pose(t, P, Q, basis=self.basis, kind=self.kind)

    def reproduce(self):
        r = aldmp.rollout(self.primitive, period=PERIOD)
        return r.t, r.position, r.orientation

    def step_times(self, rounds):
        samples = []
        for _ in range(rounds):
            stepper = aldmp.PoseStepper(self.primitive, PERIOD)
            out = aldmp.PoseSetpoint()
            stepper.start()
            for _ in range(int(round(self.primitive.duration / PERIOD))):
                begin = time.perf_counter_ns()
                stepper.step(out)
                samples.append(time.perf_counter_ns() - begin)
        return samples


class MovementPrimitives:
    label = "movement_primitives CartesianDMP"

    def __init__(self, basis):
        self.basis = basis

    def fit(self, t, P, Q):
        self.duration = t[-1] - t[0]
        self.dmp = CartesianDMP(execution_time=self.duration, dt=PERIOD, n_weights_per_dim=self.basis,
                                int_dt=PERIOD)
        self.dmp.imitate(t - t[0], np.column_stack([P, Q]))
        self.dmp.configure(start_y=np.concatenate([P[0], Q[0]]), goal_y=np.concatenate([P[-1], Q[-1]]))

    def reproduce(self):
        T, Y = self.dmp.open_loop()
        return np.asarray(T), Y[:, :3], Y[:, 3:]

    def step_times(self, rounds):
        samples = []
        for _ in range(rounds):
            self.dmp.reset()
            y = np.copy(self.dmp.start_y)
            yd = np.zeros(6)
            for _ in range(int(round(self.duration / PERIOD))):
                begin = time.perf_counter_ns()
                y, yd = self.dmp.step(y, yd)
                samples.append(time.perf_counter_ns() - begin)
        return samples


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--basis", type=int, default=30, help="basis functions per dimension (both)")
    parser.add_argument("--repeat", type=int, default=20, help="fits timed per library and recording")
    parser.add_argument("--rounds", type=int, default=3, help="whole motions stepped for the step times")
    args = parser.parse_args()
    data = recordings()
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, "
          f"load average {os.getloadavg()[0]:.1f}; Python {platform.python_version()}, "
          f"numpy {np.__version__}; N = {args.basis} per dimension, {1 / PERIOD:g} Hz")
    print()
    print("| recording | library | position max [mm] (% of path) | position RMS [mm] | angle max [deg] | "
          "angle RMS [deg] | goal [mm / deg] | fit [ms] |")
    print("|---|---|---|---|---|---|---|---|")
    steps = {}
    for name, reference in CASES:
        t, P, Q = data[name]
        t_ref, P_ref, Q_ref = data[reference]
        Q_ref = continuous(Q_ref)
        for library in (Aldmp("al-dmp", args.basis), Aldmp("dmp", args.basis), MovementPrimitives(args.basis)):
            fit_s = median_time(lambda: library.fit(t, P, Q), args.repeat)
            e = errors(t_ref, P_ref, Q_ref, *library.reproduce())
            pct = "—" if np.isnan(e["position_max_pct"]) else f"{e['position_max_pct']:.2g} %"
            print(f"| {name} | {library.label} | {e['position_max_mm']:.3g} ({pct}) | {e['position_rms_mm']:.3g} | "
                  f"{e['angle_max_deg']:.3g} | {e['angle_rms_deg']:.3g} | {e['goal_mm']:.2g} / {e['goal_deg']:.2g} | "
                  f"{1e3 * fit_s:.3g} |")
            if name == "reach":
                steps[library.label] = percentiles(library.step_times(args.rounds))
    print()
    print("| step (reach, 1 kHz, every call) | p50 [us] | p99 [us] | max [us] |")
    print("|---|---|---|---|")
    for label, (p50, p99, peak) in steps.items():
        print(f"| {label} | {p50:.2f} | {p99:.2f} | {peak:.0f} |")


if __name__ == "__main__":
    main()
