"""Closed-loop runner speed against ``mujoco.mj_step`` in a C loop, measured in the same run.

    python benchmarks/loop.py [--quick]

For the quarter and the full car (RK4, physics step 0.2 ms, controller every
1 ms, LQR state feedback, a road step), the cost per simulated physics step of

* ``mj_step(m, d, n)``: MuJoCo's own C loop, one simulation (the baseline);
* ``run_batch`` on one simulation (target: <= 1.3x the baseline);
* ``run_batch`` on 64 simulations on one thread, per simulation (target <= 1.1x),
  and on every core (wall time per simulation, for information);

each with the runner's two engines: ``compiled`` (the folded law in C
between ``mj_step`` calls, the default) and ``batch`` (numpy between
``mujoco.batch.Batch.step`` calls, the fallback and the path of every law
that does not fold).

Costs are CPU time of this process (``time.process_time``): on a shared
machine wall time mostly measures the other load.  Each runner run is timed
right after its baseline (one simulation: ``mj_step`` on one MjData; 64: on
64 MjData in turn, as long a run, so that it meets the same load); the
ratios are the median over ``--repeat`` such pairs, the µs the best run.
The all-cores column is wall time per simulation against the one-simulation
baseline.
"""
from __future__ import annotations

import argparse
import time
from pathlib import Path

import mujoco
import numpy as np

from suspension_sim import model as mj
from suspension_sim.artifact import load_artifact
from suspension_sim.controllers import from_artifact
from suspension_sim.runner import LoopSettings, run_batch

ROOT = Path(__file__).resolve().parent.parent
CASES = {"quarter car": ("thesis-quarter", "thesis_quarter_lqr"), "full car": ("thesis-full", "thesis_full_lqr")}
PHYSICS, CONTROL = 2e-4, 1e-3


def best(fn, repeat: int, clock=time.process_time) -> float:
    times = []
    for _ in range(repeat):
        start = clock()
        fn()
        times.append(clock() - start)
    return min(times)


def measure(name: str, artifact: str, duration: float, repeat: int) -> dict:
    cm = mj.compile_model(name, options=mj.PhysicsOptions(timestep=PHYSICS))
    ctl = from_artifact(load_artifact(ROOT / "controllers" / f"{artifact}.json"), name, cm.states, cm.actuators)
    settings = LoopSettings(duration=duration, control_step=CONTROL)
    N = int(round(duration / CONTROL))
    steps = N * int(round(CONTROL / PHYSICS))
    heights = np.full((N + 1, len(cm.disturbances)), 0.01)
    datas = [mujoco.MjData(cm.model) for _ in range(64)]

    def c_loop(n=1):
        for d in datas[:n]:
            mujoco.mj_resetDataKeyframe(cm.model, d, cm.key)
            mujoco.mj_step(cm.model, d, steps)

    many = [cm] * 64
    runs = {"c": c_loop}
    for engine in ("compiled", "batch"):
        runs[f"one {engine}"] = lambda e=engine: run_batch([cm], heights, ctl, settings, engine=e)
    runs["c64"] = lambda: c_loop(64)   # as long as the 64-simulation runs, so it meets the same load
    for engine in ("compiled", "batch"):
        runs[f"serial {engine}"] = lambda e=engine: run_batch(many, heights, ctl, settings, threads=1, engine=e)
    # interleaved, so that a burst of load elsewhere hits baseline and runner alike
    times = {name: [] for name in runs}
    for _ in range(repeat):
        for name, fn in runs.items():
            times[name].append(best(fn, 1))
    t = {name: np.array(v) / steps for name, v in times.items()}
    r = {"c": t["c"].min()}
    for engine in ("compiled", "batch"):
        r[f"one {engine}"] = t[f"one {engine}"].min()
        r[f"serial {engine}"] = t[f"serial {engine}"].min() / 64
        # each run against the baseline measured just before it; the median pair resists load bursts
        r[f"one {engine} ratio"] = float(np.median(t[f"one {engine}"] / t["c"]))
        r[f"serial {engine} ratio"] = float(np.median(t[f"serial {engine}"] / t["c64"]))
        r[f"wide {engine}"] = best(lambda: run_batch(many, heights, ctl, settings, engine=engine),
                                   max(1, repeat - 1), time.perf_counter) / steps / 64
    return r


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="shorter runs (noisier)")
    p.add_argument("--repeat", type=int, default=5)
    args = p.parse_args()
    duration = 0.5 if args.quick else 2.0
    print(f"RK4, physics {PHYSICS * 1e3:g} ms, control {CONTROL * 1e3:g} ms, {duration:g} s simulated; "
          f"{args.repeat} pairs; CPU µs per simulated physics step, best run (median ratio to its baseline); last column wall")
    print(f"{'model':<12} {'engine':<9} {'mj_step C loop':>15} {'runner, 1 sim':>20} "
          f"{'runner, 64 sims/1 thread':>26} {'64 sims, all cores':>20}")
    for label, (name, artifact) in CASES.items():
        r = measure(name, artifact, duration, args.repeat)
        cell = lambda key, target: f"{r[key] * 1e6:7.2f} ({r[key + ' ratio']:.2f}x{target})"
        for engine in ("compiled", "batch"):
            print(f"{label:<12} {engine:<9} {r['c'] * 1e6:15.2f} {cell('one ' + engine, ' ≤1.3'):>20} "
                  f"{cell('serial ' + engine, ' ≤1.1'):>26} "
                  f"{r['wide ' + engine] * 1e6:7.2f} ({r['wide ' + engine] / r['c']:.2f}x)")


if __name__ == "__main__":
    main()
