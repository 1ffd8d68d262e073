"""CVXOPT's ``conelp`` on the hand-built conic data of :mod:`.conic` (issue #16).

The same program ``minimize c'x s.t. s = b - A x, s in K`` that Clarabel
solves, handed to CVXOPT's dense primal-dual interior-point method: a
zero cone becomes CVXOPT's equalities ``A x = b``, a nonnegative cone its
``'l'`` block and a PSD-triangle cone of size ``n`` an ``n x n`` block of
``'s'``.  CVXOPT stores a PSD block as the full matrix by columns, so row
``(i, j)`` of the triangle becomes rows ``(i, j)`` and ``(j, i)``, each
divided by ``sqrt(2)`` off the diagonal (Clarabel's ``svec`` multiplies
them by it).  The KKT systems are solved by CVXOPT's ``"chol"`` (the dense
Schur complement ``G' W^-1 W^-T G``, Cholesky), which on these problems
takes half the CPU time of its default ``"qr"``.

It is the cross-check of the Clarabel path (``tests/test_solver_backends.py``):
select it with ``conic.using("cvxopt")``.  It is not the default, since on
this project's problems it is slower than Clarabel (``benchmarks/synthesis.py
--backends``, README).  The result is a :class:`.conic.ConicSolution` with
Clarabel's status names and Clarabel's ``s``/``z`` layout.
"""
from __future__ import annotations

import ctypes
import time
from contextlib import contextmanager

import numpy as np
import scipy.sparse as sp

#: Clarabel setting -> CVXOPT option, for the settings both have.
_OPTIONS = {"tol_gap_abs": "abstol", "tol_gap_rel": "reltol", "tol_feas": "feastol", "max_iter": "maxiters"}
#: CVXOPT status -> Clarabel status (``"unknown"``: neither solved nor certified).
_STATUS = {"optimal": "Solved", "primal infeasible": "PrimalInfeasible", "dual infeasible": "DualInfeasible"}
_DEFAULTS = dict(abstol=1e-7, reltol=1e-7, feastol=1e-7, maxiters=400)


def _cones(cones) -> list[tuple[str, int]]:
    """``(kind, dim)`` of each Clarabel cone object: kind ``"zero"``, ``"nonneg"`` or ``"psd"``."""
    kinds = {"ZeroConeT": "zero", "NonnegativeConeT": "nonneg", "PSDTriangleConeT": "psd"}
    out = []
    for k in cones:
        name = type(k).__name__
        if name not in kinds:
            raise ValueError(f"the CVXOPT backend takes zero, nonnegative and PSD-triangle cones, not {name}")
        out.append((kinds[name], int(k.dim)))
    return out


class ConeRows:
    """Where each row of Clarabel's data goes in CVXOPT's ``(G, h)`` and ``(A, b)``.

    ``g_rows[r]`` is the Clarabel row of CVXOPT's row ``r`` of ``G``, scaled by
    ``g_weight[r]``; ``eq_rows`` are the zero cone's rows.  CVXOPT wants the
    ``'l'`` rows before the ``'s'`` blocks.
    """

    def __init__(self, cones):
        kinds = _cones(cones)
        starts = np.concatenate([[0], np.cumsum([n * (n + 1) // 2 if k == "psd" else n for k, n in kinds])])
        rows = {kind: [] for kind in ("zero", "nonneg")}
        psd_rows, psd_weight, self.psd = [], [], []
        for (kind, n), r0 in zip(kinds, starts):
            if kind != "psd":
                rows[kind].append(r0 + np.arange(n))
                continue
            j, i = np.tril_indices(n)                  # Clarabel's triangle: i <= j, by columns
            full = np.zeros((n, n), int)
            full[i, j] = full[j, i] = r0 + np.arange(len(i))
            weight = np.where(np.eye(n, dtype=bool), 1.0, 1 / np.sqrt(2.0))
            psd_rows.append(full.reshape(-1, order="F"))
            psd_weight.append(weight.reshape(-1, order="F"))
            self.psd.append((n, r0, i, j))
        self.eq_rows = np.concatenate(rows["zero"] or [np.zeros(0, int)]).astype(int)
        lin = np.concatenate(rows["nonneg"] or [np.zeros(0, int)]).astype(int)
        self.g_rows = np.concatenate([lin] + psd_rows).astype(int)
        self.g_weight = np.concatenate([np.ones(len(lin))] + psd_weight)
        self.dims = {"l": len(lin), "q": [], "s": [n for n, *_ in self.psd]}
        self.nonneg_rows = lin
        self.m = int(starts[-1])

    def to_clarabel(self, v: np.ndarray) -> np.ndarray:
        """A CVXOPT slack or multiplier over ``G``'s rows back in Clarabel's row layout (``svec``)."""
        out = np.zeros(self.m)
        nl = self.dims["l"]
        out[self.nonneg_rows] = v[:nl]
        r = nl
        for n, r0, i, j in self.psd:
            M = v[r:r + n * n].reshape(n, n, order="F")
            M = (M + M.T) / 2
            out[r0:r0 + len(i)] = M[i, j] * np.where(i == j, 1.0, np.sqrt(2.0))
            r += n * n
        return out


def _cvxopt_blas():
    """``openblas_set_num_threads`` of the OpenBLAS CVXOPT's wheel bundles, if loaded (Linux), else None.

    That copy (0.3.15) lacks the thread-local call ``conic.serial_blas`` uses;
    only CVXOPT calls it, so setting it process-wide touches nothing else.
    """
    try:
        with open("/proc/self/maps") as f:
            paths = sorted({line.split()[-1] for line in f if "cvxopt.libs/libopenblas" in line})
    except OSError:
        return None
    for path in paths:
        try:
            lib = ctypes.CDLL(path)
            return lib.openblas_set_num_threads, lib.openblas_get_num_threads
        except (OSError, AttributeError):
            continue
    return None


@contextmanager
def _serial():
    calls = _cvxopt_blas()
    if calls is None:
        yield
        return
    set_threads, get_threads = calls
    previous = get_threads()
    set_threads(1)
    try:
        yield
    finally:
        set_threads(previous)


def solve_data(A, b, c, cones, settings: dict | None = None):
    """CVXOPT ``conelp`` on Clarabel's data ``(A, b, c, cones)``, a :class:`.conic.ConicSolution`.

    ``settings`` are Clarabel's: the tolerances and ``max_iter`` carry over,
    the rest (regularization, equilibration) has no CVXOPT counterpart and is
    ignored.  One attempt: an ``"unknown"`` CVXOPT status is returned as is,
    with no solution, as Clarabel's unsolved statuses are.
    """
    from cvxopt import matrix, solvers   # optional: only this backend needs it

    from .conic import ConicSolution

    start = time.perf_counter()
    options = dict(_DEFAULTS, show_progress=False)
    for key, value in (settings or {}).items():
        if key in _OPTIONS:
            options[_OPTIONS[key]] = value
    layout = ConeRows(cones)
    A = A.toarray() if sp.issparse(A) else np.asarray(A, float)
    b = np.asarray(b, float)
    G = A[layout.g_rows] * layout.g_weight[:, None]
    h = b[layout.g_rows] * layout.g_weight
    eq = {}
    if len(layout.eq_rows):
        eq = dict(A=matrix(A[layout.eq_rows]), b=matrix(b[layout.eq_rows]))
    with _serial():
        out = solvers.conelp(matrix(np.asarray(c, float)), matrix(G), matrix(h), layout.dims,
                             kktsolver="chol", options=options, **eq)
    seconds = time.perf_counter() - start
    status = _STATUS.get(out["status"], out["status"])
    if status != "Solved":
        return ConicSolution(status, None, None, None, float("nan"), int(out["iterations"]), seconds, 1)
    x = np.array(out["x"]).ravel()
    z = layout.to_clarabel(np.array(out["z"]).ravel())
    if len(layout.eq_rows):
        z[layout.eq_rows] = np.array(out["y"]).ravel()
    s = b - A @ x
    return ConicSolution(status, x, z, s, float(out["primal objective"]), int(out["iterations"]), seconds, 1)
