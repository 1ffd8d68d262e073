"""H-infinity state feedback by LMIs: thesis Theorems 3.6.2, 3.6.3, and the
mixed H2/H-infinity Theorem 3.6.1 imposed at every vertex.

Variables as in the thesis: ``X``, ``Y`` (``K = Y X^{-1}``), ``mu = gamma^-2``.
"""
from __future__ import annotations

import cvxpy as cp
import numpy as np

from .lmi import min_eig, scaled, scaling_for, solve, sym
from .problem import DesignProblem, GeneralizedPlant
from .result import SynthesisResult

MARGIN = 1e-7


def _bounded_real(v: GeneralizedPlant, X, Y, mu):
    """The block of (3.116)/(3.127)/(3.111); must be >= 0."""
    CXDY = v.C @ X + v.D @ Y
    return cp.bmat([[-v.A @ X - X @ v.A.T - v.B2 @ Y - Y.T @ v.B2.T - mu * (v.B1 @ v.B1.T), CXDY.T],
                    [CXDY, np.eye(v.C.shape[0])]])


def _gamma_min(problem: DesignProblem, systems, scale, over_polytope, eq) -> SynthesisResult:
    n, m = systems[0].A.shape[0], systems[0].B2.shape[1]
    X = cp.Variable((n, n), symmetric=True)
    Y = cp.Variable((m, n))
    mu = cp.Variable(nonneg=True)
    blocks = [_bounded_real(v, X, Y, mu) for v in systems]
    size = n + systems[0].C.shape[0]
    cons = [X >> MARGIN * np.eye(n)] + [sym(b) >> MARGIN * np.eye(size) for b in blocks]
    prob = cp.Problem(cp.Maximize(mu), cons)
    info = solve(prob, problem.name)
    K = scale.unscale_gain(Y.value @ np.linalg.inv(X.value))
    residuals = {"X": min_eig(X.value)}
    residuals.update({f"{eq} vertex {i + 1}" if over_polytope else eq: min_eig(b.value) for i, b in enumerate(blocks)})
    return SynthesisResult(K, float(1 / np.sqrt(mu.value)), "hinf", over_polytope, info, residuals,
                           details={"mu": float(mu.value)})


def optimal(problem: DesignProblem) -> SynthesisResult:
    """Theorem 3.6.2, (3.115)-(3.118): nominal minimum-gamma gain."""
    scale = scaling_for(problem)
    _, s = scaled(problem, scale)
    return _gamma_min(problem, [s], scale, False, "(3.116)")


def guaranteed_cost(problem: DesignProblem) -> SynthesisResult:
    """Theorem 3.6.3, (3.126)-(3.129): one gain bounding gamma on the polytope."""
    scale = scaling_for(problem)
    verts, _ = scaled(problem, scale)
    return _gamma_min(problem, verts, scale, True, "(3.127)")


def mixed(problem: DesignProblem, gamma: float) -> SynthesisResult:
    """Theorem 3.6.1, (3.108)-(3.113), at every vertex with one ``X``.

    Minimizes the H2 bound ``sqrt(Tr Z)`` subject to ``||H||_inf <= gamma`` on
    the whole polytope.
    """
    scale = scaling_for(problem)
    verts, s = scaled(problem, scale)
    n, m, nw = s.A.shape[0], s.B2.shape[1], s.B1.shape[1]
    X = cp.Variable((n, n), symmetric=True)
    Y = cp.Variable((m, n))
    Z = cp.Variable((nw, nw), symmetric=True)
    mu = gamma ** -2
    lmi_3110 = cp.bmat([[X, s.B1], [s.B1.T, Z]])                                      # (3.110)
    blocks = [_bounded_real(v, X, Y, mu) for v in verts]                              # (3.111)
    size = n + s.C.shape[0]
    cons = [X >> MARGIN * np.eye(n), sym(lmi_3110) >> 0] + [sym(b) >> MARGIN * np.eye(size) for b in blocks]
    prob = cp.Problem(cp.Minimize(cp.trace(Z)), cons)
    info = solve(prob, problem.name)
    K = scale.unscale_gain(Y.value @ np.linalg.inv(X.value))
    residuals = {"X": min_eig(X.value), "(3.110)": min_eig(lmi_3110.value)}
    residuals.update({f"(3.111) vertex {i + 1}": min_eig(b.value) for i, b in enumerate(blocks)})
    return SynthesisResult(K, float(np.sqrt(prob.value)), "h2", True, info, residuals,
                           extra_bounds={"hinf": float(gamma)})
