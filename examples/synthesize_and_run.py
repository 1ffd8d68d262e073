"""Synthesize the thesis's quarter-car H2 guaranteed-cost controller and run it in MuJoCo.

    python examples/synthesize_and_run.py

The spec and the scenario are shipped with the package, so this runs from any folder.
"""
from suspension_sim import api

artifact = api.synthesize("thesis_quarter_h2gc_20")       # LMIs solved, then verified independently
print(f"{artifact.name}: bound {artifact.bound:.4f} over the ±20% polytope "
      f"(largest vertex norm {max(artifact.vertex_norms):.4f})")

result = api.run("quarter_step_h2gc_20", controller=artifact, log="quarter_h2gc.mcap")
worst = max(result.metrics, key=lambda m: m.peak_body_acceleration)
print(f"{len(result.metrics)} simulations; worst peak body acceleration {worst.peak_body_acceleration:.3f} m/s^2 "
      f"at {worst.label}")
print(f"log: {result.log} (open it in Foxglove, or: suspension-sim report {result.log})")
