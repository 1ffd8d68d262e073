"""The physics step chosen by accuracy (issue #16).

    python benchmarks/accuracy.py [--model quarter|bench|half|full] [--quick] [--json OUT]

For every model (quarter, bench, half, full car), integrator (RK4,
implicitfast, Euler) and physics step ``1 ms / n`` (``n`` in ``STEPS``:
the 1 ms control step stays a whole multiple of it), the shipped scenarios
and one variant per nonlinearity run through the project's runner (real
MuJoCo, the scenario's own controller and road), and every metric the run
report shows is compared with a converged reference:

* reference: RK4 at ``1 ms / REFERENCE`` (50 µs); its convergence is shown
  by RK4 at twice that step (``check``): for any integrator of order >= 1
  the reference's own error is at most about that difference, which the
  output prints beside the tolerance;
* error of a metric: ``|m - m_ref| / max(|m_ref|, FLOOR[metric])``.  The
  floors are absolute scales for metrics that can be about 0 (no lift-off,
  a tiny travel): 0.01 m/s^2, 0.1 mm, 0.001 of the static tyre load, and
  1 s for the lift-off time.  The lift-off time counts control samples
  (1 ms each), so with its 1 s floor a tolerance of 1e-4 means *the same
  number of samples*;
* a case passes at a step when every simulation of it is ok (no divergence,
  no MuJoCo warning) and every metric of every simulation is within
  ``TOLERANCE`` (1e-4).

Cases: the shipped scenarios of the model (every simulation: nominal and
vertices), and, at nominal, the model's first scenario in the linear regime
(tyres bilateral, no bump stops) and with one nonlinearity at a time: tyre
lift-off (a larger road input), bump stops (the stops moved in to 60% of the
linear peak travel), a force limit (at the static force plus 60% of the
linear peak dynamic force) and a 5 ms actuator lag.  Each variant checks that
its nonlinearity acted in the reference run and says so.

The recommended default step of a model is the largest RK4 step at which
every *shipped* scenario of that model passes; the variants show what each
nonlinearity does to that choice.  It is ``suspension_sim.timestep.DEFAULT_STEP``,
the step a scenario without ``physics.timestep`` runs at, reduced per batch
where a point far outside the polytope is stiffer (the passive quarter car
at M_s x0.01 diverges at 1 ms: its batch runs at 1/19 ms).
``--throughput`` prints how much each shipped scenario's metrics move from
0.2 ms to the defaults (or given steps), and the shipped campaigns' CPU time
at 0.2 ms and at their automatic steps, in one run.  Nothing here is a test:
tests/test_accuracy.py asserts the claims at the measured tolerances.
"""
from __future__ import annotations

import argparse
import copy
import json
import os
import sys
import time
from dataclasses import dataclass, replace
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))   # run from a checkout, installed or not

import numpy as np  # noqa: E402

from suspension_sim import metrics  # noqa: E402
from suspension_sim.config import load_toml  # noqa: E402
from suspension_sim.model import probes  # noqa: E402
from suspension_sim.resources import folder  # noqa: E402
from suspension_sim.runner import run_batch  # noqa: E402
from suspension_sim.scenario import build_run, parse_scenario  # noqa: E402
from suspension_sim.timestep import DEFAULT_STEP  # noqa: E402

CONTROL_STEP = 1e-3
STEPS = (1, 2, 4, 5, 10)            # physics step = CONTROL_STEP / n
INTEGRATORS = ("RK4", "implicitfast", "Euler")
REFERENCE = 20                      # the reference: RK4 at CONTROL_STEP / REFERENCE (50 µs)
CHECK = REFERENCE // 2              # its convergence check: RK4 at twice the reference's step
TOLERANCE = 1e-4

#: metric -> absolute floor of the denominator (see the module docstring)
FLOOR = {
    "peak_body_acceleration": 1e-2,     # m/s^2
    "rms_body_acceleration": 1e-2,      # m/s^2
    "peak_travel": 1e-4,                # m
    "peak_tyre_deflection": 1e-4,       # m
    "dynamic_load_ratio": 1e-3,         # of the static tyre load
    "lift_off_time": 1.0,               # s: with 1e-4, the same number of 1 ms samples
}
METRICS = tuple(FLOOR)

#: model -> its shipped scenarios (file stems); the first is the base of the variants
MODELS = {
    "quarter": ("quarter_step_h2gc_20", "quarter_step_h2gc_50", "quarter_step_lqr_20", "quarter_step_lqr_50"),
    "bench": ("bench_sof_15s",),
    "half": ("half_step_h2gc_20",),
    "full": ("full_bump_50", "full_bump_dd_failed", "full_bump_td_failed"),
}
#: model -> road amplitude factor that lifts a wheel off in the lift-off variant
LIFT_OFF_SCALE = {"quarter": 10.0, "bench": 2.0, "half": 5.0, "full": 3.0}
LAG = 5e-3
VARIANTS = ("linear", "lift-off", "bump stops", "force limit", "lag")


@dataclass
class Case:
    """One scenario (as a TOML table) whose metrics are compared across physics steps."""

    model: str
    name: str
    data: dict
    file: str
    kind: str = "shipped"        # "shipped" or one of VARIANTS
    expect: str = ""             # what the reference run must show for a variant to count

    def scenario(self, integrator: str, n: int):
        data = copy.deepcopy(self.data)
        data.setdefault("physics", {}).update(integrator=integrator, timestep=CONTROL_STEP / n)
        return parse_scenario(data, name=self.name, file=self.file)


def _load(name: str) -> tuple[dict, str]:
    path = folder("scenarios") / f"{name}.toml"
    return load_toml(path), str(path)


def run_case(case: Case, integrator: str, n: int) -> tuple[list[metrics.Metrics], float]:
    """The case's metrics at one integrator and step, and the CPU seconds it took."""
    s = case.scenario(integrator, n)
    r = build_run(s)
    start = time.process_time()
    tr = run_batch(r.models, r.heights, r.controller, s.loop, s.actuator, labels=r.labels)
    cpu = time.process_time() - start
    return metrics.compute(tr, [probes(m) for m in r.models]), cpu


def errors(ms: list[metrics.Metrics], ref: list[metrics.Metrics]) -> dict[str, float]:
    """Worst error of each metric over the simulations (inf where a simulation is not ok)."""
    out = {}
    for key in METRICS:
        worst = 0.0
        for m, r in zip(ms, ref):
            if not (m.ok and r.ok):
                worst = float("inf")
                break
            a, b = getattr(m, key), getattr(r, key)
            worst = max(worst, abs(a - b) / max(abs(b), FLOOR[key]))
        out[key] = worst
    return out


def variants(model: str) -> list[Case]:
    """The nominal point of the model's first scenario, linear and with one nonlinearity at a time."""
    base, file = _load(MODELS[model][0])
    base = copy.deepcopy(base)
    base.get("model", {}).pop("uncertainty", None)
    linear = copy.deepcopy(base)
    linear["physics"] = dict(unilateral_tyre=False, travel_limits=False)
    lin = Case(model, f"{model} linear", linear, file, "linear", "bilateral tyres, no stops, no limit")
    ref_lin, _ = run_case(lin, "RK4", 10)   # only sizes the variants
    m = ref_lin[0]
    out = [lin]

    lift = copy.deepcopy(base)
    lift["physics"] = dict(unilateral_tyre=True, travel_limits=False)
    road = lift["road"]
    amp = road["amplitude"]
    road["amplitude"] = [a * LIFT_OFF_SCALE[model] for a in amp] if isinstance(amp, list) else amp * LIFT_OFF_SCALE[model]
    out.append(Case(model, f"{model} lift-off", lift, file, "lift-off", "lift_off_time > 0"))

    stops = copy.deepcopy(base)
    stops["physics"] = dict(unilateral_tyre=False, travel_limits=True, travel_limit=0.6 * m.peak_travel)
    out.append(Case(model, f"{model} bump stops", stops, file, "bump stops", "peak_travel > travel_limit"))

    limit = copy.deepcopy(base)
    limit["physics"] = dict(unilateral_tyre=False, travel_limits=False)
    static = _static_strut_force(lin)
    limit.setdefault("actuator", {})["force_limit"] = static + 0.6 * (m.peak_actuator_force - static)
    out.append(Case(model, f"{model} force limit", limit, file, "force limit", "saturation_time > 0"))

    lag = copy.deepcopy(base)
    lag["physics"] = dict(unilateral_tyre=False, travel_limits=False)
    lag.setdefault("actuator", {})["lag"] = LAG
    out.append(Case(model, f"{model} lag", lag, file, "lag", f"lag {LAG * 1e3:g} ms"))
    return out


def _static_strut_force(case: Case) -> float:
    r = build_run(case.scenario("RK4", 1))
    return float(np.abs(probes(r.models[0]).strut_static).max())


def acted(case: Case, ref: list[metrics.Metrics]) -> bool:
    """Did the variant's nonlinearity act in its reference run (and the linear one stay linear)?"""
    m = ref[0]
    if case.kind == "linear":       # bilateral tyres may pull (counted as lift-off), nothing else acts
        return m.travel_limit is None and m.saturation_time == 0
    if case.kind == "lift-off":
        return m.lift_off_time > 0
    if case.kind == "bump stops":
        return m.travel_limit is not None and m.peak_travel > m.travel_limit
    if case.kind == "force limit":
        return m.saturation_time > 0
    return True


def measure(case: Case, steps=STEPS, integrators=INTEGRATORS, log=print) -> dict:
    """Reference, its check, and the worst error of each metric at every integrator and step."""
    start = time.perf_counter()
    ref, ref_cpu = run_case(case, "RK4", REFERENCE)
    chk, _ = run_case(case, "RK4", CHECK)
    row = dict(model=case.model, case=case.name, kind=case.kind, nsim=len(ref), reference_cpu=ref_cpu,
               check=errors(chk, ref), acted=acted(case, ref), expect=case.expect,
               reference=[m.to_json() for m in ref], errors={})
    log(f"  {case.name:<28} {len(ref):2d} sim(s); reference converged to {max(row['check'].values()):.1e}"
        + ("" if row["acted"] else f"  (NOT ACTIVE: {case.expect})"))
    for integ in integrators:
        for n in steps:
            ms, cpu = (chk, None) if (integ, n) == ("RK4", CHECK) else run_case(case, integ, n)
            err = errors(ms, ref)
            row["errors"][f"{integ} {n}"] = dict(integrator=integ, n=n, step=CONTROL_STEP / n, cpu=cpu,
                                                 worst=max(err.values()), metrics=err)
    rk4 = " ".join(f"{row['errors'][f'RK4 {n}']['worst']:.1e}" for n in steps if f"RK4 {n}" in row["errors"])
    log(f"    worst error of RK4 at 1 ms / {steps}: {rk4}  ({time.perf_counter() - start:.0f} s wall)")
    return row


def largest_passing(row: dict, integrator: str) -> float | None:
    """The largest step of ``integrator`` whose worst error is within TOLERANCE, and every smaller too."""
    best = None
    for n in sorted({e["n"] for e in row["errors"].values()}, reverse=True):     # small steps first
        e = row["errors"][f"{integrator} {n}"]
        if e["worst"] > TOLERANCE:
            break
        best = e["step"]
    return best


def _ms(step: float | None) -> str:
    return "none" if step is None else f"{step * 1e3:g} ms"


def table(rows: list[dict]) -> str:
    """Per case: worst error at each RK4 step, the largest passing step of each integrator, the binding metric."""
    steps = sorted({e["n"] for r in rows for e in r["errors"].values()})
    head = ["case", "ref. conv."] + [f"RK4 {_ms(CONTROL_STEP / n)}" for n in steps] + \
        [f"largest {i}" for i in INTEGRATORS] + ["binding at RK4 1 ms"]
    lines = [head]
    for r in rows:
        e1 = r["errors"].get("RK4 1")
        binding = max(e1["metrics"], key=e1["metrics"].get) if e1 else ""
        lines.append([r["case"] + ("" if r["acted"] else " (inactive)"), f"{max(r['check'].values()):.0e}"]
                     + [f"{r['errors'][f'RK4 {n}']['worst']:.1e}" for n in steps]
                     + [_ms(largest_passing(r, i)) for i in INTEGRATORS] + [binding])
    widths = [max(len(line[i]) for line in lines) for i in range(len(head))]
    return "\n".join("  ".join(c.ljust(w) for c, w in zip(line, widths)) for line in lines)


def defaults(rows: list[dict]) -> dict[str, float | None]:
    """Per model: the largest RK4 step at which every shipped scenario passes."""
    out = {}
    for model in MODELS:
        shipped = [r for r in rows if r["model"] == model and r["kind"] == "shipped"]
        if shipped:
            steps = [largest_passing(r, "RK4") for r in shipped]
            out[model] = None if None in steps else min(steps)
    return out


#: the shipped campaigns, timed for the throughput ratio
CAMPAIGNS = ("quarter_beyond_polytope", "full_car_h2_vs_lqr", "bench_sof_derating")
BEFORE = 2e-4      # the physics step every scenario ran at before issue #16


def throughput(name: str, jobs_max: int | None = None, log=print) -> dict:
    """CPU seconds of a campaign's batches at ``BEFORE`` and at the automatic step, in turns.

    Each batch runs at both one after the other (one thread, this process), so both see the same load;
    the model compiles are included.  "after" is the batch as the campaign runs it: the shipped
    campaigns set no physics step, so each batch gets :func:`suspension_sim.timestep.choose`'s.
    """
    from suspension_sim import campaign as cp

    c = cp.load_campaign(folder("campaigns") / f"{name}.toml")
    model = c.base["model"]["name"]
    todo = cp.jobs(c)[:jobs_max]
    cpu = {"before": 0.0, "after": 0.0}
    sims, steps = 0, {}
    for job in todo:
        before = copy.deepcopy(dict(job.data))
        before.setdefault("physics", {})["timestep"] = BEFORE
        step = job.build().step
        steps[job.controller] = steps.get(job.controller, set()) | {step.step}
        for when, j in (("before", replace(job, data=before)), ("after", job)):
            start = time.process_time()
            rows = cp.run_job(j)
            cpu[when] += time.process_time() - start
        sims += len(rows)
    chosen = {k: sorted(v) for k, v in steps.items()}
    out = dict(campaign=name, model=model, batches=len(todo), simulations=sims, before_step=BEFORE,
               after_steps=chosen, cpu_before=cpu["before"], cpu_after=cpu["after"],
               ratio=cpu["before"] / cpu["after"])
    shown = ", ".join(f"{k} {'/'.join(f'{h * 1e3:.4g}' for h in v)} ms" for k, v in chosen.items())
    log(f"  {name:<26} {len(todo)} batches, {sims} simulations: {cpu['before']:.1f} s CPU at "
        f"{BEFORE * 1e3:g} ms, {cpu['after']:.1f} s at the automatic steps ({shown}): {out['ratio']:.2f}x")
    return out


def changes(after: dict[str, float], log=print) -> list[dict]:
    """Every shipped scenario at ``BEFORE`` and at its model's step in ``after``: the largest
    relative change of each metric the run prints (over its simulations), ``|new - old| / max(|old|, floor)``."""
    out = []
    for model, names in MODELS.items():
        if model not in after:
            continue
        for name in names:
            case = Case(model, name, *_load(name))
            old, _ = run_case(case, "RK4", round(CONTROL_STEP / BEFORE))
            new, _ = run_case(case, "RK4", round(CONTROL_STEP / after[model]))
            diff = {}
            for key, value in old[0].to_json().items():
                if isinstance(value, float):
                    diff[key] = max(abs(getattr(n, key) - getattr(o, key)) / max(abs(getattr(o, key)), FLOOR.get(key, 1e-12))
                                    for o, n in zip(old, new))
            worst = max(diff, key=diff.get)
            out.append(dict(scenario=name, model=model, nsim=len(old), changes=diff,
                            ok=[m.ok for m in new] == [m.ok for m in old]))
            log(f"  {name:<24} {len(old):2d} sim(s): largest change {diff[worst]:.1e} ({worst}); "
                + ", ".join(f"{k} {v:.1e}" for k, v in diff.items()))
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python benchmarks/accuracy.py", description=__doc__.split("\n\n")[0])
    ap.add_argument("--model", choices=tuple(MODELS), action="append", help="only these models")
    ap.add_argument("--quick", action="store_true", help="shipped scenarios only, RK4 only")
    ap.add_argument("--json", type=Path, help="also write every number here")
    ap.add_argument("--throughput", metavar="MODEL=STEP", nargs="*",
                    help="instead: each shipped scenario's change from 0.2 ms to these steps (s), e.g. "
                         "quarter=1e-3 (default: each model's DEFAULT_STEP), and the shipped campaigns' CPU time at 0.2 ms and at their automatic "
                         "steps (suspension_sim.timestep)")
    ap.add_argument("--batches", type=int, help="with --throughput: time only the first N batches of each campaign")
    args = ap.parse_args(argv)
    log = lambda msg: print(msg, flush=True)    # noqa: E731
    load0 = os.getloadavg()
    log(f"accuracy: {os.cpu_count()} CPUs, load average {load0[0]:.2f} at start; reference RK4 at "
        f"{CONTROL_STEP / REFERENCE * 1e6:g} us, checked against {CONTROL_STEP / CHECK * 1e6:g} us; "
        f"tolerance {TOLERANCE:g}")
    if args.throughput is not None:
        after = {k: float(v) for k, v in (a.split("=") for a in args.throughput)} or \
            {k: DEFAULT_STEP[_load(v[0])[0]["model"]["name"]] for k, v in MODELS.items()}
        log("shipped scenarios, RK4 at 0.2 ms against the new steps:")
        diffs = changes(after, log=log)
        log("campaign throughput, CPU, one thread:")
        rows = [throughput(name, args.batches, log=log) for name in CAMPAIGNS]
        log(f"load average {os.getloadavg()[0]:.2f} at the end")
        if args.json:
            args.json.write_text(json.dumps(dict(load=load0, changes=diffs, throughput=rows), indent=1))
        return 0
    integrators = ("RK4",) if args.quick else INTEGRATORS
    models = args.model or list(MODELS)
    rows = []

    def save():
        if args.json:
            args.json.parent.mkdir(parents=True, exist_ok=True)
            args.json.write_text(json.dumps(dict(load=load0, tolerance=TOLERANCE, floor=FLOOR, reference=REFERENCE,
                                                 check=CHECK, rows=rows, defaults=defaults(rows)),
                                            indent=1, default=float))

    for phase in ("shipped scenarios", "variants at nominal"):       # what sets the defaults first
        if phase.startswith("variants") and args.quick:
            break
        for model in models:
            log(f"\n[{model}, {phase}]")
            cases = ([Case(model, name, *_load(name)) for name in MODELS[model]] if phase.startswith("shipped")
                     else variants(model))
            for case in cases:
                rows.append(measure(case, integrators=integrators, log=log))
                save()
    log(f"\nload average {os.getloadavg()[0]:.2f} at the end\n")
    log(table(rows))
    log("\nrecommended default physics step (largest RK4 step passing every shipped scenario of the model):")
    for model, step in defaults(rows).items():
        log(f"  {model:<8} {_ms(step)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
