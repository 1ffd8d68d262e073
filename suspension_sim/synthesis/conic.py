"""LMIs assembled by hand into Clarabel's conic form, and a direct Clarabel solve.

The cvxpy formulations in ``h2``, ``hinf`` and ``sof`` are the readable
reference.  On small problems compiling them costs more than solving them
(cvxpy canonicalizes every ``bmat`` block), re-solving a DPP problem still
pays for cvxpy's parameter handling on every call, and on the full car the
data cvxpy hands Clarabel factor badly (see ``block_pattern``).  Here an LMI is an
affine map ``x -> L0 + sum_j x_j L_j`` stored as dense arrays, and a program
is the Clarabel problem

    minimize c'x   subject to   s = b - A x,   s in K,

with ``K`` a product of zero, nonnegative and PSD-triangle cones.  For an LMI
``L(x) >= 0`` the slack is ``s = svec(L(x))``: ``b = svec(L0)`` and column
``j`` of ``A`` is ``-svec(L_j)``.  Clarabel's ``svec`` is the upper triangle
by columns with off-diagonal entries times sqrt(2).

A program whose data are affine in a few scalars (``rho``, ``eta`` of the SOF
theorem) is assembled once as ``A0 + sum_k p_k A_k`` on one sparsity pattern
(``ParametricData``), so a re-solve only forms one value vector.
"""
from __future__ import annotations

import contextvars
import ctypes
import time
from contextlib import contextmanager
from dataclasses import dataclass

import clarabel
import numpy as np
import scipy.linalg  # noqa: F401 - loads scipy's OpenBLAS, which Clarabel calls for LAPACK
import scipy.sparse as sp

from . import solver


SOLVED = ("Solved",)
INFEASIBLE = ("PrimalInfeasible", "DualInfeasible", "AlmostPrimalInfeasible", "AlmostDualInfeasible")
_CVXPY_NAMES = {"Solved": "optimal", "AlmostSolved": "optimal_inaccurate",
                "PrimalInfeasible": "infeasible", "AlmostPrimalInfeasible": "infeasible_inaccurate",
                "DualInfeasible": "unbounded", "AlmostDualInfeasible": "unbounded_inaccurate"}


def cvxpy_status(status: str) -> str:
    """Clarabel's status under the name cvxpy gives it (artifacts use cvxpy's names)."""
    return _CVXPY_NAMES.get(status, status)


_BLAS_THREADS = None


def _blas_thread_setters():
    """``openblas_set_num_threads_local`` of every OpenBLAS this process has loaded (Linux)."""
    global _BLAS_THREADS
    if _BLAS_THREADS is None:
        setters = []
        try:
            with open("/proc/self/maps") as f:
                paths = sorted({line.split()[-1] for line in f
                                if "openblas" in line.lower() and line.rstrip().endswith(".so")})
        except OSError:
            paths = []
        for path in paths:
            try:
                fn = ctypes.CDLL(path).openblas_set_num_threads_local
            except (OSError, AttributeError):
                continue
            fn.argtypes, fn.restype = [ctypes.c_int], ctypes.c_int
            setters.append(fn)
        _BLAS_THREADS = setters
    return _BLAS_THREADS


@contextmanager
def serial_blas():
    """OpenBLAS on one thread while inside; the previous thread count is restored on exit.

    Clarabel's PSD cones make many LAPACK calls on matrices of size 4 to 30
    (through scipy's OpenBLAS), and the scaling makes a few more through
    numpy's.  Threaded, each such call hands work to a second thread; on two
    cores with anything else running that costs more than the arithmetic
    (measured: the quarter-car H2 solve 47 ms threaded, 16 ms serial).
    ``openblas_set_num_threads_local`` is used, but OpenBLAS's pthreads
    build applies it process-wide, so BLAS calls other threads make meanwhile
    run on one thread too (results are unchanged).  A no-op where OpenBLAS
    lacks the call (before 0.3.27) or is not found.
    """
    setters = _blas_thread_setters()
    previous = [fn(1) for fn in setters]
    try:
        yield
    finally:
        for fn, n in zip(setters, previous):
            fn(n)


class Affine:
    """A matrix-valued affine function ``const + sum_j x_j coef[..., j]`` of the
    program's variables (``coef`` may be narrower than the current variable count)."""

    __slots__ = ("prog", "const", "coef")
    __array_ufunc__ = None          # so that ``ndarray @ Affine`` defers to ``__rmatmul__``

    def __init__(self, prog: "LMIProgram", const, coef):
        self.prog, self.const, self.coef = prog, np.asarray(const, float), np.asarray(coef, float)

    @property
    def shape(self):
        return self.const.shape

    def _wide(self, k: int) -> np.ndarray:
        pad = k - self.coef.shape[2]
        return self.coef if pad == 0 else np.concatenate([self.coef, np.zeros(self.shape + (pad,))], axis=2)

    def _lift(self, other) -> "Affine":
        if isinstance(other, Affine):
            return other
        other = np.asarray(other, float)
        if other.ndim == 0:
            other = np.full(self.shape, float(other))
        return Affine(self.prog, other, np.zeros(other.shape + (0,)))

    def __add__(self, other):
        other = self._lift(other)
        k = max(self.coef.shape[2], other.coef.shape[2])
        return Affine(self.prog, self.const + other.const, self._wide(k) + other._wide(k))

    __radd__ = __add__

    def __neg__(self):
        return Affine(self.prog, -self.const, -self.coef)

    def __sub__(self, other):
        return self + (-self._lift(other))

    def __rsub__(self, other):
        return self._lift(other) + (-self)

    def __mul__(self, scalar: float):
        return Affine(self.prog, scalar * self.const, scalar * self.coef)

    __rmul__ = __mul__

    def __matmul__(self, M):
        M = np.asarray(M, float)
        return Affine(self.prog, self.const @ M, np.einsum("ijk,jl->ilk", self.coef, M))

    def __rmatmul__(self, M):
        M = np.asarray(M, float)
        return Affine(self.prog, M @ self.const, np.einsum("li,ijk->ljk", M, self.coef))

    @property
    def T(self):
        return Affine(self.prog, self.const.T, self.coef.transpose(1, 0, 2))

    def trace(self) -> "Affine":
        """``tr(M)`` as a ``1 x 1`` expression."""
        return Affine(self.prog, np.trace(self.const).reshape(1, 1),
                      np.trace(self.coef, axis1=0, axis2=1).reshape(1, 1, -1))

    def value(self, x: np.ndarray) -> np.ndarray:
        return self.const + self.coef @ x[: self.coef.shape[2]]


def He(M: Affine) -> Affine:
    """``M + M'``."""
    return M + M.T


def bmat(blocks) -> Affine:
    """Block matrix of ``Affine`` and constant blocks (``None`` is a zero block)."""
    prog = next(b.prog for row in blocks for b in row if isinstance(b, Affine))
    rows = [next(np.shape(b.const if isinstance(b, Affine) else b)[0] for b in row if b is not None)
            for row in blocks]
    cols = [next(np.shape(row[j].const if isinstance(row[j], Affine) else row[j])[1]
                 for row in blocks if row[j] is not None) for j in range(len(blocks[0]))]
    k = max(b.coef.shape[2] for row in blocks for b in row if isinstance(b, Affine))
    const = np.zeros((sum(rows), sum(cols)))
    coef = np.zeros((sum(rows), sum(cols), k))
    r0 = np.concatenate([[0], np.cumsum(rows)])
    c0 = np.concatenate([[0], np.cumsum(cols)])
    for i, row in enumerate(blocks):
        for j, b in enumerate(row):
            if b is None:
                continue
            sl = (slice(r0[i], r0[i + 1]), slice(c0[j], c0[j + 1]))
            if isinstance(b, Affine):
                const[sl] = b.const
                coef[sl] = b._wide(k)
            else:
                const[sl] = b
    return Affine(prog, const, coef)


def _triu_columnwise(n: int):
    """Indices ``(i, j)``, ``i <= j``, of the upper triangle ordered by columns."""
    j, i = np.tril_indices(n)   # the lower triangle by rows is the upper triangle by columns
    return i, j


def svec(M: np.ndarray) -> np.ndarray:
    """Clarabel's PSD-triangle vectorization of the symmetric part of ``M`` (any trailing axes)."""
    n = M.shape[0]
    i, j = _triu_columnwise(n)
    S = (M + np.swapaxes(M, 0, 1)) / 2
    w = np.where(i == j, 1.0, np.sqrt(2.0))
    return S[i, j] * (w if S.ndim == 2 else w[:, None])


def smat(v: np.ndarray, n: int) -> np.ndarray:
    """Inverse of ``svec``."""
    i, j = _triu_columnwise(n)
    M = np.zeros((n, n))
    vals = np.asarray(v) / np.where(i == j, 1.0, np.sqrt(2.0))
    M[i, j] = vals
    M[j, i] = vals
    return M


class LMIProgram:
    """Variables, linear and LMI constraints, and a linear objective."""

    def __init__(self):
        self.nvar = 0
        self.cones: list[tuple[str, int, Affine]] = []   # (kind, size, expression)
        self.objective: Affine | None = None

    # -- variables ---------------------------------------------------------
    def _new(self, shape, basis) -> Affine:
        k = basis.shape[2]
        coef = np.zeros(shape + (self.nvar + k,))
        coef[..., self.nvar:] = basis
        self.nvar += k
        return Affine(self, np.zeros(shape), coef)

    def symmetric(self, n: int, T: np.ndarray | None = None) -> Affine:
        """An ``n x n`` symmetric variable ``T Xs T'`` (``n(n+1)/2`` scalars in ``Xs``)."""
        i, j = _triu_columnwise(n)
        basis = np.zeros((n, n, len(i)))
        basis[i, j, np.arange(len(i))] = 1.0
        basis[j, i, np.arange(len(i))] = 1.0
        if T is not None:
            basis = np.einsum("ai,ijk,bj->abk", T, basis, T)
        return self._new((n, n), basis)

    def matrix(self, rows: int, cols: int, scale: np.ndarray | None = None) -> Affine:
        """A full ``rows x cols`` variable ``scale o Vs`` (elementwise), scalars column-major."""
        basis = np.eye(rows * cols).reshape(cols, rows, rows * cols).transpose(1, 0, 2)
        if scale is not None:
            basis = basis * np.asarray(scale, float)[:, :, None]
        return self._new((rows, cols), basis)

    def scalar(self, scale: float = 1.0) -> Affine:
        """A scalar variable ``scale * s`` as a ``1 x 1`` matrix."""
        return self._new((1, 1), np.full((1, 1, 1), float(scale)))

    # -- constraints -------------------------------------------------------
    def psd(self, M: Affine, margin: float = 0.0) -> Affine:
        """``M >= margin I`` (``M`` symmetric up to rounding)."""
        n = M.shape[0]
        lhs = M - margin * np.eye(n) if margin else M
        self.cones.append(("psd", n, lhs))
        return M

    def nonneg(self, e: Affine, margin: float = 0.0) -> Affine:
        """Every entry of ``e`` ``>= margin``."""
        lhs = e - margin if margin else e
        self.cones.append(("nonneg", int(np.prod(e.shape)), lhs))
        return e

    def maximize(self, e: Affine):
        self.objective = -e

    def minimize(self, e: Affine):
        self.objective = e

    # -- assembly ----------------------------------------------------------
    def data(self):
        """``(A, b, c, cones)``: Clarabel's data, ``A`` as a dense array."""
        rows_A, rows_b = [], []
        for kind, n, e in self.cones:
            coef = e._wide(self.nvar)
            if kind == "psd":
                rows_b.append(svec(e.const))
                rows_A.append(-svec(coef))
            else:
                rows_b.append(e.const.reshape(-1, order="F"))
                rows_A.append(-coef.reshape(-1, self.nvar, order="F"))
        c = self.objective._wide(self.nvar).reshape(self.nvar)
        return np.vstack(rows_A), np.concatenate(rows_b), c, self.cone_list()

    def cone_list(self):
        return [clarabel.PSDTriangleConeT(n) if kind == "psd" else clarabel.NonnegativeConeT(n)
                for kind, n, _ in self.cones]

    def slices(self):
        """Row slice of each cone in ``A``, ``b`` and Clarabel's ``s``/``z``."""
        out, r = [], 0
        for kind, n, _ in self.cones:
            m = n * (n + 1) // 2 if kind == "psd" else n
            out.append(slice(r, r + m))
            r += m
        return out


def block_pattern(pattern: np.ndarray, slices) -> np.ndarray:
    """Widen a boolean sparsity pattern so every row of a cone has the cone's column union.

    Why: Clarabel factors the KKT matrix ``[[P, A'], [A, -H]]`` with ``H``
    dense inside each PSD cone.  The cheap elimination order takes one cone
    at a time, then the variables.  The minimum-degree ordering finds it only
    when a cone's rows look alike, i.e. have one column pattern; with the
    raw pattern it interleaves cones and the factor fills in (the full car's
    H2 guaranteed cost: 2.1 million nonzeros in ``L`` instead of 0.5 million,
    two to three times the time; cvxpy's data for the literal LMIs: 2.7
    million, a nearly dense factor).  The added entries are explicit zeros.
    """
    out = pattern.copy()
    for sl in slices:
        used = pattern[sl].any(axis=0)
        out[sl] = out[sl] | used
    return out


def sparse(A: np.ndarray, pattern: np.ndarray) -> sp.csc_matrix:
    """``A`` in CSC form on ``pattern`` (a superset of its nonzeros), zeros kept explicit."""
    cols, rows = np.nonzero(pattern.T)           # column-major order, as CSC stores it
    indptr = np.concatenate([[0], np.cumsum(np.bincount(cols, minlength=A.shape[1]))])
    return sp.csc_matrix((A[rows, cols], rows, indptr), shape=A.shape)


@dataclass
class ConicSolution:
    status: str
    x: np.ndarray | None
    z: np.ndarray | None
    s: np.ndarray | None
    objective: float
    iterations: int
    seconds: float
    attempts: int


# -- issue #16 hook: the same data to another backend (cvxopt_backend), for the cross-check ----
BACKENDS = ("clarabel", "cvxopt")
_BACKEND = contextvars.ContextVar("conic_backend", default="clarabel")


@contextmanager
def using(backend: str):
    """Inside, ``solve_data`` hands its data to ``backend`` (``"clarabel"``, the default, or ``"cvxopt"``)."""
    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {BACKENDS}, got {backend!r}")
    token = _BACKEND.set(backend)
    try:
        yield
    finally:
        _BACKEND.reset(token)
# -- end of the issue #16 hook ------------------------------------------------------------------


def solve_data(A, b, c, cones, settings=solver.LMI, attempts=solver.EQUILIBRATE_THEN_NOT) -> ConicSolution:
    """Clarabel on ``(A, b, c, cones)`` with ``settings`` (``solver.LMI`` by default) and
    ``solver.DIRECT``, retried over ``attempts`` unless solved or certified infeasible
    (``solver.with_retries``).  Each solve builds a fresh solver: no warm start.

    ``status`` is Clarabel's (``"Solved"``, ``"PrimalInfeasible"``, ...);
    ``x``, ``z``, ``s`` are set only when solved.
    """
    if _BACKEND.get() == "cvxopt":     # issue #16 hook (see ``using``)
        from . import cvxopt_backend
        return cvxopt_backend.solve_data(A, b, c, cones, settings)
    start = time.perf_counter()
    n = A.shape[1]
    P = sp.csc_matrix((n, n))
    A = A if sp.issparse(A) else sp.csc_matrix(A)
    result = [None]

    def once(extra: dict) -> str:
        result[0] = None
        s = clarabel.DefaultSettings()
        s.verbose = False
        for k, v in {**settings, **solver.DIRECT, **extra}.items():
            setattr(s, k, v)
        with serial_blas():
            result[0] = clarabel.DefaultSolver(P, c, A, b, cones, s).solve()
        return str(result[0].status)

    status, tries = solver.with_retries(once, attempts,
                                        lambda st: st in SOLVED or st in ("PrimalInfeasible", "DualInfeasible"))
    out = result[0]
    seconds = time.perf_counter() - start
    if out is None or status not in SOLVED:
        return ConicSolution(status, None, None, None, float("nan"), 0 if out is None else out.iterations,
                             seconds, tries)
    return ConicSolution(status, np.array(out.x), np.array(out.z), np.array(out.s), float(out.obj_val),
                         out.iterations, seconds, tries)


class ParametricData:
    """``A(p) = A0 + sum_k p_k A_k`` (and ``b``, ``c`` likewise) on one CSC pattern.

    ``build(values)`` must return ``(A, b, c, cones)`` of the same shape and
    cones for every ``values``; the data must be affine in them, which is
    checked at one extra point.  ``slices`` (the cones' rows) widens the
    pattern as ``block_pattern`` does.
    """

    def __init__(self, build, n_params: int, slices=None):
        base = build(np.zeros(n_params))
        self.cones = base[3]
        A0, b0, c0 = base[:3]
        dA, db, dc = [], [], []
        for k in range(n_params):
            e = np.zeros(n_params)
            e[k] = 1.0
            A, b, c, _ = build(e)
            dA.append(A - A0), db.append(b - b0), dc.append(c - c0)
        probe = np.linspace(0.3, 0.7, n_params)
        A, b, c, _ = build(probe)
        pred = A0 + sum(p * d for p, d in zip(probe, dA))
        scale = max(1.0, np.abs(A).max())
        if np.abs(A - pred).max() > 1e-9 * scale:
            raise ValueError("program data are not affine in the parameters")
        pattern = (A0 != 0) | np.any([d != 0 for d in dA], axis=0)
        if slices is not None:
            pattern = block_pattern(pattern, slices)
        cols, rows = np.nonzero(pattern.T)
        self.indptr = np.concatenate([[0], np.cumsum(np.bincount(cols, minlength=A0.shape[1]))])
        self.indices, self.shape = rows, A0.shape
        self.v0 = A0[rows, cols]
        self.dv = np.array([d[rows, cols] for d in dA]).reshape(n_params, -1)
        self.b0, self.db = b0, np.array(db).reshape(n_params, -1)
        self.c0, self.dc = c0, np.array(dc).reshape(n_params, -1)

    def at(self, values):
        values = np.asarray(values, float)
        A = sp.csc_matrix((self.v0 + values @ self.dv, self.indices, self.indptr), shape=self.shape)
        return A, self.b0 + values @ self.db, self.c0 + values @ self.dc, self.cones
