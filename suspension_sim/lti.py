"""Linear time-invariant numerics shared by every stage (no MuJoCo, no cvxpy)."""
from __future__ import annotations

import numpy as np
import scipy.linalg


def zoh(A: np.ndarray, B: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Zero-order-hold discretization ``(Ad, Bd)`` of ``x' = A x + B u`` over ``dt``.

    Exact for an input held constant over each step: the matrix exponential of
    ``[[A, B], [0, 0]] dt`` (Van Loan), whose top blocks are ``e^{A dt}`` and
    ``∫_0^dt e^{A s} ds B``.
    """
    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float).reshape(A.shape[0], -1)
    n, m = B.shape
    M = np.zeros((n + m, n + m))
    M[:n, :n], M[:n, n:] = A, B
    E = scipy.linalg.expm(M * dt)
    return E[:n, :n], E[:n, n:]
