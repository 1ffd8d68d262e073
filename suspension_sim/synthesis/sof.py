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
``(beta/gamma_l^2) C1l'C1l <= X^{-1}``.

``Theorem1`` states these LMIs literally in cvxpy, with ``rho`` and ``eta``
as Parameters so the problem compiles once; every design is its solve.
``DirectTheorem1`` is the same problem as Clarabel data affine in ``rho`` and
``eta``, scaled, solved directly: differential evolution runs on it (about
10 Clarabel iterations a solve instead of 30, a quarter of the time), and the
tests check that the two agree.
"""
from __future__ import annotations

import multiprocessing
import os
import time
from collections import Counter

import cvxpy as cp
import numpy as np
import scipy.linalg as sla

from ..errors import InfeasibleDesign
from . import conic, solver
from .lmi import min_eig
from .problem import DesignProblem
from ..verification import box_vertices
from .result import SynthesisResult
from .solver import SolveInfo

EPS = 1e-6


def _F(nrow, ncol):
    M = np.zeros((nrow, ncol))
    k = min(nrow, ncol)
    M[:k, :k] = np.eye(k)
    return M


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

        def once(extra: dict) -> str:
            self.problem.solve(solver=cp.CLARABEL, warm_start=False, **solver.THEOREM1, **extra)
            return self.problem.status

        status, _ = solver.with_retries(once, solver.EQUILIBRATE_THEN_NOT, lambda st: self._feasible(st))
        return (1.0 / float(self.w.value), self.V.value @ np.linalg.inv(self.U.value)) if self._feasible(status) else None

    def _feasible(self, status: str) -> bool:
        return status == "optimal" and bool(self.w.value) and self.w.value > 0


class DirectTheorem1:
    """Theorem 1 with its conic data built once, affine in ``rho`` and ``eta``,
    and Clarabel called directly: the fast path for differential evolution.

    It has the feasible set of ``Theorem1`` in the original variables; the
    rewrites are exact:

    * (10) ``[[w, w x'], [w x, X]] >= 0`` is ``w >= 0`` and ``X - w x x' >= 0``
      (Schur complement on ``w``): a 4x4 cone instead of 5x5.
    * (11) ``[[X, X c'], [c X, gamma^2 w]] >= 0`` is ``X >= 0`` and the scalar
      ``c X c' <= gamma^2 w`` (Schur complement on ``X``; (10) gives ``X >= 0``).
    * (12) ``M <= -eps I`` is imposed as ``D M D' <= -eps D D'``, ``D`` invertible.
    * Variables are scaled, ``X = T Xs T'``, ``U = SU o Us``, ``V = SV o Vs``,
      ``w = sw ws``, and ``D = diag(d) diag(T^-1, I, I)`` equilibrates (12),
      all from a reference solution (the first feasible point asked for is
      solved by ``Theorem1`` and becomes the reference; ``rescale`` moves it).
      Unscaled, the entries of ``X`` span 1 to 1e4 and Clarabel needs 30
      iterations; scaled, about 10.

    Lazy constraints: ``X >= eps I`` and the initial-condition vertices outside
    a working set (those near-active at the reference; 4 of the 8 on the
    paper's bench, of which 2 or 3 are active) are checked on every solution;
    if one is violated, the point is solved again with it.  So every beta
    returned is the full problem's, to solver tolerance, and depends only on
    ``(rho, eta)`` and the reference.  A point Clarabel fails on twice
    (without, then with its own equilibration) goes to ``Theorem1``.
    """

    #: The scaling above already equilibrates the data; Clarabel's own
    #: equilibration on top costs iterations (12 instead of 9.7 on the paper's
    #: DE points) and 7% "AlmostSolved".  So it is off first and on for the retry.
    ATTEMPTS = solver.NOT_THEN_EQUILIBRATE
    LAZY_RTOL = 1e-7        # a dropped constraint may be violated by this much (relative)
    NEAR_ACTIVE = 0.9       # working set: vertices with x'X^-1 x >= this times the largest, at the reference

    def __init__(self, problem: DesignProblem, sof, reference: Theorem1 | None = None):
        self.problem, self.sof = problem, sof
        self.cvxpy = reference if reference is not None else Theorem1(problem, sof)
        v0 = problem.nominal
        self.nx, self.nu, self.ny, self.nz = v0.A.shape[0], v0.B2.shape[1], v0.C1.shape[0], v0.C.shape[0]
        self.Fx, self.Fz = _F(self.ny, self.nx), _F(self.ny, self.nz)
        self.x0s = box_vertices(sof.initial_box)[: 2 ** (self.nx - 1)]      # x0 and -x0 give one LMI
        self.peaks = [(v0.C1[list(sof.measured).index(name)][None, :], gamma) for name, gamma in sof.peak.items()]
        self.scale = None
        self.version = 0
        self.working: frozenset = frozenset()
        self._data: dict = {}
        self.stats = Counter()

    # -- reference and scaling ------------------------------------------------
    def set_reference(self, rho: float, eta: float, X, U, V, w):
        """Scale from the solution ``(X, U, V, w)`` at ``(rho, eta)``; working set from its active vertices."""
        T = np.real(sla.sqrtm((X + X.T) / 2))
        Ti = np.linalg.inv(T)
        floor = lambda M: np.maximum(np.abs(M), 1e-3 * np.abs(M).max())   # noqa: E731
        rows = []
        for v in self.problem.vertices:
            M = self._lmi12(v, X, U, V, rho, eta)
            D0 = sla.block_diag(Ti, np.eye(self.nz), np.eye(self.ny))
            rows.append(1.0 / np.sqrt(np.abs(np.diag(D0 @ M @ D0.T))))
        self.scale = dict(T=T, Ti=Ti, SU=floor(U), SV=floor(V), sw=float(w), d=rows)
        q = self._ic_energy(X)
        self.working = frozenset(int(m) for m in np.nonzero(q >= self.NEAR_ACTIVE * q.max())[0])
        self.version += 1
        self._data.clear()

    def _lmi12(self, v, X, U, V, rho, eta):
        """The matrix of (12) at numeric values (the ``Theorem1`` layout)."""
        B, Fx, Fz = v.B2, self.Fx, self.Fz
        M11 = v.A @ X - B @ V @ Fx
        M21 = v.C @ X - rho * (Fz.T @ V.T @ B.T)
        M31 = -eta * (V.T @ B.T) + v.C1 @ X - U @ Fx
        return np.block([[M11 + M11.T, M21.T, M31.T],
                         [M21, -np.eye(self.nz), (-rho * (U @ Fz)).T],
                         [M31, -rho * (U @ Fz), -eta * (U + U.T)]])

    def _ic_energy(self, X) -> np.ndarray:
        """``x_m' X^-1 x_m`` for every kept initial-condition vertex."""
        L = np.linalg.cholesky((X + X.T) / 2)
        y = np.linalg.solve(L, np.array(self.x0s).T)
        return (y * y).sum(axis=0)

    # -- the program ------------------------------------------------------------
    def _program(self, rho: float, eta: float, working: frozenset):
        sc, nx, ny, nz = self.scale, self.nx, self.ny, self.nz
        T, Ti = sc["T"], sc["Ti"]
        p = conic.LMIProgram()
        X = p.symmetric(nx, T)
        U = p.matrix(ny, ny, sc["SU"])
        V = p.matrix(self.nu, ny, sc["SV"])
        w = p.scalar(sc["sw"])
        Xs = Ti @ X @ Ti.T
        if "X" in working:
            p.psd(Xs - EPS * (Ti @ Ti.T))                                          # X >= eps I
        for m in sorted(k for k in working if k != "X"):
            xt = (Ti @ self.x0s[m]).reshape(-1, 1)
            p.psd(Xs - xt @ w @ xt.T)                                              # (10)
        scalars = [w * (1 / sc["sw"])]                                             # w >= 0
        for c, gamma in self.peaks:
            scalars.append((gamma ** 2 * w - c @ X @ c.T) * (1 / (gamma ** 2 * sc["sw"])))   # (11)
        p.nonneg(conic.bmat([[e] for e in scalars]))
        for v, d in zip(self.problem.vertices, sc["d"]):                           # (12)
            B, Fx, Fz = v.B2, self.Fx, self.Fz
            M11 = v.A @ X - B @ V @ Fx
            M21 = v.C @ X - rho * (Fz.T @ V.T @ B.T)
            M31 = -eta * (V.T @ B.T) + v.C1 @ X - U @ Fx
            M = conic.bmat([[conic.He(M11), M21.T, M31.T],
                            [M21, -np.eye(nz), (-rho * (U @ Fz)).T],
                            [M31, -rho * (U @ Fz), -eta * conic.He(U)]])
            D = np.diag(d) @ sla.block_diag(Ti, np.eye(nz), np.eye(ny))
            p.psd(-(D @ M @ D.T) - EPS * (D @ D.T))
        p.maximize(w * (1 / sc["sw"]))
        return p, (X, U, V, w)

    def _data_for(self, working: frozenset):
        if working not in self._data:
            program = lambda q: self._program(q[0], q[1], working)[0]               # noqa: E731
            slices = program((0.0, 0.0)).slices()
            data = conic.ParametricData(lambda q: program(q).data(), 2, slices)
            self._data[working] = (data, self._program(0.0, 0.0, working)[1])
        return self._data[working]

    # -- solving ----------------------------------------------------------------
    def solve(self, rho: float, eta: float):
        """``(beta, K_paper)`` or ``None`` if infeasible at this ``(rho, eta)``, like ``Theorem1.solve``."""
        with conic.serial_blas():
            out = self._solve(rho, eta)
        return None if out is None else (1.0 / out[3], out[2] @ np.linalg.inv(out[1]))

    def _solve(self, rho: float, eta: float):
        """``(X, U, V, w)`` in the original variables, or ``None`` if infeasible."""
        if self.scale is None:
            return self._solve_cvxpy(rho, eta, reference=True)
        working = self.working
        while True:
            data, (X, U, V, w) = self._data_for(working)
            sol = conic.solve_data(*data.at((rho, eta)), solver.THEOREM1_DIRECT, self.ATTEMPTS)
            self.stats["direct"] += 1
            self.stats["iterations"] += sol.iterations
            if sol.status in ("PrimalInfeasible", "AlmostPrimalInfeasible"):
                return None             # a relaxation of Theorem 1 is infeasible, so Theorem 1 is
            if sol.x is None:
                return self._solve_cvxpy(rho, eta)
            Xv, wv = X.value(sol.x), float(w.value(sol.x)[0, 0])
            if wv <= 0:
                return None
            added = self._violated(Xv, wv, working)
            if not added:
                return Xv, U.value(sol.x), V.value(sol.x), wv
            self.stats["re-solved with more constraints"] += 1
            working = working | added

    def _solve_cvxpy(self, rho, eta, reference=False):
        self.stats["cvxpy"] += 1
        c = self.cvxpy
        if c.solve(rho, eta) is None:
            return None
        out = c.X.value, c.U.value, c.V.value, float(c.w.value)
        if reference:
            self.set_reference(rho, eta, *out)
        return out

    def rescale(self, rho: float, eta: float) -> bool:
        """Take the solution at ``(rho, eta)`` as the new reference (differential
        evolution calls this as its best point improves); ``False`` if infeasible."""
        out = self._solve(rho, eta)
        if out is not None:
            self.set_reference(rho, eta, *out)
        return out is not None

    @property
    def reference(self) -> dict:
        """What a worker process needs to use the same scaling (``adopt``)."""
        return dict(version=self.version, scale=self.scale, working=self.working)

    def adopt(self, reference: dict):
        if reference["version"] != self.version:
            self.scale, self.working, self.version = reference["scale"], reference["working"], reference["version"]
            self._data.clear()

    def _violated(self, X, w, working) -> frozenset:
        out = set()
        if "X" not in working and np.linalg.eigvalsh((X + X.T) / 2).min() < EPS * (1 - self.LAZY_RTOL):
            out.add("X")
        try:
            q = self._ic_energy(X)
        except np.linalg.LinAlgError:
            return frozenset(out | {"X"} | set(range(len(self.x0s))))
        beta = 1.0 / w
        out.update(int(m) for m in np.nonzero(q > beta * (1 + self.LAZY_RTOL))[0] if int(m) not in working)
        return frozenset(out)


_WORKER = None          # the solver a forked DE worker inherits


def _worker_solve(task):
    reference, points = task
    if reference is not None:
        _WORKER.adopt(reference)
    before = Counter(_WORKER.stats)
    out = [_WORKER.solve(float(r), float(e)) for r, e in points]
    return [None if o is None else o[0] for o in out], Counter(_WORKER.stats) - before


def default_workers() -> int:
    """Processes for the DE: the CPUs this process may use, at most 4."""
    try:
        n = len(os.sched_getaffinity(0))
    except AttributeError:      # not Linux
        n = os.cpu_count() or 1
    return max(1, min(n, 4))


RESCALE_FACTOR = 2.0    # rescale DirectTheorem1 when the best beta beats the reference's by this


def tune(thm: DirectTheorem1, tuning: dict, on_eval=None, workers: int | None = None) -> tuple[float, float, int]:
    """``(rho, eta, solves)`` minimizing beta by differential evolution (paper §3), on ``thm``.

    ``on_eval(rho, eta, beta_or_None)`` is called after every solve.

    The population of each generation is evaluated together (scipy's
    ``updating="deferred"``), split over ``workers`` forked processes
    (default ``default_workers()``).  Every value depends only on the point
    and on ``DirectTheorem1``'s reference, which changes only here, between
    generations, so the search is the same whatever the number of workers,
    one included.  The reference is the first feasible point (solved through
    cvxpy), then the best point so far each time its beta is
    ``RESCALE_FACTOR`` below the reference's: a scaling from far away costs
    about 17 iterations a solve instead of 12.
    """
    global _WORKER
    from scipy.optimize import differential_evolution

    bounds = tuning.get("bounds", [[1e-6, 0.01], [1e-6, 0.01]])
    workers = default_workers() if workers is None else max(1, int(workers))
    count = [0]
    pool = [None]
    best = [np.inf, None]              # beta, (rho, eta)
    ref_beta = [np.inf]

    def evaluate(points):
        global _WORKER
        betas = []
        while points and thm.scale is None:               # no reference yet: solve here
            out = thm.solve(float(points[0][0]), float(points[0][1]))
            betas.append(None if out is None else out[0])
            if out is not None:
                ref_beta[0] = out[0]
            points = points[1:]
        if not points:
            return betas
        if workers == 1:
            return betas + [None if o is None else o[0] for o in (thm.solve(float(r), float(e)) for r, e in points)]
        if pool[0] is None:
            _WORKER = thm
            pool[0] = multiprocessing.get_context("fork").Pool(workers)
        reference = thm.reference
        chunks = [c for c in np.array_split(np.asarray(points), workers) if len(c)]
        for part, stats in pool[0].map(_worker_solve, [(reference, c) for c in chunks]):
            betas += part
            thm.stats.update(stats)
        return betas

    def cost(x):                     # x: (2, S), the whole trial population of a generation
        if best[1] is not None and best[0] * RESCALE_FACTOR < ref_beta[0]:
            if thm.rescale(*best[1]):
                ref_beta[0] = best[0]
                thm.stats["rescaled"] += 1
        points = [tuple(p) for p in np.atleast_2d(x.T)]
        betas = evaluate(points)
        count[0] += len(points)
        for (r, e), b in zip(points, betas):
            if b is not None and b < best[0]:
                best[:] = [b, (float(r), float(e))]
            if on_eval is not None:
                on_eval(float(r), float(e), b)
        return np.array([1e3 if b is None else b for b in betas])

    try:
        res = differential_evolution(cost, bounds, popsize=int(tuning.get("popsize", 5)),
                                     maxiter=int(tuning.get("maxiter", 100)), seed=int(tuning.get("seed", 0)),
                                     tol=float(tuning.get("tol", 0.0)), polish=False, strategy="rand1bin",
                                     updating="deferred", vectorized=True)
    finally:
        if pool[0] is not None:
            pool[0].close()
            pool[0].join()
        _WORKER = None
    return float(res.x[0]), float(res.x[1]), count[0]


def synthesize(problem: DesignProblem, sof, on_eval=None) -> SynthesisResult:
    """Theorem 1 at the spec's ``rho``, ``eta``, or at the ones differential evolution finds.

    The search runs on ``DirectTheorem1``; the design itself is the solve of
    the literal LMIs (``Theorem1``, through cvxpy) at the point found.
    ``on_eval`` is passed to ``tune``.
    """
    start = time.perf_counter()
    thm = Theorem1(problem, sof)
    details = {}
    rho, eta = sof.rho, sof.eta
    if rho is None or eta is None:
        search = DirectTheorem1(problem, sof, thm)
        rho, eta, solves = tune(search, dict(sof.tuning), on_eval)
        found = search.solve(rho, eta)
        details.update(tuned=True, solves=solves,
                       search={"backend": "direct", "beta": None if found is None else found[0], **search.stats})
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
