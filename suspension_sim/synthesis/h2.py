"""H2 state feedback by LMIs: thesis Theorems 3.5.1 and 3.5.2.

Variables as in the thesis: ``X = X'``, ``Y`` (``K = Y X^{-1}``), ``Z``.

Theorem 3.5.2 has two implementations that solve the same problem:
``backend="cvxpy"`` states the LMIs (3.87)-(3.88) literally, and the default
``backend="direct"`` hands Clarabel the conic data directly (``conic``), in a
smaller equivalent form (see ``_guaranteed_cost_direct``).  The tests check
that they agree.
"""
from __future__ import annotations

import time

import cvxpy as cp
import numpy as np

from ..errors import InfeasibleDesign
from . import conic
from .lmi import Scaling, min_eig, scaled, scaling_for, solve, sym
from .problem import DesignProblem
from .result import SynthesisResult
from .solver import SolveInfo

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


def guaranteed_cost(problem: DesignProblem, backend: str = "direct") -> SynthesisResult:
    """Theorem 3.5.2, (3.85)-(3.90): one gain bounding the H2 norm on the polytope.

    ``B1`` is the nominal one, as in (3.88), unless the vertices carry their own
    (design option ``uncertain_disturbance``); ``B1 B1'`` is convex in the
    vertex, so imposing it at each vertex still bounds the interior.

    ``backend`` is ``"direct"`` (conic data built by hand, Clarabel called
    directly; falls back to cvxpy if Clarabel fails numerically) or
    ``"cvxpy"`` (the literal LMIs through cvxpy).
    """
    if backend == "cvxpy":
        return _guaranteed_cost_cvxpy(problem)
    if backend != "direct":
        raise ValueError(f"unknown backend {backend!r}")
    return _guaranteed_cost_direct(problem)


def guaranteed_cost_problem(problem: DesignProblem, scale: Scaling):
    """The literal cvxpy problem (3.85)-(3.90) in the coordinates of ``scale``.

    Returns ``(problem, X, Y, lmi_387, lmi_388)``; ``benchmarks`` solves it
    unscaled (``Scaling`` of identities) as the baseline.
    """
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
    return cp.Problem(cp.Minimize(cp.trace(Z)), cons), X, Y, lmi_387, lmi_388


def _guaranteed_cost_cvxpy(problem: DesignProblem) -> SynthesisResult:
    scale = scaling_for(problem)
    prob, X, Y, lmi_387, lmi_388 = guaranteed_cost_problem(problem, scale)
    info = solve(prob, problem.name)
    K = scale.unscale_gain(Y.value @ np.linalg.inv(X.value))
    residuals = {"X": min_eig(X.value), "(3.87)": min_eig(lmi_387.value)}
    residuals.update({f"(3.88) vertex {i + 1}": min_eig(-L.value) for i, L in enumerate(lmi_388)})
    return SynthesisResult(K, float(np.sqrt(prob.value)), "h2", True, info, residuals,
                           details={"backend": "cvxpy"})


def _guaranteed_cost_direct(problem: DesignProblem) -> SynthesisResult:
    """Theorem 3.5.2 with the conic data assembled by hand.

    The same problem as (3.87)-(3.88), in scaled coordinates, with two exact
    rewrites that make the Clarabel solve cheaper:

    * (3.87) bounds ``Tr Z`` by ``Tr (CX+DY) X^-1 (CX+DY)'``, which expands to
      ``Tr(QX) + 2 Tr(NY) + Tr(R Y X^-1 Y')`` with ``Q = C'C``, ``N = C'D``,
      ``R = D'D = LL'``.  Only the last term is nonlinear, and it is bounded by
      ``Tr Zu`` with ``[[Zu, L'Y], [Y'L, X]] >= 0`` (Schur complement): an
      ``(m+n)``-square LMI in place of the ``(nz+n)``-square one, ``Zu`` of the
      input dimension.  The minimum of ``Tr(QX) + 2 Tr(NY) + Tr Zu`` is the
      minimum of ``Tr Z``; the bound is its square root.
    * When ``D'D != 0`` the rest implies ``X > 0`` (``X`` is a diagonal block
      of the LMI above, and the strict (3.88) rules out a singular ``X``), so
      ``X >= margin I`` is checked on the solution and imposed, with a
      re-solve, only if it fails.

    Every PSD cone's rows get one column pattern (``conic.block_pattern``),
    which keeps Clarabel's factorization sparse; BLAS runs single-threaded
    (``conic.serial_blas``).
    """
    with conic.serial_blas():
        return _direct(problem)


def _direct(problem: DesignProblem) -> SynthesisResult:
    start = time.perf_counter()
    scale = scaling_for(problem)
    verts, s = scaled(problem, scale)
    n, m = s.A.shape[0], s.B2.shape[1]
    Q, N, R = s.C.T @ s.C, s.C.T @ s.D, s.D.T @ s.D
    w, E = np.linalg.eigh((R + R.T) / 2)
    keep = w > 1e-12 * max(w.max(initial=0.0), 1e-300)
    L = E[:, keep] * np.sqrt(w[keep])                                   # R = L L'

    def program(x_margin: bool):
        p = conic.LMIProgram()
        X, Y = p.symmetric(n), p.matrix(m, n)
        lmis = {}
        objective = (Q @ X).trace() + 2.0 * (N @ Y).trace()
        if L.shape[1]:
            Zu = p.symmetric(L.shape[1])
            LY = L.T @ Y
            lmis["(3.87), input part"] = p.psd(conic.bmat([[Zu, LY], [LY.T, X]]))
            objective = objective + Zu.trace()
        if x_margin:
            lmis["X"] = p.psd(X, MARGIN)
        for i, v in enumerate(verts):                                    # (3.88)
            lmis[f"(3.88) vertex {i + 1}"] = p.psd(-(conic.He(v.A @ X + v.B2 @ Y) + v.B1 @ v.B1.T), MARGIN)
        p.minimize(objective)
        return p, X, Y, lmis

    for x_margin in ((False, True) if L.shape[1] else (True,)):
        p, X, Y, lmis = program(x_margin)
        A, b, c, cones = p.data()
        sol = conic.solve_data(conic.sparse(A, conic.block_pattern(A != 0, p.slices())), b, c, cones)
        if sol.status in conic.INFEASIBLE:
            raise InfeasibleDesign(f"design {problem.name!r} failed: solver status {conic.cvxpy_status(sol.status)!r}")
        if sol.x is None:                  # numerical failure twice: the literal cvxpy form decides
            return _guaranteed_cost_cvxpy(problem)
        Xv = X.value(sol.x)
        if x_margin or min_eig(Xv) >= MARGIN:
            break
    Yv = Y.value(sol.x)
    K = scale.unscale_gain(Yv @ np.linalg.inv(Xv))
    residuals = {"X": min_eig(Xv)}
    residuals.update({name: min_eig(M.value(sol.x)) for name, M in lmis.items() if name != "X"})
    info = SolveInfo("CLARABEL", "optimal", time.perf_counter() - start, sol.iterations)
    return SynthesisResult(K, float(np.sqrt(max(sol.objective, 0.0))), "h2", True, info, residuals,
                           details={"backend": "direct"})
