"""A small robustness campaign: the quarter car's LQR and H2 guaranteed-cost gains beyond their polytope, and a
gain of your own (an imported LTI controller: here a static gain on the four plant states).

    python examples/small_campaign.py

Writes results.csv, summary.txt and plots into ./small_campaign/.
"""
from pathlib import Path

import numpy as np

from suspension_sim import api, imported, resources

controllers = resources.folder("controllers")
scenarios = resources.folder("scenarios")
# your own controller: u = K x on the measured states y_s, y_c, dy_s, dy_c (N, positive pushes the body up)
K = np.array([[40000.0, -30000.0, 1500.0, -4500.0]])
imported.save(imported.LTIController(np.zeros((0, 0)), np.zeros((0, 4)), np.zeros((1, 0)), K, None,
                                     ("y_s", "y_c", "dy_s", "dy_c"), ("u",), unit="N", sign=1, name="my_gain"),
              "my_gain.json")
campaign = Path("small_campaign.toml")
campaign.write_text(f"""
description = "LQR and the ±20% H2 guaranteed-cost gain, at nominal, the vertices and 1.5x beyond"
scenario = "{scenarios / 'quarter_step_h2gc_20.toml'}"
controllers = ["{controllers / 'thesis_quarter_h2gc_20.json'}", "{controllers / 'thesis_quarter_lqr.json'}",
               {{kind = "lti", path = "my_gain.json"}}]
[timing]
duration = 1.0
control_step = 1e-3
[points]
vertices = true
interior = 0
scale = [1.5]
""")
outcome = api.run_campaign(campaign, "small_campaign", workers=1)
print(f"{outcome.ran} simulations; summary in small_campaign/summary.txt")
print(Path("small_campaign/summary.txt").read_text()[:1500])
