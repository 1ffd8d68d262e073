"""The design problem handed to every synthesis method.

``dx/dt = A x + B1 w + B2 u``, ``z = C x + D u``, one ``LinearSystem`` per
polytope vertex (the thesis's ``M_i ~ (A, B2)_i``), plus the nominal point.
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np


@dataclass(frozen=True)
class LinearSystem:
    """One generalized plant.  ``C1`` is the measured output (SOF only)."""

    A: np.ndarray
    B1: np.ndarray
    B2: np.ndarray
    C: np.ndarray
    D: np.ndarray
    C1: np.ndarray | None = None

    def closed_loop(self, K: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(A + B2 K', B1, C + D K')`` with ``K' = K C1`` under output feedback."""
        Kx = K if self.C1 is None else K @ self.C1
        return self.A + self.B2 @ Kx, self.B1, self.C + self.D @ Kx

    def transformed(self, T: np.ndarray, S: np.ndarray) -> "LinearSystem":
        """The same system in coordinates ``x = T x~``, ``u = S u~``."""
        Ti = np.linalg.inv(T)
        return replace(self, A=Ti @ self.A @ T, B1=Ti @ self.B1, B2=Ti @ self.B2 @ S,
                       C=self.C @ T, D=self.D @ S,
                       C1=None if self.C1 is None else self.C1 @ T)


@dataclass(frozen=True)
class DesignProblem:
    """Vertices, nominal point and interior samples of one design.

    ``labels`` name the vertices (their parameter values) for reports.
    """

    name: str
    vertices: tuple[LinearSystem, ...]
    nominal: LinearSystem
    samples: tuple[LinearSystem, ...] = ()
    options: dict = field(default_factory=dict)

    @property
    def n_states(self) -> int:
        return self.nominal.A.shape[0]

    @property
    def n_inputs(self) -> int:
        return self.nominal.B2.shape[1]
