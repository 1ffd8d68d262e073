"""Campaign speed: simulated physics steps per second per core, against ``mujoco.rollout``.

    python benchmarks/campaign.py [--quick]

On the thesis quarter and full car (RK4, physics 0.2 ms, controller 1 ms,
a road step, H2 guaranteed-cost / LQR state feedback):

* ``rollout``: ``mujoco.rollout.rollout`` over ``nsim`` simulations, open
  loop (constant controls), one thread: MuJoCo's C speed, the baseline;
* ``campaign``: one campaign batch (``campaign.run_job``: compile, closed
  loop through ``run_batch``, metrics, ISO 2631 weighting, rows) over the
  same ``nsim`` simulations on one thread.  Target: >= 0.8x rollout;
* two workers against one: ``4`` batches through the local process pool
  with 1 and with 2 workers.  Target: >= 1.8x (needs two idle cores).

Each figure is the best of ``--repeat`` runs (other load only adds time).
A worker keeps the models it compiled (every batch of a campaign runs the
same parameter points), so the best campaign run is the loop and metrics
alone, as every batch after a worker's first is.
The machine this was written on was shared with other jobs: the figures
it printed there are lower bounds.
"""
from __future__ import annotations

import argparse
import dataclasses
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))   # run from a checkout, installed or not

import mujoco
import numpy as np
from mujoco import rollout

from suspension_sim import campaign as cp
from suspension_sim import model as mj

ROOT = Path(__file__).resolve().parent.parent
CASES = {"quarter car": ("thesis-quarter", "thesis_quarter_h2gc_20", {"M_s": 0.2, "M_c": 0.2, "K_p": 0.2}),
         "full car": ("thesis-full", "thesis_full_h2gc_50", {"K_p": 0.5, "M_c": 0.5})}
PHYSICS, CONTROL = 2e-4, 1e-3


def best(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return min(times)


def campaign_data(name, artifact, unc, duration, interior):
    return {"controllers": [str(ROOT / "controllers" / f"{artifact}.json")], "baselines": False,
            "model": {"name": name}, "road": {"kind": "step", "amplitude": 0.01},
            "physics": {"timestep": PHYSICS},
            "timing": {"control_step": CONTROL, "duration": duration},
            "points": {"uncertainty": unc, "interior": interior}}


def measure(label, name, artifact, unc, duration, interior, repeat) -> dict:
    c = cp.parse_campaign(campaign_data(name, artifact, unc, duration, interior))
    job = dataclasses.replace(cp.jobs(c)[0], threads=1)
    nsim = len(job.keys)
    steps = nsim * int(round(duration / PHYSICS))
    models = [mj.compile_model(name, p.values, mj.PhysicsOptions(timestep=PHYSICS)) for p in c.points]
    m0 = models[0]
    data = mujoco.MjData(m0.model)
    mujoco.mj_resetDataKeyframe(m0.model, data, m0.key)
    mujoco.mj_forward(m0.model, data)
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    state0 = np.zeros(mujoco.mj_stateSize(m0.model, spec))
    mujoco.mj_getState(m0.model, data, state0, spec)
    ctrl = np.tile(data.ctrl, (nsim, 1, 1))
    nstep = int(round(duration / PHYSICS))
    roll = best(lambda: rollout.rollout([c.model for c in models], [data], np.tile(state0, (nsim, 1)),
                                        ctrl, nstep=nstep), repeat)
    camp = best(lambda: cp.run_job(job), repeat)
    return {"case": label, "nsim": nsim, "rollout": steps / roll, "campaign": steps / camp}


def scaling(duration, repeat) -> tuple[float, float]:
    name, artifact, unc = CASES["quarter car"]
    data = campaign_data(name, artifact, unc, duration, 8)
    data["roads"] = {"amplitude": [0.005, 0.01, 0.015, 0.02]}
    c = cp.parse_campaign(data)
    todo = cp.jobs(c)
    t = {}
    for workers in (1, 2):
        t[workers] = best(lambda: cp.run_pool(todo, workers, lambda rows: None), repeat)
    return t[1], t[2]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="short runs, one repeat")
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    duration, repeat = (0.5, 1) if args.quick else (2.0, args.repeat)
    print(f"{'case':<12} {'nsim':>5} {'rollout steps/s':>16} {'campaign steps/s':>17} {'ratio':>6}  (one core)")
    for label, (name, artifact, unc) in CASES.items():
        r = measure(label, name, artifact, unc, duration, 16, repeat)
        print(f"{label:<12} {r['nsim']:>5} {r['rollout']:>16.3g} {r['campaign']:>17.3g} "
              f"{r['campaign'] / r['rollout']:>6.2f}  (target >= 0.8)")
    one, two = scaling(duration, repeat)
    print(f"4 batches: 1 worker {one:.2f} s, 2 workers {two:.2f} s: speed-up {one / two:.2f}x (target >= 1.8)")


if __name__ == "__main__":
    main()
