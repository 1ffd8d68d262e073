"""LQR on the nominal plant (thesis §3.3, eqs. (3.13)-(3.14)).

``Q = C'C``, ``R = D'D``, cross term ``N = C'D``; ``K = -R^{-1}(B2'P + N')``
so that ``u = K x``.  The optimal cost from ``x0 = B1 w`` is ``Tr B1'PB1``, the
squared nominal H2 norm (§3.5.1: the H2 and LQR gains coincide).
"""
from __future__ import annotations

import time

import numpy as np
import scipy.linalg as sla

from ..errors import InfeasibleDesign
from .problem import DesignProblem
from .result import SynthesisResult
from .solver import SolveInfo


def riccati_gain(A, B2, C, D):
    """``(K, P)`` of the continuous-time algebraic Riccati equation."""
    Q, R, N = C.T @ C, D.T @ D, C.T @ D
    P = sla.solve_continuous_are(A, B2, Q, R, s=N)
    K = -np.linalg.solve(R, B2.T @ P + N.T)
    return K, P


def synthesize(problem: DesignProblem) -> SynthesisResult:
    nom = problem.nominal
    start = time.perf_counter()
    try:
        K, P = riccati_gain(nom.A, nom.B2, nom.C, nom.D)
    except (ValueError, np.linalg.LinAlgError) as exc:
        raise InfeasibleDesign(f"design {problem.name!r}: Riccati equation has no stabilizing solution ({exc})") from None
    seconds = time.perf_counter() - start
    Af = nom.A + nom.B2 @ K
    Cf = nom.C + nom.D @ K
    residual = Af.T @ P + P @ Af + Cf.T @ Cf  # = 0 at the Riccati solution
    bound = float(np.sqrt(max(np.trace(nom.B1.T @ P @ nom.B1), 0.0)))
    return SynthesisResult(K, bound, "h2", False, SolveInfo("scipy.solve_continuous_are", "optimal", seconds, None),
                           residuals={"riccati_relative": float(np.abs(residual).max() / max(np.abs(P).max(), 1e-300))})
