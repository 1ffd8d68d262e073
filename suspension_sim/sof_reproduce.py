"""The paper's results (Theorem 1 on the Quanser bench) recomputed beside the printed ones."""
from __future__ import annotations

import dataclasses
import time

import numpy as np

from .comparison import CONTROLLERS, Printed, Row, compare_bound, compare_gain, ours_only
from .design import build_design, run_design
from .published import PAPER
from .spec import load_spec
from .verification import box_vertices, peak_output, worst_cost

BOUND = Printed("round", 0)     # beta printed 2.3241e-4: rounded to its digits


def paper_rows(progress=print, tune: bool = True) -> list[Row]:
    spec = load_spec(CONTROLLERS / "paper_bench_sof.toml")
    progress("paper Theorem 1 at the published rho, eta")
    art = run_design(spec)
    design = build_design(spec)
    x0s = box_vertices(spec.sof.initial_box)
    K_paper = np.array([PAPER["K"]])
    theirs_cost = max(worst_cost(v, -K_paper, x0s) for v in design.problem.vertices)
    theirs_peak = max(peak_output(v, -K_paper, x0s)[0] for v in design.problem.vertices)
    rows = [
        compare_bound("beta at rho=9e-4, eta=3.6e-3", PAPER["beta"], art.bound, BOUND,
                      "certified: verification computed the exact worst-case cost "
                      f"{art.verification.worst_true_norm:.4g} <= beta on every vertex and sample"),
        compare_gain("K (u = K y)", -np.array([PAPER["K"]]), np.array(art.K), 0.01,
                     "in the paper's sign (u = -K y): ours K = ["
                     + ", ".join(f"{v:.2f}" for v in -np.array(art.K)[0]) + "]"),
        ours_only("true worst-case cost of our K", art.verification.worst_true_norm,
                  "max over plant vertices and the 16 initial-condition vertices of x0'Px0"),
        ours_only("simulated peak |x1| of our K", art.verification.evidence["peaks"]["x1"],
                  "the paper's limit gamma^1 = 0.035", published="<= 0.035"),
        ours_only("true worst-case cost of the paper's K", theirs_cost,
                  "the paper's K meets its own beta: its true cost is below it", published=f"<= {PAPER['beta']:g}"),
        ours_only("simulated peak |x1| of the paper's K", float(theirs_peak), published="<= 0.035"),
    ]
    if tune:
        progress("paper differential evolution over (rho, eta): 10 individuals x 100 generations")
        start = time.perf_counter()
        tuned = run_design(dataclasses.replace(spec, sof=dataclasses.replace(spec.sof, rho=None, eta=None)))
        seconds = time.perf_counter() - start
        d = tuned.details
        rows.append(compare_bound("DE optimum beta", PAPER["beta"], tuned.bound, BOUND,
                                  f"rho={d['rho']:.4g}, eta={d['eta']:.4g}, K (u = K y) = "
                                  f"{np.round(np.array(tuned.K)[0], 2).tolist()}, {d['solves']} solves in {seconds:.1f} s"))
    return rows
