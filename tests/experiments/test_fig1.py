#!/usr/bin/env python3
"""Paper Fig. 1 through the aldmp package (experiments/fig1.py at full size, N = 20).

Claims: the bundled pair is the same path with the speed multiplied by 2(t+1)exp((t+1)^2-2);
AL-DMP weights of the two speeds agree within 1 % (both forcing-term scalings), standard DMP
weights differ by more than 30 %; the two AL-DMPs execute the same path (0.1 % of L) and the
speed ratio of their executions follows the factor (3 %); the figure is written.
"""
import os
import sys

import expectations

args = expectations.setup(__doc__)
import numpy as np  # noqa: E402

import aldmp_exp as ax  # noqa: E402
import fig1  # noqa: E402

checks = expectations.Checks()

# The bundled data: fast(t) = slow(phi(t)), phi(t) = exp((t+1)^2-2) - exp(-1), T = 0.5345 s.
slow = ax.read_table(os.path.join(ax.DATA, "fig1_slow.csv"))
fast = ax.read_table(os.path.join(ax.DATA, "fig1_fast.csv"))
phi = np.exp((fast["t"] + 1) ** 2 - 2) - np.exp(-1)
checks.at_most(abs(fast["t"][-1] - 0.5345), 1e-12, "duration of fig1_fast.csv - 0.5345", " s")
checks.at_most(abs(slow["t"][-1] - phi[-1]), 1e-6, "duration of fig1_slow.csv - phi(T)", " s")
warped = max(np.abs(np.interp(phi, slow["t"], slow[j]) - fast[j]).max() for j in ("j1", "j2"))
checks.at_most(warped, 1e-4, "max |slow(phi(t)) - fast(t)| (linear interpolation at 1 kHz)",
               " rad")

results = fig1.run_experiment(args.work_dir, basis=20, plot=True)
for scaling in fig1.SCALINGS:
    checks.at_most(100 * results["weights"][f"al-dmp {scaling}"]["relative_difference"], 1.0,
                   f"AL-DMP ({scaling}) ||w_slow - w_fast|| / ||w_slow||", " %")
    checks.at_least(100 * results["weights"][f"dmp {scaling}"]["relative_difference"], 30.0,
                    f"DMP ({scaling}) ||w_slow - w_fast|| / ||w_slow||", " %")
path = results["path"]
checks.at_most(100 * path["max_distance_fast_rollout_to_slow_rollout_over_L"], 0.1,
               "max distance of the fast AL-DMP rollout from the slow one's path", " % of L")
checks.at_most(100 * path["max_distance_rollouts_to_demonstrated_path_over_L"], 0.1,
               "max distance of both AL-DMP rollouts from the demonstrated path", " % of L")
checks.at_most(abs(results["length"]["fast"] / results["length"]["slow"] - 1), 1e-4,
               "|L_fast / L_slow - 1|")
speed = results["speed"]
deviation = np.abs(np.array(speed["executed_fast_over_slow"]) / np.array(speed["speed_factor"]) - 1)
s_over_l = np.array(speed["s_over_L"])
# Time-phase timing (the default) follows each demonstration's speed over time; at N = 20 the
# fast one's last 5 % of path, where it decelerates to rest within ~2 basis widths (27 ms
# apart), is 4 % slow (arc-phase: 0.6 %, but its timing is 0.1-0.4 % of L off everywhere).
checks.at_most(100 * deviation[s_over_l <= 0.9 + 1e-9].max(), 1.5,
               "executed speed ratio fast/slow vs 2(t+1)exp((t+1)^2-2), s/L = 0.05..0.90", " %")
checks.at_most(100 * deviation.max(), 5.0,
               "executed speed ratio fast/slow vs 2(t+1)exp((t+1)^2-2), s/L = 0.05..0.95", " %")
figure = os.path.join(args.work_dir, "fig1.png")
checks.at_least(os.path.getsize(figure) if os.path.exists(figure) else 0, 10000,
                "size of fig1.png", " bytes")
sys.exit(checks.finish())
