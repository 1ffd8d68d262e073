"""A small robustness campaign: the quarter car's LQR and H2 guaranteed-cost gains beyond their polytope.

    python examples/small_campaign.py

Writes results.csv, summary.txt and plots into ./small_campaign/.
"""
from pathlib import Path

from suspension_sim import api, resources

controllers = resources.folder("controllers")
scenarios = resources.folder("scenarios")
campaign = Path("small_campaign.toml")
campaign.write_text(f"""
description = "LQR and the ±20% H2 guaranteed-cost gain, at nominal, the vertices and 1.5x beyond"
scenario = "{scenarios / 'quarter_step_h2gc_20.toml'}"
controllers = ["{controllers / 'thesis_quarter_h2gc_20.json'}", "{controllers / 'thesis_quarter_lqr.json'}"]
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
