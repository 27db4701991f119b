"""The simulated reaching data set of Section V-B.1 (paper Fig. 6), deterministic for a seed.

A planar 2-link arm (links LINKS, shoulder at BASE, elbow angle of sign ELBOW) reaches from one
start point START in Cartesian space. Class c (1..5) reaches a distance X_DISTANCES[c-1] in -x;
the target's y is uniform in TARGET_Y within a class. Each reach is a Cartesian fifth-order
polynomial with zero velocity and acceleration at both ends (a straight line, minimum-jerk
timing) of duration DURATION, converted to joint space by inverse kinematics.

The speed-modified copy of a movement is the same path with its speed multiplied by
2(t+1)exp((t+1)^2-2): q_mod(t) = q(phi(t)), phi(t) = exp((t+1)^2-2) - exp(-1), so that
dphi/dt is that factor (data/generate.py builds the Fig. 1 pair the same way). DURATION is
chosen so that the modified movement lasts the paper's T = 0.5345 s.

Geometry: the paper does not give it. Every target and every point on the way is between 0.5
and 1.75 m from the shoulder (reach 0 to 2 m), so the arm stays away from its singularities,
and the paths lie inside Fig. 6's axes (x in [-1.5, 0.5], y in [-1, 0]). The shoulder sits
below the workspace because then neither joint ends where it started for any target
(|g - y0| >= 0.45 rad in both joints over the whole data set), so the paper's forcing-term
scaling by (g - y0) (Eq. 3) is well posed. With the shoulder above it (e.g. BASE = (-0.5, 0.5))
the elbow angle of some reaches ends where it started and (g - y0) -> 0 for that joint.
"""
import os

import numpy as np

LINKS = (1.0, 1.0)
BASE = (-0.4, -1.5)
ELBOW = -1.0
START = (0.5, 0.0)
X_DISTANCES = (0.4, 0.7, 1.0, 1.3, 1.6)
TARGET_Y = (-1.0, -0.2)
MODIFIED_DURATION = 0.5345
DURATION = float(np.exp((MODIFIED_DURATION + 1) ** 2 - 2) - np.exp(-1))  # 1.0579 s


def inverse_kinematics(points, base=BASE, links=LINKS, elbow=ELBOW):
    """Joint angles (q1 shoulder, q2 elbow) of Cartesian points, shape (K, 2)."""
    l1, l2 = links
    offset = np.asarray(points) - np.asarray(base)
    reach = np.linalg.norm(offset, axis=1)
    if reach.max() > l1 + l2 or reach.min() < abs(l1 - l2):
        raise ValueError(f"points out of reach: distance {reach.min():.3f}..{reach.max():.3f} m "
                         f"from the shoulder, the arm reaches {abs(l1 - l2)}..{l1 + l2} m")
    cos_elbow = (reach**2 - l1**2 - l2**2) / (2 * l1 * l2)
    q2 = elbow * np.arccos(np.clip(cos_elbow, -1.0, 1.0))
    q1 = np.arctan2(offset[:, 1], offset[:, 0]) - np.arctan2(l2 * np.sin(q2), l1 + l2 * np.cos(q2))
    return np.unwrap(np.column_stack([q1, q2]), axis=0)


def forward_kinematics(joints, base=BASE, links=LINKS):
    """Elbow and hand positions of joint angles, each shape (K, 2)."""
    l1, l2 = links
    q1, q2 = joints[:, 0], joints[:, 1]
    elbow = np.asarray(base) + l1 * np.column_stack([np.cos(q1), np.sin(q1)])
    hand = elbow + l2 * np.column_stack([np.cos(q1 + q2), np.sin(q1 + q2)])
    return elbow, hand


def quintic(u):
    """Fifth-order polynomial from 0 to 1 with zero end velocities and accelerations."""
    return 10 * u**3 - 15 * u**4 + 6 * u**5


def warp(t):
    """phi(t) = exp((t+1)^2-2) - exp(-1): dphi/dt = 2(t+1)exp((t+1)^2-2), the speed factor."""
    return np.exp((t + 1) ** 2 - 2) - np.exp(-1)


def reach(target, time_stamps, duration=DURATION, start=START):
    """Cartesian positions of a straight quintic reach START -> target at the given times."""
    u = np.clip(time_stamps / duration, 0.0, 1.0)
    return np.asarray(start) + np.outer(quintic(u), np.asarray(target) - np.asarray(start))


def targets(per_class, seed):
    """(class labels 1..5, targets (n, 2)), classes in blocks of per_class."""
    rng = np.random.default_rng(seed)
    labels, points = [], []
    for label, distance in enumerate(X_DISTANCES, start=1):
        y = rng.uniform(*TARGET_Y, size=per_class)
        labels += [label] * per_class
        points += [(START[0] - distance, value) for value in y]
    return np.array(labels), np.array(points)


def sample_times(duration, rate):
    return np.linspace(0.0, duration, int(round(duration * rate)) + 1)


def movement(target, rate, modified, base=BASE):
    """(time stamps, joint angles) of one reach, at its original or modified speed."""
    if not modified:
        t = sample_times(DURATION, rate)
        return t, inverse_kinematics(reach(target, t), base)
    t = sample_times(MODIFIED_DURATION, rate)
    return t, inverse_kinematics(reach(target, np.minimum(warp(t), DURATION)), base)


def movement_name(index, label, modified):
    return f"c{label}_{index:04d}_{'mod' if modified else 'orig'}"


def write_dataset(folder, per_class, seed, rate, write_demonstration, base=BASE):
    """Writes every movement twice (orig, mod) as CSV; returns (labels, targets, paths)."""
    os.makedirs(folder, exist_ok=True)
    labels, points = targets(per_class, seed)
    paths = {False: [], True: []}
    for index, (label, target) in enumerate(zip(labels, points)):
        for modified in (False, True):
            t, q = movement(target, rate, modified, base)
            path = os.path.join(folder, movement_name(index, label, modified) + ".csv")
            write_demonstration(path, t, q, ["q1", "q2"])
            paths[modified].append(path)
    return labels, points, paths


def goal_offsets(points, base=BASE):
    """|g - y0| per joint of each reach (n, 2): where Eq. (3)'s scaling would be ill posed."""
    return np.array([np.abs(np.diff(inverse_kinematics(np.array([START, p]), base), axis=0)[0])
                     for p in points])
