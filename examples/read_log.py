"""Read a run log into numpy arrays and plot it.

    python examples/read_log.py [RUN.mcap]

Without an argument it first runs the shipped quarter-car scenario to make one.
"""
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

from suspension_sim import api

path = sys.argv[1] if len(sys.argv) > 1 else api.run("quarter_step_lqr_20", log="quarter.mcap").log
log = api.read_log(path)
tr = log.trajectories                          # numpy arrays, (simulations, samples, ...)
plant = api.plant(log.metadata["scenario"]["model"])
travel = plant.signals()["travel"].C          # the same signal maps the loop measures through

fig, ax = plt.subplots(figsize=(7, 3.5))
for i, label in enumerate(tr.labels):
    ax.plot(tr.t, 1000 * tr.x[i] @ travel, lw=1.5 if i == 0 else 0.6, label=label if i == 0 else None,
            color="C0" if i == 0 else "0.6")
ax.set_xlabel("time (s)")
ax.set_ylabel("suspension travel (mm)")
ax.set_title(f"{log.metadata['scenario']['name']}: nominal (blue) and every vertex (grey)")
ax.legend()
fig.tight_layout()
fig.savefig("travel.png", dpi=120)
print(f"read {path}: {tr.x.shape[0]} simulations x {tr.x.shape[1]} samples; wrote travel.png")
