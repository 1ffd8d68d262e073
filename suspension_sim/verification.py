"""Independent checks of every synthesized gain.

Nothing here trusts the solver: closed-loop eigenvalues at every vertex and at
random interior points, true H2 and H-infinity norms (two methods for
H-infinity), the bound against those norms, and the LMI residuals.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import analysis
from .synthesis.problem import DesignProblem, LinearSystem
from .synthesis.result import SynthesisResult

BOUND_RTOL = 1e-6      # true norm may exceed the bound by solver tolerance only
RESIDUAL_TOL = -1e-6   # minimum eigenvalue allowed on an LMI's PSD side (scaled)
HINF_AGREE = 1e-4      # the two H-infinity methods must agree to this


@dataclass(frozen=True)
class Norms:
    abscissa: float
    h2: float
    hinf: float


def norms_of(sys: LinearSystem, K: np.ndarray, with_hinf: bool = True) -> Norms:
    A, B, C = sys.closed_loop(K)
    hinf = analysis.hinf_norm_bisection(A, B, C) if with_hinf else float("nan")
    return Norms(analysis.spectral_abscissa(A), analysis.h2_norm(A, B, C), hinf)


def verify(problem: DesignProblem, result: SynthesisResult) -> dict:
    """Check ``result`` on ``problem``; returns a JSON-able report with ``passed``."""
    K = result.K
    vert = [norms_of(v, K) for v in problem.vertices]
    nom = norms_of(problem.nominal, K)
    samp = [norms_of(s, K, with_hinf=False) for s in problem.samples]
    failures: list[str] = []

    guaranteed = vert + samp if result.over_polytope else []
    stable_nominal = nom.abscissa < 0
    stable_all = all(n.abscissa < 0 for n in vert + samp) and stable_nominal
    if not stable_nominal:
        failures.append(f"closed loop unstable at nominal (max Re = {nom.abscissa:.3g})")
    if result.over_polytope and not stable_all:
        worst = max(n.abscissa for n in vert + samp)
        failures.append(f"closed loop unstable inside the polytope (max Re = {worst:.3g})")

    checked = [nom] + ([n for n in guaranteed if np.isfinite(getattr(n, result.norm, np.nan))]
                       if result.norm in ("h2", "hinf") else [])
    worst_norm = max((getattr(n, result.norm) for n in checked if result.norm in ("h2", "hinf")), default=float("nan"))
    if result.norm in ("h2", "hinf") and worst_norm > result.bound * (1 + BOUND_RTOL):
        failures.append(f"true {result.norm} norm {worst_norm:.6g} exceeds the bound {result.bound:.6g}")
    for kind, value in result.extra_bounds.items():
        worst = max(getattr(n, kind) for n in [nom] + (vert if result.over_polytope else []))
        if worst > value * (1 + BOUND_RTOL):
            failures.append(f"true {kind} norm {worst:.6g} exceeds the prescribed {value:.6g}")

    hinf_check = _hinf_cross_check(problem, K)
    if hinf_check > HINF_AGREE:
        failures.append(f"H-infinity methods disagree by {hinf_check:.2g} (relative)")
    min_residual = min(result.residuals.values(), default=0.0)
    if min_residual < RESIDUAL_TOL * max(1.0, abs(result.bound)):
        failures.append(f"LMI residual {min_residual:.3g} below tolerance")

    return {
        "passed": not failures,
        "failures": failures,
        "checked": [
            f"closed-loop eigenvalues at {len(vert)} vertices, nominal and {len(samp)} interior samples",
            "H2 norms by the observability gramian at every vertex, sample and nominal",
            "H-infinity norms by Hamiltonian bisection at every vertex and nominal, cross-checked at nominal by a refined frequency sweep",
            f"bound >= every true {result.norm} norm" + (" on the polytope" if result.over_polytope else " at nominal"),
            "LMI residuals (minimum eigenvalue on each LMI's positive side, scaled coordinates)",
        ],
        "stable_everywhere": bool(stable_all),
        "worst_spectral_abscissa": float(max(n.abscissa for n in vert + samp + [nom])),
        "worst_true_norm": float(worst_norm),
        "bound_margin": float((result.bound - worst_norm) / result.bound) if np.isfinite(worst_norm) else None,
        "min_lmi_residual": float(min_residual),
        "lmi_residuals": {k: float(v) for k, v in result.residuals.items()},
        "hinf_methods_relative_difference": float(hinf_check),
        "vertex": [n.__dict__ for n in vert],
        "nominal": nom.__dict__,
        "samples_max_h2": float(max((n.h2 for n in samp), default=float("nan"))),
    }


def _hinf_cross_check(problem: DesignProblem, K) -> float:
    A, B, C = problem.nominal.closed_loop(K)
    if not analysis.is_hurwitz(A):
        return 0.0
    a = analysis.hinf_norm_bisection(A, B, C)
    b = analysis.hinf_norm_sweep(A, B, C)
    return abs(a - b) / max(a, 1e-300)
