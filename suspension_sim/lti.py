"""Linear time-invariant numerics shared by every stage (no MuJoCo, no cvxpy)."""
from __future__ import annotations

from dataclasses import dataclass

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


@dataclass(frozen=True)
class StateSpace:
    """``x' = A x + B u``, ``y = C x + D u``: the one state-space container of the project.

    Ours rather than ``control.StateSpace``: a frozen record of four arrays
    that every routine here reads as is (no state reduction, renaming or
    re-validation), so a closed loop is computed by the same arithmetic each
    time and the artifacts stay bit-for-bit reproducible; and python-control's
    H-infinity norm is not trusted on the stiff loops these designs produce
    (see ``analysis``).  python-control remains an independent reference in
    the tests.
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray

    @classmethod
    def strictly_proper(cls, A, B, C) -> "StateSpace":
        """``D = 0``."""
        return cls(A, B, C, np.zeros((C.shape[0], B.shape[1])))

    @property
    def n_states(self) -> int:
        return self.A.shape[0]

    def freq(self, w) -> np.ndarray:
        """``G(j w)`` for every ``w`` (rad/s): shape ``(len(w), ny, nu)``."""
        n = self.A.shape[0]
        w = np.asarray(w, float)
        if n == 0:
            return np.broadcast_to(self.D.astype(complex), (len(w),) + self.D.shape).copy()
        out = np.empty((len(w), self.C.shape[0], self.B.shape[1]), complex)
        for k in range(0, len(w), 2000):
            chunk = w[k:k + 2000]
            M = 1j * chunk[:, None, None] * np.eye(n) - self.A
            out[k:k + 2000] = self.D + self.C @ np.linalg.solve(M, np.broadcast_to(self.B, (len(chunk),) + self.B.shape))
        return out

    def step(self, t) -> np.ndarray:
        """Unit-step response on the uniform grid ``t`` (exact, ZOH): ``(len(t), ny, nu)``."""
        n, m = self.A.shape[0], self.B.shape[1]
        Phi, Gam = zoh(self.A, self.B, t[1] - t[0])
        x = np.zeros((n, m))
        out = np.empty((len(t), self.C.shape[0], m))
        for k in range(len(t)):
            out[k] = self.C @ x + self.D
            x = Phi @ x + Gam
        return out


def series(G1: StateSpace, G2: StateSpace) -> StateSpace:
    """``G2 G1`` (``G1`` first); states ``(x1, x2)``."""
    n1, n2 = G1.A.shape[0], G2.A.shape[0]
    A = np.block([[G1.A, np.zeros((n1, n2))], [G2.B @ G1.C, G2.A]])
    B = np.vstack([G1.B, G2.B @ G1.D])
    C = np.hstack([G2.D @ G1.C, G2.C])
    return StateSpace(A, B, C, G2.D @ G1.D)
