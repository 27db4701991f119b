#!/usr/bin/env python3
"""The tour of docs/python.md as one script: fit, plot with matplotlib, classify with scikit-learn.

    .venv/bin/python python/examples/tour.py [OUT_DIR]     (default out/python)

Writes OUT_DIR/tour.png and prints the numbers the page quotes.
"""
import os
import sys

import matplotlib

matplotlib.use("Agg")  # files only; in a notebook leave the backend alone
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from sklearn.pipeline import make_pipeline  # noqa: E402
from sklearn.preprocessing import StandardScaler  # noqa: E402
from sklearn.svm import SVC  # noqa: E402

import aldmp  # noqa: E402

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
out_dir = sys.argv[1] if len(sys.argv) > 1 else os.path.join(REPO, "out", "python")
os.makedirs(out_dir, exist_ok=True)

# %% 1. Fit a demonstration: time stamps t (K) and positions Y (K x dofs).
demo = aldmp.read_csv(os.path.join(REPO, "data", "curve2d.csv"))
t, Y = demo.time, demo.positions
primitive = aldmp.fit(t, Y, basis=30, name="curve2d")
print(primitive)
print("weights", primitive.weights.shape, "read-only:", not primitive.weights.flags.writeable)
primitive.save(os.path.join(out_dir, "curve2d.yaml"))  # the file `aldmp fit` writes, bit for bit

# %% 2. Execute it offline (the daemon's Stepper) and measure the reproduction.
trajectory = aldmp.rollout(primitive)
quality = aldmp.assess(primitive, t, Y)
print(f"spatial RMS error {quality.spatial_rms:.2e}, temporal {quality.temporal_rms:.2e} "
      f"(L = {primitive.length:.3f})")

# %% 3. The real-time stepper from Python: a goal change at 0.5 s, a pause from 1.0 s to 2.0 s.
stepper = aldmp.Stepper(primitive, period=1e-3)
stepper.start()
out = stepper.make_setpoint()
goal = primitive.goal + np.array([0.05, 0.05])
positions, speeds = [], []
while out.state != "finished":
    if out.tick == 500:
        stepper.set_goal(goal)
    elif out.tick == 1000:
        stepper.pause()
    elif out.tick == 2000:
        stepper.resume()
    stepper.step(out)
    positions.append(out.position.copy())  # out's arrays are views: copy what you keep
    speeds.append(np.linalg.norm(out.velocity))
positions = np.array(positions)
print(f"stepper: finished after {out.time:.3f} s at {np.round(out.position, 6)}")

# %% 4. Plot: the path and the speed over time.
figure, (path_axes, speed_axes) = plt.subplots(1, 2, figsize=(10, 4))
path_axes.plot(Y[:, 0], Y[:, 1], "k", lw=3, alpha=0.3, label="demonstration")
path_axes.plot(trajectory.position[:, 0], trajectory.position[:, 1], label="aldmp.rollout")
path_axes.plot(positions[:, 0], positions[:, 1], "--", label="Stepper: new goal, pause")
path_axes.set(xlabel="q1", ylabel="q2", aspect="equal")
path_axes.legend()
speed_axes.plot(t, np.linalg.norm(np.gradient(Y, t, axis=0), axis=1), "k", lw=3, alpha=0.3,
                label="demonstration")
speed_axes.plot(trajectory.t, np.linalg.norm(trajectory.velocity, axis=1), label="rollout")
speed_axes.plot(np.arange(1, len(speeds) + 1) * 1e-3, speeds, "--", label="Stepper")
speed_axes.set(xlabel="t [s]", ylabel="|ydot|")
speed_axes.legend()
figure.tight_layout()
figure.savefig(os.path.join(out_dir, "tour.png"), dpi=80)

# %% 5. Classify movements by their shape weights (Section V-B) with scikit-learn: three
# shapes with noise; trained on movements at one speed profile, tested on the same kinds of
# movement at other speed profiles (time warps), as in the paper's recognition experiment.
rng = np.random.default_rng(1)


def movement(shape, warp):
    t = np.linspace(0.0, 1.0, 301)
    u0 = t + warp * t * (1 - t)  # warp != 0: the same path at another speed profile
    u = u0**3 * (10 - 15 * u0 + 6 * u0**2)
    bend = (0.0, 0.2, -0.2)[shape] + rng.normal(0, 0.03)
    return t, np.column_stack([u, bend * np.sin(np.pi * u) + rng.normal(0, 0.02) * u])


labels = np.repeat([0, 1, 2], 40)
train = [movement(shape, 0.0) for shape in labels]
test = [movement(shape, rng.choice([-0.9, 0.9])) for shape in labels]
for kind in ("al-dmp", "dmp"):
    features = {name: aldmp.features([aldmp.fit(t, Y, kind=kind, basis=10) for t, Y in moves])
                for name, moves in (("train", train), ("test", test))}
    model = make_pipeline(StandardScaler(), SVC(kernel="linear"))
    model.fit(features["train"], labels)
    accuracy = model.score(features["test"], labels)
    print(f"{kind}: {features['train'].shape[1]} features, accuracy on other speed profiles "
          f"{100 * accuracy:.1f} %")
