"""Synthesis at the solver's floor: Clarabel against CVXOPT on the same conic data (issue #16).

    python benchmarks/solvers.py [--only quarter|full|sof] [--repeat N] [--json OUT]

In one process, for each of issue #16's problems: the cvxpy baseline (the
literal LMIs, unscaled, Clarabel: ``benchmarks/synthesis.py``'s), today's path
(``synthesize``: the hand-built, scaled conic data to Clarabel) and the same
data to CVXOPT's ``conelp`` (``conic.using("cvxopt")``).  Every result is
verified independently (``verification.verify_state_feedback``, ``verify_output_energy``), and the
table gives wall and CPU time, iterations, the ratios against today's path
and the baseline, and the load average.  The SOF row is the whole
differential evolution (1010 solves) on each backend; the baseline's SOF time
is extrapolated from 50 of the points the DE visited.  ``--profile`` adds
where CVXOPT's time goes on the full car (cProfile, top functions).
"""
from __future__ import annotations

import argparse
import cProfile
import dataclasses
import io
import json
import os
import pstats
import sys
from collections import Counter
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))            # benchmarks/synthesis.py's helpers
sys.path.insert(0, str(Path(__file__).resolve().parent.parent))     # run from a checkout, installed or not

from synthesis import Timing, _median, _problem, baseline_h2  # noqa: E402

from suspension_sim.synthesis import conic, h2, sof  # noqa: E402
from suspension_sim.verification import verify_output_energy, verify_state_feedback  # noqa: E402

TARGET = {"quarter": 0.010, "full": 0.3, "sof": 3.0}     # s, issue #16


def _h2(key: str, spec_name: str, repeat: int, log) -> dict:
    problem, _ = _problem(spec_name)
    log(f"\n[{key}] {spec_name}")
    row = dict(problem=key, unit="per solve")
    t, out = Timing.of(baseline_h2, problem)
    row["baseline"] = dict(wall=t.wall, cpu=t.cpu, status=out[0], bound=out[1])
    log(f"  baseline (cvxpy, unscaled)  {t.wall:8.3f} s wall {t.cpu:8.3f} s CPU  {out[0]}, bound {out[1]:.6g}")
    for backend in conic.BACKENDS:
        times, result = [], None
        for _ in range(repeat):
            with conic.using(backend):
                t, result = Timing.of(h2.guaranteed_cost, problem)
            times.append(t)
        m = _median(times)
        report = verify_state_feedback(problem, result)
        row[backend] = dict(wall=m.wall, cpu=m.cpu, status=result.solver.status, bound=result.bound,
                            iterations=result.solver.iterations, verified=report.passed, runs=repeat)
        log(f"  {backend:<27} {m.wall:8.3f} s wall {m.cpu:8.3f} s CPU  {result.solver.status}, bound "
            f"{result.bound:.8g}, {result.solver.iterations} iterations, verified "
            f"{'passed' if report.passed else 'FAILED'}")
    row["agreement"] = abs(row["cvxopt"]["bound"] - row["clarabel"]["bound"]) / row["clarabel"]["bound"]
    return row


def _sof(subset: int, log) -> dict:
    problem, spec = _problem("paper_bench_sof")
    tuned = dataclasses.replace(spec.sof, rho=None, eta=None)
    log(f"\n[sof] paper_bench_sof, rho and eta tuned by DE, {sof.default_workers()} worker process(es)")
    row = dict(problem="sof", unit="DE")
    visited = []
    for backend in conic.BACKENDS:
        seen = []
        with conic.using(backend):
            t, result = Timing.of(sof.synthesize, problem, tuned, on_eval=lambda r, e, b: seen.append((r, e, b)))
        if backend == "clarabel":
            visited = seen
        d = result.details
        report = verify_output_energy(problem, result, tuned)
        row[backend] = dict(wall=t.wall, cpu=t.cpu, status=result.solver.status, bound=result.bound,
                            solves=d["solves"], search=d["search"], verified=report.passed)
        log(f"  {backend:<27} {t.wall:8.3f} s wall {t.cpu:8.3f} s CPU  for {d['solves']} solves, beta "
            f"{result.bound:.8g}, search {d['search']}, verified {'passed' if report.passed else 'FAILED'}")
    picks = visited[:: max(1, len(visited) // subset)][:subset]
    t_compile, thm = Timing.of(sof.Theorem1, problem, tuned)
    statuses, times = Counter(), []
    for rho, eta, _ in picks:
        t, _ = Timing.of(thm.solve, rho, eta)
        times.append(t)
        statuses[thm.problem.status] += 1
    n = row["clarabel"]["solves"]
    wall = t_compile.wall + n * sum(t.wall for t in times) / len(times)
    cpu = t_compile.cpu + n * sum(t.cpu for t in times) / len(times)
    row["baseline"] = dict(wall=wall, cpu=cpu, status=dict(statuses), extrapolated_from=len(picks))
    log(f"  baseline (cvxpy Theorem1)   {wall:8.3f} s wall {cpu:8.3f} s CPU  extrapolated from {len(picks)} "
        f"points to {n}, statuses {dict(statuses)}")
    row["agreement"] = abs(row["cvxopt"]["bound"] - row["clarabel"]["bound"]) / row["clarabel"]["bound"]
    return row


def profile_cvxopt_full(log, top: int = 12) -> str:
    """cProfile of one CVXOPT solve of the full car's H2 guaranteed cost: where its time goes."""
    problem, _ = _problem("thesis_full_h2gc_50")
    prof = cProfile.Profile()
    with conic.using("cvxopt"):
        prof.runcall(h2.guaranteed_cost, problem)
    out = io.StringIO()
    pstats.Stats(prof, stream=out).sort_stats("tottime").print_stats(top)
    text = out.getvalue()
    log("\n[profile] CVXOPT on the full car, by own time:\n" + text)
    return text


def table(rows: list[dict]) -> str:
    head = ("problem", "baseline", "today (Clarabel)", "CVXOPT", "today/CVXOPT wall (CPU)",
            "baseline/CVXOPT wall (CPU)", "target", "best CPU")
    lines = [head]
    for r in rows:
        b, c, x = r["baseline"], r["clarabel"], r["cvxopt"]
        best = min(("clarabel", "cvxopt"), key=lambda k: r[k]["cpu"])
        lines.append((r["problem"], f"{b['wall']:.3f} s", f"{c['wall']:.3f} s ({c['cpu']:.3f} CPU)",
                      f"{x['wall']:.3f} s ({x['cpu']:.3f} CPU)",
                      f"{c['wall'] / x['wall']:.2f}x ({c['cpu'] / x['cpu']:.2f}x)",
                      f"{b['wall'] / x['wall']:.1f}x ({b['cpu'] / x['cpu']:.1f}x)",
                      f"<= {TARGET[r['problem']]:g} s", f"{best} {r[best]['cpu']:.3f} s"))
    widths = [max(len(str(line[i])) for line in lines) for i in range(len(head))]
    return "\n".join("  ".join(str(v).ljust(w) for v, w in zip(line, widths)) for line in lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python benchmarks/solvers.py", description=__doc__.split("\n\n")[0])
    ap.add_argument("--only", choices=("quarter", "full", "sof"), action="append")
    ap.add_argument("--repeat", type=int, default=5, help="repetitions of the quarter-car solves (default 5)")
    ap.add_argument("--subset", type=int, default=50, help="DE points the SOF baseline solves (default 50)")
    ap.add_argument("--profile", action="store_true", help="also profile CVXOPT on the full car")
    ap.add_argument("--json", type=Path)
    args = ap.parse_args(argv)
    log = lambda msg: print(msg, flush=True)    # noqa: E731
    only = set(args.only or ("quarter", "full", "sof"))
    load0 = os.getloadavg()
    log(f"solvers: {os.cpu_count()} CPUs, load average {load0[0]:.2f} at start")
    rows = []
    if "quarter" in only:
        rows.append(_h2("quarter", "thesis_quarter_h2gc_20", args.repeat, log))
    if "full" in only:
        rows.append(_h2("full", "thesis_full_h2gc_50", 3, log))
    if "sof" in only:
        rows.append(_sof(args.subset, log))
    prof = profile_cvxopt_full(log) if args.profile else None
    load1 = os.getloadavg()
    log(f"\nload average {load1[0]:.2f} at the end (2 cores: above 2 the wall times are inflated)\n")
    log(table(rows))
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(dict(load=[load0, load1], rows=rows, profile=prof), indent=1, default=float))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
