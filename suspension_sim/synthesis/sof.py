"""Robust static output feedback with guaranteed output energy: the paper's Theorem 1.

For every plant vertex ``i``, initial-condition vertex ``m`` and peak-limited
output ``l`` (paper's symbols; ``F_x = F_{ny x nx}``, ``F_z = F_{ny x nz}`` of (13)-(14))::

    (10)  [[w, w x_m'], [w x_m, X]] >= 0
    (11)  [[X, X C1l'], [C1l X, gamma_l^2 w]] >= 0
    (12)  [[He(A_i X - B_i V F_x),          *,            *        ],
           [C2 X - rho F_z' V' B_i',        -R^-1,        *        ],
           [-eta V' B_i' + C1 X - U F_x,    -rho U F_z,   -eta He(U)]]  <= -eps I

maximize ``w``; ``beta = 1/w`` bounds ``J = int z'Rz dt`` and ``|y_l| <= gamma_l``;
``u = -K y`` with ``K = V U^{-1}`` (we store ``u = K y``, i.e. ``-V U^{-1}``).

Our readings of the printed LMIs: block (3,1) of (12) needs ``U F_x`` (the
proof (16)-(19) only closes with it); (11) is garbled in print and is derived
from (31)-(35): its Schur complement is ``C1l X C1l' <= gamma_l^2 w``, i.e.
``(beta/gamma_l^2) C1l'C1l <= X^{-1}``.  ``rho`` and ``eta`` are cvxpy
Parameters, so the problem compiles once and differential evolution re-solves it.
"""
from __future__ import annotations

import itertools
import time

import cvxpy as cp
import numpy as np
import scipy.linalg as sla

from ..errors import InfeasibleDesign
from .lmi import SolveInfo, min_eig
from .problem import DesignProblem
from .result import SynthesisResult

EPS = 1e-6
SETTINGS = dict(warm_start=False, static_regularization_constant=1e-7, max_iter=200)


def _F(nrow, ncol):
    M = np.zeros((nrow, ncol))
    k = min(nrow, ncol)
    M[:k, :k] = np.eye(k)
    return M


def box_vertices(half_widths) -> list[np.ndarray]:
    """The 2^n corners of the initial-condition box (6)."""
    return [np.array(s) * np.asarray(half_widths) for s in itertools.product((-1.0, 1.0), repeat=len(half_widths))]


class Theorem1:
    """Theorem 1 compiled once over Parameters ``rho``, ``eta``."""

    def __init__(self, problem: DesignProblem, sof):
        v0 = problem.nominal
        nx, nu, ny, nz = v0.A.shape[0], v0.B2.shape[1], v0.C1.shape[0], v0.C.shape[0]
        Fx, Fz = _F(ny, nx), _F(ny, nz)
        self.X = X = cp.Variable((nx, nx), symmetric=True)
        self.U = U = cp.Variable((ny, ny))
        self.V = V = cp.Variable((nu, ny))
        self.w = w = cp.Variable()
        self.rho = rho = cp.Parameter(nonneg=True)
        self.eta = eta = cp.Parameter(nonneg=True)
        W = cp.reshape(w, (1, 1), order="C")
        cons = [X >> EPS * np.eye(nx)]
        # x0 and -x0 give the same LMI (10): keep one of each pair.
        for x0 in box_vertices(sof.initial_box)[: 2 ** (nx - 1)]:
            x0 = x0.reshape(-1, 1)
            cons.append(cp.bmat([[W, w * x0.T], [w * x0, X]]) >> 0)                       # (10)
        for name, gamma in sof.peak.items():
            c = v0.C1[list(sof.measured).index(name)][None, :]
            cons.append(cp.bmat([[X, X @ c.T], [c @ X, gamma ** 2 * W]]) >> 0)            # (11)
        self.lmi12 = []
        for v in problem.vertices:
            B = v.B2
            M11 = v.A @ X - B @ V @ Fx
            M21 = v.C @ X - rho * (Fz.T @ V.T @ B.T)
            M31 = -eta * (V.T @ B.T) + v.C1 @ X - U @ Fx
            M = cp.bmat([[M11 + M11.T, M21.T, M31.T],
                         [M21, -np.eye(nz), (-rho * (U @ Fz)).T],                           # R folded into C: R = I
                         [M31, -rho * (U @ Fz), -eta * (U + U.T)]])
            self.lmi12.append(M)
            cons.append(M << -EPS * np.eye(nx + nz + ny))                                  # (12)
        self.problem = cp.Problem(cp.Maximize(w), cons)

    def solve(self, rho: float, eta: float):
        """``(beta, K_paper)`` or ``None`` if infeasible at this ``(rho, eta)``."""
        self.rho.value, self.eta.value = rho, eta
        for extra in ({}, {"equilibrate_enable": False}):
            try:
                self.problem.solve(solver=cp.CLARABEL, **SETTINGS, **extra)
            except Exception:               # noqa: BLE001 - solver failure = infeasible here
                continue
            except BaseException as exc:    # Clarabel's Rust panic surfaces as a BaseException
                if isinstance(exc, KeyboardInterrupt):
                    raise
                continue
            if self.problem.status == "optimal" and self.w.value and self.w.value > 0:
                return 1.0 / float(self.w.value), self.V.value @ np.linalg.inv(self.U.value)
        return None


def tune(thm: Theorem1, tuning: dict) -> tuple[float, float, int]:
    """``(rho, eta, solves)`` minimizing beta by differential evolution (paper §3)."""
    from scipy.optimize import differential_evolution

    bounds = tuning.get("bounds", [[1e-6, 0.01], [1e-6, 0.01]])
    count = [0]

    def cost(p):
        count[0] += 1
        out = thm.solve(float(p[0]), float(p[1]))
        return 1e3 if out is None else out[0]

    res = differential_evolution(cost, bounds, popsize=int(tuning.get("popsize", 5)),
                                 maxiter=int(tuning.get("maxiter", 100)), seed=int(tuning.get("seed", 0)),
                                 tol=float(tuning.get("tol", 0.0)), polish=False, strategy="rand1bin")
    return float(res.x[0]), float(res.x[1]), count[0]


def synthesize(problem: DesignProblem, sof) -> SynthesisResult:
    start = time.perf_counter()
    thm = Theorem1(problem, sof)
    details = {}
    rho, eta = sof.rho, sof.eta
    if rho is None or eta is None:
        rho, eta, solves = tune(thm, dict(sof.tuning))
        details.update(tuned=True, solves=solves)
    out = thm.solve(rho, eta)
    if out is None:
        raise InfeasibleDesign(f"design {problem.name!r} failed: Theorem 1 infeasible at rho={rho:g}, eta={eta:g} "
                               f"(solver status {thm.problem.status!r})")
    beta, K_paper = out
    seconds = time.perf_counter() - start
    residuals = {f"(12) vertex {i + 1}": min_eig(-M.value) for i, M in enumerate(thm.lmi12)}
    residuals["X"] = min_eig(thm.X.value)
    details.update(rho=rho, eta=eta, K_paper_convention=K_paper.tolist())
    return SynthesisResult(-K_paper, beta, "sof-cost", True,
                           SolveInfo("CLARABEL", thm.problem.status, seconds, None), residuals, details=details)


def worst_cost(sys, K, x0s) -> float:
    """``max_m x_m' P x_m``, ``P`` the closed loop's output-energy Gramian (exact J)."""
    A, _, C = sys.closed_loop(K)
    if np.linalg.eigvals(A).real.max() >= 0:
        return float("inf")
    P = sla.solve_continuous_lyapunov(A.T, -C.T @ C)
    return float(max(x @ P @ x for x in x0s))


def peak_output(sys, K, x0s, rows, horizon=5.0, dt=1e-3) -> np.ndarray:
    """Peak ``|C1 x(t)|`` per measured output over ``x0s``, by exact discretization."""
    A, _, _ = sys.closed_loop(K)
    Ad = sla.expm(A * dt)
    X = np.array(x0s).T
    peak = np.abs(sys.C1 @ X).max(axis=1)
    for _ in range(int(horizon / dt)):
        X = Ad @ X
        peak = np.maximum(peak, np.abs(sys.C1 @ X).max(axis=1))
    return peak


def verify(problem: DesignProblem, result: SynthesisResult, sof) -> dict:
    """Independent checks: stability, exact worst-case cost and simulated peaks against the bounds."""
    K = result.K
    x0s = box_vertices(sof.initial_box)
    systems = list(problem.vertices) + list(problem.samples) + [problem.nominal]
    abscissa = [float(np.linalg.eigvals(s.closed_loop(K)[0]).real.max()) for s in systems]
    costs = [worst_cost(s, K, x0s) for s in problem.vertices]
    cost_all = max(costs + [worst_cost(s, K, x0s) for s in problem.samples])
    peaks = np.max([peak_output(s, K, x0s, None) for s in problem.vertices], axis=0)
    failures = []
    if max(abscissa) >= 0:
        failures.append(f"closed loop unstable (max Re = {max(abscissa):.3g})")
    if cost_all > result.bound * (1 + 1e-6):
        failures.append(f"true worst-case cost {cost_all:.6g} exceeds beta {result.bound:.6g}")
    for name, gamma in sof.peak.items():
        p = float(peaks[list(sof.measured).index(name)])
        if p > gamma * (1 + 1e-6):
            failures.append(f"simulated peak |{name}| {p:.4g} exceeds {gamma:g}")
    return {
        "passed": not failures, "failures": failures,
        "checked": ["closed-loop eigenvalues at every vertex, sample and nominal",
                    "exact worst-case output energy max_m x_m'Px_m (Lyapunov) at every vertex and sample <= beta",
                    "peak |y_l| by exact-discretization simulation from every initial-condition vertex <= gamma_l",
                    "LMI residuals"],
        "stable_everywhere": max(abscissa) < 0, "worst_spectral_abscissa": max(abscissa),
        "worst_true_norm": cost_all, "bound_margin": (result.bound - cost_all) / result.bound,
        "min_lmi_residual": min(result.residuals.values()),
        "lmi_residuals": result.residuals,
        "peaks": {name: float(peaks[list(sof.measured).index(name)]) for name in sof.peak},
        "vertex": [{"cost": c} for c in costs],
        "nominal": {"cost": worst_cost(problem.nominal, K, x0s)},
    }
