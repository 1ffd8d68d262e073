"""Cost per physics step of each tyre tier against the point tyre, measured in the same run.

    python benchmarks/tyres.py [--quick] [--repeat N]

For every model, RK4 and implicitfast at 0.2 ms: MuJoCo's own C loop
``mj_step(m, d, n)`` from the equilibrium keyframe on a raised road (1 cm;
the tyres loaded, the car moving), once with the point tyre (the baseline)
and once with the contact tyre, each contact run right after its baseline
so both meet the same load; the ratio is the median over ``--repeat``
pairs, the µs the best run.  Target (issue #17): <= 2x for the contact tier.
The bench's contact tier moves its plate between physics steps (``model.step``);
here its plate stands still, so its ratio is the physics alone.

The ring tier (target <= 10x at the 0.02 m grid) is timed as a run pays it:
``Run.simulate()`` of a scenario (the H2 gain over a 10 m, 2 cm bump at 10 m/s;
the bench: its static output feedback over a 1 s, 2 mm bump) at a 1 ms control
step, the loop, the controller and the moving road included, against the same
scenario on the point tier (which runs on the compiled C loop).  ``whole``:
the ring with its heightfields holding the whole road (``road_window = None``)
instead of the window the runner re-lays every control step; ``rolling``: the
car rolling over still strips (``rolling = true``; the thesis cars), each a window
of the road moved along every control step, and ``rolling whole``: the same with
the whole road in them; ``contact run``: the contact tier's run (both on the compiled C loop,
which moves every tier's roads).

Costs are CPU time of this process (``time.process_time``), per simulated
physics step.
"""
from __future__ import annotations

import argparse
import time
import tomllib
from dataclasses import replace

import mujoco
import numpy as np

from suspension_sim import model as mj
from suspension_sim import resources
from suspension_sim.scenario import build_run, parse_scenario

NAMES = ("thesis-quarter", "thesis-half", "thesis-full", "quanser-bench")
PHYSICS, CONTROL = 2e-4, 1e-3


def loaded(name: str, tyre: str, integrator: str) -> tuple[mj.CompiledModel, mujoco.MjData]:
    cm = mj.compile_model(name, options=mj.PhysicsOptions(tyre=tyre, integrator=integrator, timestep=PHYSICS))
    d = mujoco.MjData(cm.model)
    mj.reset_to_equilibrium(cm, d)
    road = 0.0 if cm.model.na else 0.01      # the bench's ctrl is a road velocity: keep it still
    mj.set_controls(cm, d, np.full(len(cm.disturbances), road), np.zeros(len(cm.actuators)))
    return cm, d


def cost(cm: mj.CompiledModel, d: mujoco.MjData, steps: int) -> float:
    """CPU seconds per physics step of ``mj_step(m, d, steps)``."""
    mj.reset_to_equilibrium(cm, d)
    start = time.process_time()
    mujoco.mj_step(cm.model, d, nstep=steps)
    return (time.process_time() - start) / steps


RING_SCENARIO = """
[model]
name = "{model}"
[physics]
timestep = {physics}
integrator = "{integrator}"
tyre = "{tyre}"
rolling = {rolling}
[road]
kind = "bump"
{road}
time = 0.2
[controller]
kind = "artifact"
path = "{controller}"
[timing]
control_step = {control}
duration = {duration}
"""
CONTROLLERS = {"thesis-quarter": "thesis_quarter_h2gc_20.json", "thesis-half": "thesis_half_h2gc_20.json",
               "thesis-full": "thesis_full_h2gc_50.json", "quanser-bench": "paper_bench_sof.json"}
BUMPS = {"quanser-bench": "amplitude = 0.002\nlength = 1.0\nspeed = 1.0"}   # the others: 2 cm over 10 m at 10 m/s


def ring_run(name: str, integrator: str, tyre: str, duration: float, window: bool = True, rolling: bool = False):
    """A scenario run (not yet simulated) of the runner: the H2 gain over a 10 m, 2 cm bump at 10 m/s; on the
    ring, with its heightfields a window of the road (the runner's default) or the whole road, the car still
    or rolling."""
    road = BUMPS.get(name, "amplitude = 0.02\nlength = 10.0\nspeed = 10.0")
    text = RING_SCENARIO.format(model=name, physics=PHYSICS, integrator=integrator, tyre=tyre, control=CONTROL,
                                road=road, duration=duration, rolling=str(rolling).lower(),
                                controller=resources.folder("controllers") / CONTROLLERS[name])
    whole = lambda model, values, physics: mj.compile_model(model, values, replace(physics, road_window=None))
    return build_run(parse_scenario(tomllib.loads(text)), compiler=mj.compile_model if window else whole)


def run_cost(run) -> float:
    """CPU seconds per physics step of ``run.simulate()``: what a run pays, the loop, the controller and the
    ring's road included."""
    start = time.process_time()
    trajectories = run.simulate()
    spent = time.process_time() - start
    assert all(st.ok for st in trajectories.status)
    return spent / (trajectories.t[-1] / PHYSICS)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="0.4 s simulated per run instead of 2 s")
    p.add_argument("--repeat", type=int, default=5)
    a = p.parse_args(argv)
    steps = round((0.4 if a.quick else 2.0) / PHYSICS)
    print(f"{'model':16s} {'integrator':12s} {'point µs':>9s} {'contact µs':>11s} {'ratio':>6s}  (target <= 2x)")
    for name in NAMES:
        for integrator in ("RK4", "implicitfast"):
            point, contact = loaded(name, "point", integrator), loaded(name, "contact", integrator)
            pairs = [(cost(*point, steps), cost(*contact, steps)) for _ in range(a.repeat)]
            ratio = float(np.median([c / b for b, c in pairs]))
            print(f"{name:16s} {integrator:12s} {min(b for b, _ in pairs) * 1e6:9.2f} "
                  f"{min(c for _, c in pairs) * 1e6:11.2f} {ratio:5.2f}x")
    duration = 0.4 if a.quick else 1.5
    print(f"\n{'ring tier':16s} {'integrator':12s} {'point µs':>9s} {'ring µs':>9s} {'ratio':>6s} {'whole':>7s} "
          f"{'rolling':>8s} {'rolling whole':>13s} {'contact run':>11s}  (target <= 10x; runs at a "
          f"{CONTROL * 1e3:g} ms control step)")
    for name in NAMES:
        for integrator in ("RK4", "implicitfast"):
            runs = [ring_run(name, integrator, "point", duration), ring_run(name, integrator, "ring", duration),
                    ring_run(name, integrator, "ring", duration, window=False)]
            if name != "quanser-bench":     # nothing travels on the bench
                runs += [ring_run(name, integrator, "ring", duration, rolling=True),
                         ring_run(name, integrator, "ring", duration, window=False, rolling=True)]
            runs.append(ring_run(name, integrator, "contact", duration))
            costs = [[run_cost(r) for r in runs] for _ in range(a.repeat)]
            ratio = lambda i: f"{np.median([c[i] / c[0] for c in costs]):.2f}x" if i < len(runs) - 1 else "-"
            contact = f"{np.median([c[-1] / c[0] for c in costs]):.2f}x"
            print(f"{name:16s} {integrator:12s} {min(c[0] for c in costs) * 1e6:9.2f} "
                  f"{min(c[1] for c in costs) * 1e6:9.2f} {ratio(1):>6s} {ratio(2):>7s} {ratio(3):>8s} {ratio(4):>13s}"
                  f" {contact:>11s}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
