"""The package and the CLI are the same library: `aldmp fit` files equal aldmp.fit to the bit."""
import os
import subprocess

import numpy as np

import aldmp
from conftest import DATA


def test_fit_equals_cli_to_the_last_bit(aldmp_cli, tmp_path):
    for name, options, flags in [
        ("curve2d", {"basis": 30}, []),
        ("arm7", {"basis": 50, "kind": "dmp", "scaling": "goal-offset"},
         ["--basis", "50", "--kind", "dmp", "--scaling", "goal-offset"]),
        ("viapoint3d", {"basis": 15, "alpha_x": 3.0, "metric": [1.0, 2.0, 0.5]},
         ["--basis", "15", "--alpha-x", "3", "--metric", "1,2,0.5"]),
    ]:
        csv = os.path.join(DATA, f"{name}.csv")
        cli_file = tmp_path / f"{name}.yaml"
        subprocess.run([aldmp_cli, "fit", csv, "-o", str(cli_file), "--no-assess", *flags],
                       check=True, capture_output=True)
        demo = aldmp.read_csv(csv)
        ours = aldmp.fit(demo.time, demo.positions, name=name, **options)
        theirs = aldmp.load(str(cli_file))
        for field in ("weights", "speed_weights", "accel_weights", "start", "goal", "centers",
                      "widths", "start_tangent", "metric"):
            np.testing.assert_array_equal(getattr(ours, field), getattr(theirs, field), field)
        assert ours.weights.tobytes() == theirs.weights.tobytes()
        assert (ours.duration, ours.length) == (theirs.duration, theirs.length)
        assert ours == theirs
        # Primitive.save writes the CLI's file byte for byte.
        ours.save(str(tmp_path / "ours.yaml"))
        assert (tmp_path / "ours.yaml").read_bytes() == cli_file.read_bytes()


def test_features_equal_cli_table(aldmp_cli, tmp_path):
    paths = []
    for name in ("curve2d", "pause2d"):
        paths.append(str(tmp_path / f"{name}.yaml"))
        subprocess.run([aldmp_cli, "fit", os.path.join(DATA, f"{name}.csv"), "-o", paths[-1],
                        "--basis", "8", "--no-assess"], check=True, capture_output=True)
    subprocess.run([aldmp_cli, "features", *paths, "-o", str(tmp_path / "f.csv")], check=True)
    table = np.loadtxt(tmp_path / "f.csv", delimiter=",", skiprows=1,
                       usecols=range(1, 1 + 2 * 8), ndmin=2)
    ours = aldmp.features([aldmp.load(p) for p in paths])
    assert ours.shape == (2, 16)
    np.testing.assert_array_equal(ours, table)  # 17 significant digits: exact


def test_rollout_equals_cli_rollout(aldmp_cli, tmp_path):
    primitive_file = tmp_path / "curve2d.yaml"
    subprocess.run([aldmp_cli, "fit", os.path.join(DATA, "curve2d.csv"), "-o",
                    str(primitive_file), "--no-assess"], check=True, capture_output=True)
    subprocess.run([aldmp_cli, "rollout", str(primitive_file), "-o", str(tmp_path / "r.csv"),
                    "--quiet"], check=True)
    with open(tmp_path / "r.csv") as f:
        lines = [line for line in f if line.strip() and not line.startswith("#")]
    header = lines[0].strip().split(",")
    table = np.loadtxt(lines[1:], delimiter=",", ndmin=2)
    trajectory = aldmp.rollout(aldmp.load(str(primitive_file)))
    assert len(trajectory) == table.shape[0]
    column = {name: table[:, j] for j, name in enumerate(header)}
    # The CLI writes 17 significant digits: the same doubles.
    for name, ours in [("t", trajectory.t), ("phase", trajectory.phase), ("s", trajectory.s),
                       ("sdot", trajectory.sdot)]:
        np.testing.assert_array_equal(ours, column[name], name)
    for prefix, block in [("pos", trajectory.position), ("vel", trajectory.velocity),
                          ("acc", trajectory.acceleration)]:
        for j in range(block.shape[1]):
            np.testing.assert_array_equal(block[:, j], column[f"{prefix}_{j + 1}"], prefix)
