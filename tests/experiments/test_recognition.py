#!/usr/bin/env python3
"""Paper Section V-B.1 through the aldmp package, reduced: 5 classes x 40 reaches at 500 Hz
(the full experiment: 5 x 161 at 1 kHz, docs/reproduction.md), N = 20, linear SVM trained on a
stratified 20 % of the unmodified movements, fixed seed.

Claims, in the paper's setting (forcing term scaled by g - y0, Eq. 3): both representations
classify the unmodified test movements (>= 95 %); with the speed multiplied by
2(t+1)exp((t+1)^2-2), AL-DMP stays >= 95 % and the standard DMP falls to <= 70 %. With the
library's default scaling (fixed) AL-DMP stays >= 95 % too and the DMP is >= 20 points below.
The AL-DMP weights of a movement at the two speeds agree (median within 1 %).
"""
import sys

import expectations

args = expectations.setup(__doc__)
import recognition  # noqa: E402

checks = expectations.Checks()
results = recognition.run_experiment(args.work_dir, per_class=40, seed=5, rate=500.0,
                                     basis=20, train_fraction=0.2, repeats=0, plot=False)
checks.check(not results["settings_refused"],
             f"no representation refused by aldmp fit: {results['settings_refused']}")
checks.check(results["settings"]["movements"] == 200 and
             results["main"]["al-dmp goal-offset"]["linear"]["test"] == 160,
             "200 movements, 160 of them in the test set")
for scaling in recognition.SCALINGS:
    al = results["main"][f"al-dmp {scaling}"]["linear"]
    dmp = results["main"][f"dmp {scaling}"]["linear"]
    checks.at_least(100 * al["unmodified"], 95, f"AL-DMP ({scaling}) unmodified accuracy", " %")
    checks.at_least(100 * dmp["unmodified"], 95, f"DMP ({scaling}) unmodified accuracy", " %")
    checks.at_least(100 * al["speed_modified"], 95,
                    f"AL-DMP ({scaling}) speed-modified accuracy", " %")
    if scaling == "goal-offset":
        checks.at_most(100 * dmp["speed_modified"], 70,
                       f"DMP ({scaling}) speed-modified accuracy", " %")
    else:
        checks.at_most(100 * dmp["speed_modified"], 100 * al["speed_modified"] - 20,
                       f"DMP ({scaling}) speed-modified accuracy vs AL-DMP's - 20", " %")
    checks.at_most(100 * results["weights"][f"al-dmp {scaling}"]["median_relative_difference"],
                   1.0, f"AL-DMP ({scaling}) median ||w_orig - w_mod|| / ||w_orig||", " %")
sys.exit(checks.finish())
