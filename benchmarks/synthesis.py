"""Synthesis speed against the unscaled cvxpy + Clarabel baseline (issue #2, "Speed").

    python benchmarks/synthesis.py [--only quarter|full|sof] [--repeat N] [--subset N] [--json OUT]

For each problem the baseline and our implementation run in this process,
one after the other, and the table gives both times, their ratio and each
solver status.  Baseline: the literal LMIs in cvxpy, unscaled, solved by
Clarabel with its default settings (SOF: the ``Theorem1`` cvxpy problem,
compiled once, re-solved through its Parameters).  Ours: what ``synthesize``
runs (``conic`` data handed to Clarabel directly, scaled).

Times are wall clock (``perf_counter``) with CPU time (``process_time``)
beside them: on a shared machine the CPU time is the steadier of the two, and
the load average is printed at the start and the end.  The DE baseline is
measured on a subset of the points the DE visited and extrapolated per solve;
the output says so.  Nothing here is a test: the tests never time anything.
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import os
import resource
import statistics
import sys
import time
from collections import Counter
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))   # run from a checkout, installed or not

import cvxpy as cp  # noqa: E402
import numpy as np  # noqa: E402

from suspension_sim import resources  # noqa: E402
from suspension_sim.design import build_design  # noqa: E402
from suspension_sim.spec import load_spec  # noqa: E402
from suspension_sim.synthesis import h2, sof  # noqa: E402
from suspension_sim.synthesis.lmi import Scaling  # noqa: E402
from suspension_sim.verification import verify_output_energy, verify_state_feedback  # noqa: E402

CONTROLLERS = resources.folder("controllers")

#: Issue #2's table: the baseline measured there, and the target.
ISSUE = {
    "quarter": ("≈30 ms per solve", None),
    "full": ("≈2.3 s, optimal_inaccurate", 0.5),
    "sof": ("≈42 s for 1010 solves", 5.0),
}


def _cpu() -> float:
    """CPU seconds of this process and of its finished children (the DE's workers)."""
    ch = resource.getrusage(resource.RUSAGE_CHILDREN)
    return time.process_time() + ch.ru_utime + ch.ru_stime


@dataclasses.dataclass
class Timing:
    wall: float
    cpu: float

    @classmethod
    def of(cls, fn, *args, **kw):
        w, c = time.perf_counter(), _cpu()
        out = fn(*args, **kw)
        return cls(time.perf_counter() - w, _cpu() - c), out


def _median(timings: list[Timing]) -> Timing:
    return Timing(statistics.median(t.wall for t in timings), statistics.median(t.cpu for t in timings))


def _problem(name: str):
    spec = load_spec(CONTROLLERS / f"{name}.toml")
    return build_design(spec).problem, spec


# -- H2 guaranteed cost ---------------------------------------------------------

def baseline_h2(problem):
    """Literal (3.87)-(3.88) in cvxpy, unscaled, Clarabel defaults; compiled on every call."""
    n, m = problem.nominal.A.shape[0], problem.nominal.B2.shape[1]
    prob, *_ = h2.guaranteed_cost_problem(problem, Scaling(np.eye(n), np.eye(m)))
    try:
        prob.solve(solver=cp.CLARABEL)
        status = prob.status
    except cp.error.SolverError as exc:
        status = f"solver error ({exc})".splitlines()[0]
    bound = float(np.sqrt(prob.value)) if prob.value is not None and np.isfinite(prob.value) else float("nan")
    return status, bound


def bench_h2(key: str, spec_name: str, repeat_base: int, repeat_ours: int, log) -> dict:
    problem, _ = _problem(spec_name)
    log(f"\n[{key}] {spec_name}: {len(problem.vertices)} vertices, {problem.n_states} states")
    base, base_out = [], None
    for _ in range(repeat_base):
        t, base_out = Timing.of(baseline_h2, problem)
        base.append(t)
    log(f"  baseline (cvxpy, unscaled)  {_fmt(_median(base))}  status {base_out[0]}, bound {base_out[1]:.6g}")
    ours, result = [], None
    for _ in range(repeat_ours):
        t, result = Timing.of(h2.guaranteed_cost, problem)
        ours.append(t)
    log(f"  ours (direct, scaled)       {_fmt(_median(ours))}  status {result.solver.status}, "
        f"bound {result.bound:.6g}, {result.solver.iterations} iterations")
    t_ref, ref = Timing.of(h2.guaranteed_cost, problem, backend="cvxpy")
    log(f"  cvxpy path (scaled)         {_fmt(t_ref)}  status {ref.solver.status}, bound {ref.bound:.6g}"
        f"  (the readable reference; |bound - ours| / ours = {abs(ref.bound - result.bound) / result.bound:.1e})")
    report = verify_state_feedback(problem, result)
    log(f"  ours verified independently: {'passed' if report.passed else 'FAILED ' + str(report.failures)}"
        f" (worst true H2 norm {report.worst_true_norm:.6g} <= bound {result.bound:.6g})")
    b, o = _median(base), _median(ours)
    return dict(problem=key, spec=spec_name, unit="per solve",
                baseline=dict(wall=b.wall, cpu=b.cpu, status=base_out[0], bound=base_out[1], runs=repeat_base),
                ours=dict(wall=o.wall, cpu=o.cpu, status=result.solver.status, bound=result.bound,
                          iterations=result.solver.iterations, runs=repeat_ours, verified=report.passed),
                cvxpy_scaled=dict(wall=t_ref.wall, cpu=t_ref.cpu, status=ref.solver.status, bound=ref.bound))


# -- SOF tuning by differential evolution ---------------------------------------

def bench_sof(subset: int, log) -> dict:
    problem, spec = _problem("paper_bench_sof")
    tuned = dataclasses.replace(spec.sof, rho=None, eta=None)
    log(f"\n[sof] paper_bench_sof, rho and eta tuned: {len(problem.vertices)} plant vertices, "
        f"popsize {tuned.tuning.get('popsize', 5)}, maxiter {tuned.tuning.get('maxiter', 100)}, "
        f"{sof.default_workers()} DE worker process(es)")
    visited = []
    t_ours, result = Timing.of(sof.synthesize, problem, tuned, on_eval=lambda r, e, b: visited.append((r, e, b)))
    d = result.details
    log(f"  ours (direct, scaled)       {_fmt(t_ours)}  for {d['solves']} solves "
        f"({1e3 * t_ours.wall / d['solves']:.1f} ms/solve wall); search {d['search']}")
    log(f"    optimum beta {result.bound:.6g} at rho {d['rho']:.5g}, eta {d['eta']:.5g}; "
        f"final solve (cvxpy, literal LMIs) status {result.solver.status}")
    report = verify_output_energy(problem, result, tuned)
    log(f"    verified independently: {'passed' if report.passed else 'FAILED ' + str(report.failures)}"
        f" (true worst cost {report.worst_true_norm:.4g} <= beta, peak |x1| "
        f"{report.evidence['peaks'].get('x1', float('nan')):.4g})")

    # Baseline on every k-th visited point: a fresh Theorem1 (compiles once), re-solved per point.
    picks = visited[:: max(1, len(visited) // subset)][:subset]
    t_compile, thm = Timing.of(sof.Theorem1, problem, tuned)
    statuses, times, worst = Counter(), [], 0.0
    for rho, eta, beta_ours in picks:
        t, out = Timing.of(thm.solve, rho, eta)
        times.append(t)
        statuses[thm.problem.status] += 1
        if out is not None and beta_ours is not None:
            worst = max(worst, abs(out[0] - beta_ours) / out[0])
    per = Timing(sum(t.wall for t in times) / len(times), sum(t.cpu for t in times) / len(times))
    n = d["solves"]
    base = Timing(t_compile.wall + n * per.wall, t_compile.cpu + n * per.cpu)
    log(f"  baseline (cvxpy Theorem1, unscaled) {_fmt(per)} per solve on {len(picks)} of the {n} visited points,"
        f" statuses {dict(statuses)}")
    log(f"    extrapolated to {n} solves + compile: {_fmt(base)}; max |beta_base - beta_ours| / beta = {worst:.1e}")
    return dict(problem="sof", spec="paper_bench_sof (rho, eta tuned)", unit=f"{n} solves",
                baseline=dict(wall=base.wall, cpu=base.cpu, per_solve_wall=per.wall, per_solve_cpu=per.cpu,
                              measured_solves=len(picks), extrapolated=True, statuses=dict(statuses),
                              status=_majority(statuses)),
                ours=dict(wall=t_ours.wall, cpu=t_ours.cpu, status=result.solver.status, bound=result.bound,
                          rho=d["rho"], eta=d["eta"], solves=n, search=d["search"], verified=report.passed,
                          workers=sof.default_workers()),
                agreement=worst)


def _majority(statuses: Counter) -> str:
    return ", ".join(f"{k} {v}/{sum(statuses.values())}" for k, v in statuses.most_common())


def _fmt(t: Timing) -> str:
    unit, scale = ("ms", 1e3) if t.wall < 1 else ("s", 1.0)
    return f"{t.wall * scale:8.2f} {unit} wall ({t.cpu * scale:.2f} {unit} CPU)"


def _seconds(x: float) -> str:
    return f"{x * 1e3:.1f} ms" if x < 1 else f"{x:.2f} s"


def table(rows: list[dict]) -> str:
    head = ("problem", "unit", "baseline", "status", "ours", "status", "ratio wall (CPU)", "issue target")
    lines = [head]
    for r in rows:
        b, o = r["baseline"], r["ours"]
        target = ISSUE[r["problem"]][1]
        verdict = "report" if target is None else (
            f"<= {target:g} s: {'met' if o['wall'] <= target and o['status'] == 'optimal' else 'NOT met'} here")
        lines.append((r["problem"], r["unit"], _seconds(b["wall"]) + (" (extrap.)" if b.get("extrapolated") else ""),
                      str(b["status"]), _seconds(o["wall"]), str(o["status"]),
                      f"{b['wall'] / o['wall']:.1f}x ({b['cpu'] / o['cpu']:.1f}x)", verdict))
    widths = [max(len(str(line[i])) for line in lines) for i in range(len(head))]
    return "\n".join("  ".join(str(c).ljust(w) for c, w in zip(line, widths)) for line in lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python benchmarks/synthesis.py", description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeat", type=int, default=5, help="repetitions of each quarter-car solve (default 5)")
    ap.add_argument("--subset", type=int, default=50, help="DE points the SOF baseline solves (default 50)")
    ap.add_argument("--json", type=Path, help="also write the numbers here")
    ap.add_argument("--only", choices=("quarter", "full", "sof"), action="append", help="run only these")
    args = ap.parse_args(argv)
    only = set(args.only or ("quarter", "full", "sof"))
    log = lambda msg: print(msg, flush=True)    # noqa: E731
    load0 = os.getloadavg()
    log(f"benchmarks: {os.cpu_count()} CPUs, load average {load0[0]:.2f} at start"
        + ("  (the machine is busy: compare the CPU-time ratios)" if load0[0] > 0.5 * (os.cpu_count() or 1) else ""))
    rows = []
    if "quarter" in only:
        rows.append(bench_h2("quarter", "thesis_quarter_h2gc_20", args.repeat, args.repeat, log))
    if "full" in only:
        rows.append(bench_h2("full", "thesis_full_h2gc_50", 1, 3, log))
    if "sof" in only:
        rows.append(bench_sof(args.subset, log))
    load1 = os.getloadavg()
    log(f"\nload average {load1[0]:.2f} at the end\n")
    log(table(rows))
    log("\nbaseline = literal LMIs in cvxpy, unscaled, Clarabel; ours = what synthesize runs. "
        "Issue #2 measured its baseline on another machine: " +
        "; ".join(f"{k} {v[0]}" for k, v in ISSUE.items() if any(r['problem'] == k for r in rows)) + ".")
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(dict(load=[load0, load1], cpus=os.cpu_count(), rows=rows), indent=2,
                                        default=float))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
