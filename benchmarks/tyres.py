"""Cost per physics step of each tyre tier against the point tyre, measured in the same run.

    python benchmarks/tyres.py [--quick] [--repeat N]

For every model, RK4 and implicitfast at 0.2 ms: MuJoCo's own C loop
``mj_step(m, d, n)`` from the equilibrium keyframe on a raised road (1 cm;
the tyres loaded, the car moving), once with the point tyre (the baseline)
and once with the contact tyre, each contact run right after its baseline
so both meet the same load; the ratio is the median over ``--repeat``
pairs, the µs the best run.  Target (issue #17): <= 2x for the contact tier.
The ring tier's table adds the rolling ring (``rolling = true``: the car rolls
over still strips, its rings spinning with friction), its ratio against the
same point-tier runs.

Costs are CPU time of this process (``time.process_time``).  The bench's
contact tier moves its plate between physics steps in Python
(``model.step``); here its plate stands still, so its ratio is the physics
alone.
"""
from __future__ import annotations

import argparse
import time

import mujoco
import numpy as np

from suspension_sim import model as mj

NAMES = ("thesis-quarter", "thesis-half", "thesis-full", "quanser-bench")
PHYSICS = 2e-4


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


def ring_cost(name: str, integrator: str, tyre: str, steps: int) -> float:
    """CPU seconds per physics step of a Python ``mj_step`` loop moving the road (ring), the car (rolling,
    at 10 m/s over still strips) or nothing (point)."""
    rolls = tyre == "rolling"
    options = mj.PhysicsOptions(tyre="ring" if rolls else tyre, integrator=integrator, timestep=PHYSICS,
                                rolling=rolls, speed=10.0 if rolls else None)
    cm = mj.compile_model(name, options=options)
    d = mujoco.MjData(cm.model)
    mj.reset_to_equilibrium(cm, d)
    m = cm.model
    if rolls:
        mj.set_road_position(cm, d, 0.0)
    start = time.process_time()
    for k in range(steps):
        if tyre == "ring":
            mj.set_road_position(cm, d, 10.0 * k * PHYSICS)
        else:
            d.ctrl[0] = 0.0
        mujoco.mj_step(m, d)
    return (time.process_time() - start) / steps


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
    print(f"\n{'ring tier':16s} {'integrator':12s} {'point µs':>9s} {'ring µs':>11s} {'ratio':>6s} "
          f"{'rolling µs':>11s} {'ratio':>6s}  (target <= 10x)")
    for name in NAMES[:3]:   # the bench has no ring, and nothing travels on it
        for integrator in ("RK4", "implicitfast"):
            runs = [[ring_cost(name, integrator, tyre, steps) for tyre in ("point", "ring", "rolling")]
                    for _ in range(a.repeat)]
            best = np.min(runs, axis=0) * 1e6
            ring, roll = (float(np.median([r[i] / r[0] for r in runs])) for i in (1, 2))
            print(f"{name:16s} {integrator:12s} {best[0]:9.2f} {best[1]:11.2f} {ring:5.2f}x "
                  f"{best[2]:11.2f} {roll:5.2f}x")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
