"""H2 state feedback by LMIs: thesis Theorems 3.5.1 and 3.5.2.

Variables as in the thesis: ``X = X'``, ``Y`` (``K = Y X^{-1}``), ``Z``.
"""
from __future__ import annotations

import cvxpy as cp
import numpy as np

from .lmi import min_eig, scaled, scaling_for, solve, sym
from .problem import DesignProblem
from .result import SynthesisResult

MARGIN = 1e-7  # strict inequalities, in scaled coordinates


def optimal(problem: DesignProblem) -> SynthesisResult:
    """Theorem 3.5.1, (3.70)-(3.75): nominal H2-optimal gain."""
    scale = scaling_for(problem)
    _, s = scaled(problem, scale)
    n, m, nw = s.A.shape[0], s.B2.shape[1], s.B1.shape[1]
    X = cp.Variable((n, n), symmetric=True)
    Y = cp.Variable((m, n))
    Z = cp.Variable((nw, nw), symmetric=True)
    CXDY = s.C @ X + s.D @ Y
    lmi_372 = cp.bmat([[X, s.B1], [s.B1.T, Z]])                                      # (3.72)
    lmi_373 = cp.bmat([[-s.A @ X - X @ s.A.T - s.B2 @ Y - Y.T @ s.B2.T, CXDY.T],
                       [CXDY, np.eye(s.C.shape[0])]])                                  # (3.73)
    cons = [X >> MARGIN * np.eye(n), sym(lmi_372) >> 0, sym(lmi_373) >> MARGIN * np.eye(n + s.C.shape[0])]
    prob = cp.Problem(cp.Minimize(cp.trace(Z)), cons)
    info = solve(prob, problem.name)
    K = scale.unscale_gain(Y.value @ np.linalg.inv(X.value))
    residuals = {"X": min_eig(X.value), "(3.72)": min_eig(lmi_372.value), "(3.73)": min_eig(lmi_373.value)}
    return SynthesisResult(K, float(np.sqrt(prob.value)), "h2", False, info, residuals)


def guaranteed_cost(problem: DesignProblem) -> SynthesisResult:
    """Theorem 3.5.2, (3.85)-(3.90): one gain bounding the H2 norm on the polytope.

    ``B1`` is the nominal one, as in (3.88), unless the vertices carry their own
    (design option ``uncertain_disturbance``); ``B1 B1'`` is convex in the
    vertex, so imposing it at each vertex still bounds the interior.
    """
    scale = scaling_for(problem)
    verts, s = scaled(problem, scale)
    n, m = s.A.shape[0], s.B2.shape[1]
    X = cp.Variable((n, n), symmetric=True)
    Y = cp.Variable((m, n))
    Z = cp.Variable((s.C.shape[0],) * 2, symmetric=True)
    CXDY = s.C @ X + s.D @ Y
    lmi_387 = cp.bmat([[X, CXDY.T], [CXDY, Z]])                                        # (3.87)
    lmi_388 = [v.A @ X + X @ v.A.T + v.B2 @ Y + Y.T @ v.B2.T + v.B1 @ v.B1.T for v in verts]  # (3.88)
    cons = [X >> MARGIN * np.eye(n), sym(lmi_387) >> 0]
    cons += [sym(L) << -MARGIN * np.eye(n) for L in lmi_388]
    prob = cp.Problem(cp.Minimize(cp.trace(Z)), cons)
    info = solve(prob, problem.name)
    K = scale.unscale_gain(Y.value @ np.linalg.inv(X.value))
    residuals = {"X": min_eig(X.value), "(3.87)": min_eig(lmi_387.value)}
    residuals.update({f"(3.88) vertex {i + 1}": min_eig(-L.value) for i, L in enumerate(lmi_388)})
    return SynthesisResult(K, float(np.sqrt(prob.value)), "h2", True, info, residuals)
