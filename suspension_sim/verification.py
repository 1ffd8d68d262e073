"""Independent checks of every synthesized controller, and the one record they produce.

Nothing here trusts the solver: closed-loop eigenvalues at every vertex and at
random interior points, true H2 and H-infinity norms (two methods for
H-infinity), exact worst-case output energies and simulated peaks (static
output feedback), the bound against those values, and the LMI residuals.
No solver is imported here.
"""
from __future__ import annotations

import itertools
from dataclasses import dataclass, field, fields
from typing import Any, Mapping

import numpy as np
import scipy.linalg as sla

from . import analysis
from .synthesis.problem import DesignProblem, GeneralizedPlant
from .synthesis.result import SynthesisResult

BOUND_RTOL = 1e-6      # true norm may exceed the bound by solver tolerance only
RESIDUAL_TOL = -1e-6   # minimum eigenvalue allowed on an LMI's PSD side (scaled)
HINF_AGREE = 1e-4      # the two H-infinity methods must agree to this


@dataclass(frozen=True)
class Verification:
    """What every method's verification returns.

    Attributes
    ----------
    passed : bool
        No failure.
    failures : tuple of str
        One sentence per failed check, with the numbers.
    checked : tuple of str
        What was checked, in words.
    stable_everywhere : bool
        Closed loop Hurwitz at every point checked.
    worst_spectral_abscissa : float
        Largest real part of a closed-loop eigenvalue over those points.
    worst_true_norm : float or None
        The largest true value of the bounded quantity where the bound
        applies (H2 or H-infinity norm, output energy).
    bound_margin : float or None
        ``(bound - worst_true_norm) / bound``.
    min_lmi_residual : float
        Smallest of ``lmi_residuals`` (nan where there are no LMIs).
    lmi_residuals : mapping
        Minimum eigenvalue of each LMI's positive side at the solution.
    vertex : tuple of mappings
        True values at each polytope vertex, by kind (``abscissa``, ``h2``,
        ``hinf`` or ``cost``).
    nominal : mapping
        The same at the nominal point.
    evidence : mapping
        Method-specific numbers (the H-infinity cross-check, simulated
        peaks, a Youla design's gridded and true norms ...), JSON-able.
    """

    passed: bool
    failures: tuple[str, ...]
    checked: tuple[str, ...]
    stable_everywhere: bool
    worst_spectral_abscissa: float
    worst_true_norm: float | None
    bound_margin: float | None
    min_lmi_residual: float
    lmi_residuals: Mapping[str, float] = field(default_factory=dict)
    vertex: tuple[Mapping[str, float], ...] = ()
    nominal: Mapping[str, float] = field(default_factory=dict)
    evidence: Mapping[str, Any] = field(default_factory=dict)

    def norms(self, kind: str) -> tuple[list, Any]:
        """``(per-vertex values, nominal value)`` of ``kind`` (None where not computed)."""
        return [v.get(kind) for v in self.vertex], self.nominal.get(kind)

    #: Evidence written after ``nominal`` rather than before ``vertex``: where artifact format 1 has it.
    TRAILING = ("samples_max_h2",)

    def to_json(self) -> dict:
        """One flat JSON object: the fields up to ``lmi_residuals``, the evidence's keys, ``vertex``,
        ``nominal``, then ``TRAILING`` evidence (artifact format 1's key order, so a re-written artifact
        is byte for byte the one read)."""
        head = {f.name: getattr(self, f.name) for f in fields(self) if f.name not in ("evidence", "vertex", "nominal")}
        clash = set(self.evidence) & ({f.name for f in fields(self)})
        if clash:
            raise ValueError(f"evidence keys {sorted(clash)} clash with Verification fields")
        body = {k: list(v) if isinstance(v, tuple) else v for k, v in head.items()}
        body["lmi_residuals"] = dict(self.lmi_residuals)
        body.update({k: v for k, v in self.evidence.items() if k not in self.TRAILING})
        body["vertex"] = [dict(v) for v in self.vertex]
        body["nominal"] = dict(self.nominal)
        body.update({k: v for k, v in self.evidence.items() if k in self.TRAILING})
        return body

    @classmethod
    def from_json(cls, data: Mapping[str, Any]) -> "Verification":
        names = {f.name for f in fields(cls)} - {"evidence"}
        known = {k: v for k, v in data.items() if k in names}
        _check_record(known)
        for key in ("failures", "checked"):
            known[key] = tuple(known.get(key, ()))
        known["vertex"] = tuple(known.get("vertex", ()))
        known.setdefault("worst_true_norm", None)
        return cls(**known, evidence={k: v for k, v in data.items() if k not in names})


def _check_record(known: Mapping[str, Any]) -> None:
    """The record's shape as :meth:`Verification.to_json` writes it (a ValueError names the field)."""
    def kind(name, ok, what):
        if name in known and not ok(known[name]):
            raise ValueError(f"{name} must be {what}, got {known[name]!r:.40}")
    is_table = lambda v: isinstance(v, dict)
    kind("passed", lambda v: isinstance(v, bool), "true or false")
    kind("stable_everywhere", lambda v: isinstance(v, bool), "true or false")
    for name in ("failures", "checked"):
        kind(name, lambda v: isinstance(v, list) and all(isinstance(e, str) for e in v), "a list of strings")
    for name in ("lmi_residuals", "nominal"):
        kind(name, is_table, "a table")
    kind("vertex", lambda v: isinstance(v, list) and all(is_table(e) for e in v), "a list of tables")
    number = lambda v: v is None or v in ("nan", "inf", "-inf") or \
        isinstance(v, (int, float)) and not isinstance(v, bool)
    for name in ("worst_spectral_abscissa", "worst_true_norm", "bound_margin", "min_lmi_residual"):
        kind(name, number, "a number")


# -- state feedback: LQR, H2, H-infinity, mixed ------------------------------------------

@dataclass(frozen=True)
class Norms:
    abscissa: float
    h2: float
    hinf: float


def norms_of(plant: GeneralizedPlant, K: np.ndarray, with_hinf: bool = True) -> Norms:
    """Spectral abscissa, H2 and (optionally) H-infinity norm of ``plant`` under ``u = K x``."""
    G = plant.closed_loop(K)
    hinf = analysis.hinf_norm(G) if with_hinf else float("nan")
    return Norms(analysis.spectral_abscissa(G.A), analysis.h2_norm(G), hinf)


def verify_state_feedback(problem: DesignProblem, result: SynthesisResult) -> Verification:
    """Check a state-feedback gain and its H2 or H-infinity bound on ``problem``."""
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

    checked = [nom] + [n for n in guaranteed if np.isfinite(getattr(n, result.norm, np.nan))]
    worst_norm = max((getattr(n, result.norm) for n in checked), default=float("nan"))
    if worst_norm > result.bound * (1 + BOUND_RTOL):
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

    return Verification(
        passed=not failures,
        failures=tuple(failures),
        checked=(
            f"closed-loop eigenvalues at {len(vert)} vertices, nominal and {len(samp)} interior samples",
            "H2 norms by the observability gramian at every vertex, sample and nominal",
            "H-infinity norms by Hamiltonian bisection at every vertex and nominal, cross-checked at nominal by a refined frequency sweep",
            f"bound >= every true {result.norm} norm" + (" on the polytope" if result.over_polytope else " at nominal"),
            "LMI residuals (minimum eigenvalue on each LMI's positive side, scaled coordinates)",
        ),
        stable_everywhere=bool(stable_all),
        worst_spectral_abscissa=float(max(n.abscissa for n in vert + samp + [nom])),
        worst_true_norm=float(worst_norm),
        bound_margin=float((result.bound - worst_norm) / result.bound) if np.isfinite(worst_norm) else None,
        min_lmi_residual=float(min_residual),
        lmi_residuals={k: float(v) for k, v in result.residuals.items()},
        vertex=tuple(dict(n.__dict__) for n in vert),
        nominal=dict(nom.__dict__),
        evidence={"hinf_methods_relative_difference": float(hinf_check),
                  "samples_max_h2": float(max((n.h2 for n in samp), default=float("nan")))},
    )


def _hinf_cross_check(problem: DesignProblem, K) -> float:
    G = problem.nominal.closed_loop(K)
    if not analysis.is_hurwitz(G.A):
        return 0.0
    a = analysis.hinf_norm(G)
    b = analysis.hinf_norm_sweep(G)
    return abs(a - b) / max(a, 1e-300)


# -- static output feedback with guaranteed output energy (paper, Theorem 1) -------------------

def box_vertices(half_widths) -> list[np.ndarray]:
    """The ``2^n`` corners of the box ``|x_k| <= half_widths[k]`` (the paper's initial-condition box (6))."""
    return [np.array(s) * np.asarray(half_widths) for s in itertools.product((-1.0, 1.0), repeat=len(half_widths))]


def worst_cost(plant: GeneralizedPlant, K, x0s) -> float:
    """``max_m x_m' P x_m``, ``P`` the closed loop's output-energy Gramian (exact J)."""
    G = plant.closed_loop(K)
    if np.linalg.eigvals(G.A).real.max() >= 0:
        return float("inf")
    P = sla.solve_continuous_lyapunov(G.A.T, -G.C.T @ G.C)
    return float(max(x @ P @ x for x in x0s))


def peak_output(plant: GeneralizedPlant, K, x0s, horizon: float = 5.0, dt: float = 1e-3) -> np.ndarray:
    """Peak ``|C1 x(t)|`` per measured output over the free responses from ``x0s``.

    The free response is sampled exactly: ``x_{k+1} = e^{A dt} x_k``.
    """
    A = plant.closed_loop(K).A
    Ad = sla.expm(A * dt)
    X = np.array(x0s).T
    peak = np.abs(plant.C1 @ X).max(axis=1)
    for _ in range(int(horizon / dt)):
        X = Ad @ X
        peak = np.maximum(peak, np.abs(plant.C1 @ X).max(axis=1))
    return peak


def verify_output_energy(problem: DesignProblem, result: SynthesisResult, sof) -> Verification:
    """Stability, exact worst-case output energy and simulated peaks against beta and gamma_l."""
    K = result.K
    x0s = box_vertices(sof.initial_box)
    systems = list(problem.vertices) + list(problem.samples) + [problem.nominal]
    abscissa = [analysis.spectral_abscissa(s.closed_loop(K).A) for s in systems]
    costs = [worst_cost(s, K, x0s) for s in problem.vertices]
    cost_all = max(costs + [worst_cost(s, K, x0s) for s in problem.samples])
    peaks = np.max([peak_output(s, K, x0s) for s in problem.vertices], axis=0)
    failures = []
    if max(abscissa) >= 0:
        failures.append(f"closed loop unstable (max Re = {max(abscissa):.3g})")
    if cost_all > result.bound * (1 + 1e-6):
        failures.append(f"true worst-case cost {cost_all:.6g} exceeds beta {result.bound:.6g}")
    for name, gamma in sof.peak.items():
        p = float(peaks[list(sof.measured).index(name)])
        if p > gamma * (1 + 1e-6):
            failures.append(f"simulated peak |{name}| {p:.4g} exceeds {gamma:g}")
    return Verification(
        passed=not failures, failures=tuple(failures),
        checked=("closed-loop eigenvalues at every vertex, sample and nominal",
                 "exact worst-case output energy max_m x_m'Px_m (Lyapunov) at every vertex and sample <= beta",
                 "peak |y_l| by exact-discretization simulation from every initial-condition vertex <= gamma_l",
                 "LMI residuals"),
        stable_everywhere=max(abscissa) < 0, worst_spectral_abscissa=max(abscissa),
        worst_true_norm=cost_all, bound_margin=(result.bound - cost_all) / result.bound,
        min_lmi_residual=min(result.residuals.values()),
        lmi_residuals=dict(result.residuals),
        vertex=tuple({"cost": c} for c in costs),
        nominal={"cost": worst_cost(problem.nominal, K, x0s)},
        evidence={"peaks": {name: float(peaks[list(sof.measured).index(name)]) for name in sof.peak}},
    )
