#!/usr/bin/env python3
"""Paper Section V-B.1: recognition of simulated reaching movements from DMP / AL-DMP weights.

Generates the data set of experiments/reaching.py (5 classes x 161 reaches of a planar 2-link
arm, and the same reaches with the speed multiplied by 2(t+1)exp((t+1)^2-2)), fits every
movement with the aldmp package (aldmp.fit on the CSV files, as `aldmp fit` does) as standard
DMP and AL-DMP with N basis functions, takes the 2 N weights per movement (aldmp.features), and
classifies them
with scikit-learn SVMs: StandardScaler fitted on the training set, then SVC (libsvm, one-vs-one
for several classes), linear kernel or Gaussian kernel (gamma = 1 / (2 N) on the standardized
features), C = 1 -- the defaults of Matlab's Classification Learner that the paper used.

Trained on a stratified 20 % of the unmodified movements; tested on the other 80 %, unmodified
and speed-modified. Then the accuracy over the training size 10..50 % (the axes of the paper's
Fig. 9), averaged over --repeats random splits. Writes into OUT/recognition/:
  results.json    every number
  dataset.png     the reaches (paper Fig. 6), their joint paths, one movement at both speeds
  fig5.png        per-movement predictions at 20 % (paper Fig. 5)
  fig9.png        accuracy vs training size
"""
import argparse
import json
import os
import sys

import numpy as np

import aldmp_exp as ax
import reaching

KINDS = ("al-dmp", "dmp")
SCALINGS = ("goal-offset", "fixed")
KERNELS = ("linear", "rbf")
KERNEL_NAME = {"linear": "linear SVM", "rbf": "Gaussian SVM"}
SWEEP_FRACTIONS = tuple(np.round(np.arange(0.10, 0.501, 0.05), 2))


def require_sklearn():
    try:
        import sklearn  # noqa: F401
    except ImportError as error:
        raise ax.ExperimentError(
            f"scikit-learn is missing from {sys.executable} ({error}); install the pinned "
            "requirements: .venv/bin/pip install -r requirements.txt (scripts/setup.sh does)")


def classifier(kernel):
    from sklearn.pipeline import make_pipeline
    from sklearn.preprocessing import StandardScaler
    from sklearn.svm import SVC
    return make_pipeline(StandardScaler(),
                         SVC(kernel=kernel, C=1.0, gamma="scale", decision_function_shape="ovo"))


def split(labels, train_fraction, seed):
    from sklearn.model_selection import train_test_split
    return train_test_split(np.arange(len(labels)), train_size=train_fraction, stratify=labels,
                            random_state=seed)


def fit_features(paths, kind, scaling, basis, jobs):
    """Weights of the unmodified and the modified movements, (n, 2N) each, via aldmp."""
    inputs = paths[False] + paths[True]
    primitives = ax.fit_batch(inputs, kind, basis, scaling, jobs)
    names, weights = ax.features(primitives)
    expected = [os.path.splitext(os.path.basename(path))[0] for path in inputs]
    if names != expected:
        raise ax.ExperimentError(f"{kind} {scaling}: rows are not in the order of the inputs")
    count = len(paths[False])
    return weights[:count], weights[count:]


def evaluate(features, labels, train_fraction, seed, kernel):
    """Train on the unmodified training movements; test on the rest, unmodified and modified."""
    from sklearn.metrics import confusion_matrix
    unmodified, modified = features
    train, test = split(labels, train_fraction, seed)
    model = classifier(kernel).fit(unmodified[train], labels[train])
    predicted = {"unmodified": model.predict(unmodified[test]),
                 "speed_modified": model.predict(modified[test])}
    classes = np.unique(labels)
    return {
        "train": int(len(train)), "test": int(len(test)),
        "unmodified": float(np.mean(predicted["unmodified"] == labels[test])),
        "speed_modified": float(np.mean(predicted["speed_modified"] == labels[test])),
        # rows: true class, columns: predicted class
        "confusion_speed_modified":
            confusion_matrix(labels[test], predicted["speed_modified"], labels=classes).tolist(),
        "test_indices": test.tolist(),
        "predicted_unmodified": predicted["unmodified"].tolist(),
        "predicted_speed_modified": predicted["speed_modified"].tolist(),
    }


def feature_shift(features, labels, train_fraction, seed):
    """Median distance of test features to the nearest training feature, in the units of the
    training set's StandardScaler: how far outside the training data the test movements lie."""
    from sklearn.preprocessing import StandardScaler
    unmodified, modified = features
    train, test = split(labels, train_fraction, seed)
    scaler = StandardScaler().fit(unmodified[train])
    reference = scaler.transform(unmodified[train])

    def nearest(rows):
        gaps = scaler.transform(rows)[:, None, :] - reference[None, :, :]
        return float(np.median(np.linalg.norm(gaps, axis=2).min(axis=1)))

    return {"unmodified": nearest(unmodified[test]), "speed_modified": nearest(modified[test])}


def evaluate_mixed(features, labels, train_fraction, seed, kernel, coin):
    """Every movement at one of its two speeds (coin); train and test both from that pool."""
    pool = np.where(coin[:, None], features[1], features[0])
    train, test = split(labels, train_fraction, seed)
    model = classifier(kernel).fit(pool[train], labels[train])
    return float(np.mean(model.predict(pool[test]) == labels[test]))


def sweep(features, labels, seed, repeats, coin):
    """Mean and standard deviation of the accuracies over random splits per training size."""
    table = {}
    for kernel in KERNELS:
        rows = []
        for fraction in SWEEP_FRACTIONS:
            runs = [evaluate(features, labels, fraction, seed + r, kernel) for r in range(repeats)]
            mixed = [evaluate_mixed(features, labels, fraction, seed + r, kernel, coin)
                     for r in range(repeats)]
            row = {"fraction": float(fraction), "train": runs[0]["train"]}
            for key, values in (("unmodified", [r["unmodified"] for r in runs]),
                                ("speed_modified", [r["speed_modified"] for r in runs]),
                                ("mixed", mixed)):
                row[key] = {"mean": float(np.mean(values)), "std": float(np.std(values))}
            rows.append(row)
        table[kernel] = rows
    return table


def run_experiment(out_dir, per_class=161, seed=5, rate=1000.0, basis=20,
                   train_fraction=0.2, scalings=SCALINGS, repeats=10, jobs=None, plot=True,
                   base=reaching.BASE, figure_scaling=None):
    require_sklearn()
    clock = ax.Stopwatch()
    os.makedirs(out_dir, exist_ok=True)
    labels, points, paths = reaching.write_dataset(os.path.join(out_dir, "data"), per_class, seed,
                                                   rate, ax.write_demonstration, base)
    offsets = reaching.goal_offsets(points, base)
    clock.lap("data set")
    results = {
        "settings": {"per_class": per_class, "movements": int(len(labels)), "seed": seed,
                     "rate_hz": rate, "basis": basis, "features": 2 * basis,
                     "train_fraction": train_fraction, "repeats": repeats, "base": list(base),
                     "links": list(reaching.LINKS), "start": list(reaching.START),
                     "x_distances": list(reaching.X_DISTANCES),
                     "target_y": list(reaching.TARGET_Y), "duration": reaching.DURATION,
                     "modified_duration": reaching.MODIFIED_DURATION},
        "goal_offset_min_rad": offsets.min(axis=0).tolist(),
        "settings_refused": {}, "weights": {}, "main": {}, "sweep": {},
    }
    features = {}
    for scaling in scalings:
        for kind in KINDS:
            key = f"{kind} {scaling}"
            try:
                features[key] = fit_features(paths, kind, scaling, basis, jobs)
            except ax.ExperimentError as error:
                # goal-offset refuses a joint with g ~ y0; the other settings still run.
                results["settings_refused"][key] = str(error).splitlines()[-1]
                continue
            differences = [ax.relative_difference(a, b) for a, b in zip(*features[key])]
            results["weights"][key] = {"median_relative_difference": float(np.median(differences)),
                                       "max_relative_difference": float(np.max(differences))}
    clock.lap(f"fitting {2 * len(labels)} movements x {len(features)} representations")
    coin = np.random.default_rng(seed + 1).random(len(labels)) < 0.5
    for key, pair in features.items():
        results["main"][key] = {kernel: evaluate(pair, labels, train_fraction, seed, kernel)
                                for kernel in KERNELS}
        results["main"][key]["feature_shift"] = feature_shift(pair, labels, train_fraction, seed)
        if repeats > 0:
            results["sweep"][key] = sweep(pair, labels, seed, repeats, coin)
    clock.lap("SVMs")
    if plot:
        figure_scaling = figure_scaling or scalings[0]
        draw_dataset(labels, points, base, rate, os.path.join(out_dir, "dataset.png"))
        keys = [f"{kind} {figure_scaling}" for kind in KINDS]
        if all(key in results["main"] for key in keys):
            draw_predictions(results, labels, keys, os.path.join(out_dir, "fig5.png"))
            if repeats > 0:
                draw_sweep(results, keys, repeats, os.path.join(out_dir, "fig9.png"))
        clock.lap("plots")
    results["wall_time_s"] = clock.total()
    results["wall_time"] = clock.report()
    for entry in results["main"].values():
        for kernel in KERNELS:
            entry[kernel + "_summary"] = {k: entry[kernel][k] for k in
                                          ("train", "test", "unmodified", "speed_modified")}
    with open(os.path.join(out_dir, "results.json"), "w") as f:
        json.dump(results, f, indent=1)
    return results


CLASS_COLORS = ("tab:red", "tab:orange", "tab:green", "tab:blue", "tab:purple")


def pyplot():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def draw_dataset(labels, points, base, rate, output):
    plt = pyplot()
    figure, axes = plt.subplots(1, 3, figsize=(14, 4.4), constrained_layout=True)
    shown = []
    for label in range(1, 6):
        members = np.flatnonzero(labels == label)
        order = members[np.argsort(points[members, 1])]
        shown += list(order[np.linspace(0, len(order) - 1, 9).astype(int)])
    for index in shown:
        color = CLASS_COLORS[labels[index] - 1]
        t, joints = reaching.movement(points[index], rate, False, base)
        _, hand = reaching.forward_kinematics(joints, base)
        axes[0].plot(hand[:, 0], hand[:, 1], color=color, linewidth=1)
        axes[1].plot(joints[:, 0], joints[:, 1], color=color, linewidth=1)
    start_joints = reaching.inverse_kinematics(np.array([reaching.START]), base)
    elbow, hand = reaching.forward_kinematics(start_joints, base)
    arm = np.vstack([base, elbow[0], hand[0]])
    axes[0].plot(arm[:, 0], arm[:, 1], "-o", color="0.3", linewidth=3, markersize=5,
                 label="arm at the start")
    for label, distance in enumerate(reaching.X_DISTANCES, start=1):
        axes[0].plot([], [], color=CLASS_COLORS[label - 1], label=f"class {label}: x - {distance} m")
    axes[0].set(xlabel="x [m]", ylabel="y [m]", aspect="equal",
                title="Cartesian paths (9 of 161 per class; Fig. 6)")
    axes[0].legend(fontsize=7, loc="lower right")
    axes[1].set(xlabel="q1 (shoulder) [rad]", ylabel="q2 (elbow) [rad]",
                title="the same reaches in joint space")
    example = shown[len(shown) // 2]
    for modified, style in ((False, "-"), (True, "--")):
        t, joints = reaching.movement(points[example], rate, modified, base)
        for joint in range(2):
            axes[2].plot(t, joints[:, joint], style, color=("tab:blue", "tab:red")[joint],
                         label=f"q{joint + 1} {'speed-modified' if modified else 'unmodified'}")
    axes[2].set(xlabel="time [s]", ylabel="joint angle [rad]",
                title="one reach at both speeds")
    axes[2].legend(fontsize=7)
    for axis in axes:
        axis.grid(alpha=0.3)
    figure.savefig(output, dpi=80)
    plt.close(figure)


def draw_predictions(results, labels, keys, output):
    from matplotlib.colors import ListedColormap
    plt = pyplot()
    main = {key: results["main"][key]["linear"] for key in keys}
    test = np.array(main[keys[0]]["test_indices"])
    order = np.argsort(labels[test], kind="stable")
    rows = [("ground truth", labels[test])]
    for key in keys:
        name = key.split()[0].upper()
        rows.append((name, np.array(main[key]["predicted_unmodified"])))
    for key in keys:
        name = key.split()[0].upper()
        rows.append((f"{name} - modified", np.array(main[key]["predicted_speed_modified"])))
    image = np.array([row[1][order] for row in rows])
    figure, axis = plt.subplots(figsize=(12, 3.2), constrained_layout=True)
    axis.imshow(image, aspect="auto", interpolation="nearest",
                cmap=ListedColormap(CLASS_COLORS), vmin=0.5, vmax=5.5)
    accuracies = [""] + [f"{100 * main[k]['unmodified']:.1f} %" for k in keys] + \
                 [f"{100 * main[k]['speed_modified']:.1f} %" for k in keys]
    axis.set_yticks(range(len(rows)),
                    [f"{name} {acc}".strip() for (name, _), acc in zip(rows, accuracies)])
    bounds = np.flatnonzero(np.diff(labels[test][order])) + 0.5
    for bound in bounds:
        axis.axvline(bound, color="white", linewidth=1)
    centers = np.convolve(np.concatenate([[-0.5], bounds, [len(test) - 0.5]]), [0.5, 0.5], "valid")
    axis.set_xticks(centers, [f"class {c}" for c in range(1, 6)])
    axis.set_title(f"Linear SVM, {main[keys[0]]['train']} training movements: predicted class of "
                   f"each of the {len(test)} test movements (Fig. 5; scaling {keys[0].split()[1]})",
                   fontsize=10)
    figure.savefig(output, dpi=80)
    plt.close(figure)


def draw_sweep(results, keys, repeats, output):
    plt = pyplot()
    panels = (("speed_modified", "trained unmodified, tested speed-modified"),
              ("unmodified", "trained and tested unmodified"),
              ("mixed", "each movement at one of its speeds (coin flip)"))
    styles = {("al-dmp", "rbf"): ("tab:blue", "-o"), ("al-dmp", "linear"): ("tab:red", "-s"),
              ("dmp", "rbf"): ("goldenrod", "--o"), ("dmp", "linear"): ("m", "--s")}
    figure, axes = plt.subplots(1, 3, figsize=(14, 4.2), constrained_layout=True, sharey=True)
    for axis, (field, title) in zip(axes, panels):
        for key in keys:
            kind = key.split()[0]
            for kernel in ("rbf", "linear"):
                rows = results["sweep"][key][kernel]
                x = [100 * row["fraction"] for row in rows]
                mean = [100 * row[field]["mean"] for row in rows]
                std = [100 * row[field]["std"] for row in rows]
                color, style = styles[kind, kernel]
                axis.errorbar(x, mean, yerr=std, fmt=style, color=color, markersize=4,
                              capsize=2, label=f"{kind.upper()} + {KERNEL_NAME[kernel]}")
        axis.set(xlabel="size of the training set [%]", title=title, xticks=range(10, 55, 5))
        axis.grid(alpha=0.3)
    axes[0].set_ylabel(f"correctly classified [%] (mean +- sd of {repeats} splits)")
    axes[0].set_ylim(0, 103)
    axes[1].legend(fontsize=8, loc="lower center")
    figure.suptitle(f"Recognition accuracy vs training size (Fig. 9 axes; scaling "
                    f"{keys[0].split()[1]})", fontsize=10)
    figure.savefig(output, dpi=80)
    plt.close(figure)


def summary(results):
    settings = results["settings"]
    lines = [f"Section V-B.1: {settings['movements']} movements x 2 speeds, N = {settings['basis']} "
             f"({settings['features']} features), seed {settings['seed']}, "
             f"{settings['rate_hz']:g} Hz; min |g - y0| per joint "
             + ", ".join(f"{v:.3f}" for v in results["goal_offset_min_rad"]) + " rad"]
    for key, reason in results["settings_refused"].items():
        lines.append(f"  {key}: refused by aldmp fit: {reason}")
    lines.append(f"  {'features':<20}{'SVM':<14}{'train':>6}{'test':>6}"
                 f"{'unmodified':>12}{'speed-mod.':>12}   weights orig vs mod (median rel. diff.)")
    for key, entry in results["main"].items():
        for kernel in KERNELS:
            r = entry[kernel]
            lines.append(f"  {key:<20}{KERNEL_NAME[kernel]:<14}{r['train']:>6}{r['test']:>6}"
                         f"{100 * r['unmodified']:>11.1f}%{100 * r['speed_modified']:>11.1f}%   "
                         f"{100 * results['weights'][key]['median_relative_difference']:.2f} %")
        shift = entry["feature_shift"]
        lines.append(f"  {'':<20}median distance to the nearest training movement (standardized): "
                     f"unmodified {shift['unmodified']:.2f}, speed-modified "
                     f"{shift['speed_modified']:.2f}")
    for key, table in results["sweep"].items():
        for kernel in KERNELS:
            cells = " ".join(f"{100 * row['speed_modified']['mean']:5.1f}" for row in table[kernel])
            lines.append(f"  sweep {key:<18} {KERNEL_NAME[kernel]:<13} speed-modified, "
                         f"train 10..50 %: {cells}")
    lines.append(f"  {results['wall_time']}")
    return "\n".join(lines)


def pair(text):
    try:
        x, y = (float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}' is not X,Y")
    return x, y


def main():
    parser = ax.argument_parser(__doc__, "recognition")
    parser.add_argument("--per-class", type=int, default=161,
                        help="movements per class (default 161: 805 in all)")
    parser.add_argument("--seed", type=int, default=5, help="random seed (default 5)")
    parser.add_argument("--rate", type=float, default=1000.0,
                        help="sampling rate of the movements [Hz] (default 1000)")
    parser.add_argument("--train-fraction", type=float, default=0.2,
                        help="training share of the main result (default 0.2: 161 of 805)")
    parser.add_argument("--scaling", choices=SCALINGS + ("both",), default="both",
                        help="forcing-term scaling (default both; goal-offset is the paper's "
                             "Eq. 3, the first one drawn)")
    parser.add_argument("--repeats", type=int, default=10,
                        help="random splits per training size of the sweep (default 10; 0: no "
                             "sweep)")
    parser.add_argument("--base", type=pair, default=reaching.BASE,
                        help="shoulder position X,Y [m] (default %s,%s)" % reaching.BASE)
    parser.add_argument("--jobs", type=int, help="parallel fits (default: all cores)")
    parser.add_argument("--no-plot", action="store_true", help="skip the PNGs")
    args = parser.parse_args()
    if args.per_class < 10:
        parser.error(f"--per-class must be at least 10, got {args.per_class}")
    if not 0 < args.train_fraction < 1:
        parser.error(f"--train-fraction must be in (0, 1), got {args.train_fraction}")
    if args.rate <= 0 or args.basis < 2 or args.repeats < 0:
        parser.error("--rate must be > 0, --basis >= 2, --repeats >= 0")
    scalings = SCALINGS if args.scaling == "both" else (args.scaling,)
    out_dir = os.path.join(args.out_dir, "recognition")
    try:
        results = run_experiment(out_dir, args.per_class, args.seed,
                                 args.rate, args.basis, args.train_fraction, scalings,
                                 args.repeats, args.jobs, not args.no_plot, args.base)
    except ValueError as error:
        raise ax.ExperimentError(str(error))
    print(summary(results))
    print(f"  written: {out_dir}/results.json" +
          ("" if args.no_plot else ", dataset.png, fig5.png, fig9.png"))
    return 0


if __name__ == "__main__":
    ax.main_guard(main)
