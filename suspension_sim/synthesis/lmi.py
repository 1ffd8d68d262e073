"""Shared LMI machinery: problem scaling and a checked Clarabel solve through cvxpy.

Why scale: tyre stiffness ~1e5 against rho ~1e-9 puts the raw LMIs beyond
what an interior-point solver resolves (Clarabel reports
"optimal_inaccurate" on the full car).  A diagonal change of coordinates
``x = T x~``, ``u = S u~`` leaves every H2/H-infinity norm unchanged and makes
the variables O(1).
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import cvxpy as cp
import numpy as np
import scipy.linalg as sla

from ..errors import InfeasibleDesign
from . import solver
from .problem import DesignProblem, GeneralizedPlant
from .solver import SolveInfo

_OK = ("optimal",)


@dataclass(frozen=True)
class Scaling:
    T: np.ndarray   # states: x = T x~
    S: np.ndarray   # inputs: u = S u~

    def unscale_gain(self, K_scaled: np.ndarray) -> np.ndarray:
        """``u = K x`` from ``u~ = K~ x~``."""
        return self.S @ K_scaled @ np.linalg.inv(self.T)


def input_scaling(sys: GeneralizedPlant) -> np.ndarray:
    """``S`` so that each input's weight in ``D'D`` becomes 1."""
    w = np.sqrt(np.diag(sys.D.T @ sys.D))
    return np.diag(np.where(w > 0, 1.0 / np.where(w > 0, w, 1.0), 1.0))


def state_scaling(sys: GeneralizedPlant, S: np.ndarray) -> np.ndarray:
    """``T`` from the state spread of the nominal LQR loop driven by ``B1``.

    The controllability gramian of that loop is what ``X`` approximates in
    the H2 LMIs, so normalizing its diagonal makes ``X~`` near unit scale.
    Falls back to ``A``-balancing when LQR does not apply.
    """
    try:
        Q, R, N = sys.C.T @ sys.C, sys.D.T @ sys.D, sys.C.T @ sys.D
        P = sla.solve_continuous_are(sys.A, sys.B2, Q, R, s=N)
        K = -np.linalg.solve(R, sys.B2.T @ P + N.T)
        Af = sys.A + sys.B2 @ K
        Wc = sla.solve_continuous_lyapunov(Af, -sys.B1 @ sys.B1.T)
        d = np.sqrt(np.clip(np.diag(Wc), 0, None))
        if not np.all(np.isfinite(d)) or d.max() <= 0:
            raise ValueError
        d = np.maximum(d, 1e-6 * d.max())
        return np.diag(d)
    except (ValueError, np.linalg.LinAlgError):
        _, (scale, _perm) = sla.matrix_balance(sys.A, permute=False, separate=True)
        return np.diag(scale)


def scaling_for(problem: DesignProblem) -> Scaling:
    S = input_scaling(problem.nominal)
    return Scaling(state_scaling(problem.nominal, S), S)


def scaled(problem: DesignProblem, scale: Scaling) -> tuple[list[GeneralizedPlant], GeneralizedPlant]:
    return ([v.transformed(scale.T, scale.S) for v in problem.vertices],
            problem.nominal.transformed(scale.T, scale.S))


def sym(M):
    """``(M + M')/2`` for cvxpy expressions, so PSD constraints see symmetry."""
    return (M + M.T) / 2


def solve(problem: cp.Problem, design: str) -> SolveInfo:
    """Solve with Clarabel (``solver.LMI``, ``solver.EQUILIBRATE_THEN_NOT``); raise if not optimal."""
    start = time.perf_counter()

    def once(extra: dict) -> str:
        problem.solve(solver=cp.CLARABEL, warm_start=False, **solver.LMI, **extra)
        return problem.status

    status, _ = solver.with_retries(once, solver.EQUILIBRATE_THEN_NOT, lambda st: st in _OK)
    seconds = time.perf_counter() - start
    if status not in _OK:
        raise InfeasibleDesign(f"design {design!r} failed: solver status {status!r}")
    stats = problem.solver_stats
    return SolveInfo("CLARABEL", status, seconds, getattr(stats, "num_iters", None))


def min_eig(M: np.ndarray) -> float:
    return float(np.linalg.eigvalsh((M + M.T) / 2).min())
