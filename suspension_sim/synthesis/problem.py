"""The design problem handed to every synthesis method.

``dx/dt = A x + B1 w + B2 u``, ``z = C x + D u``, one ``GeneralizedPlant`` per
polytope vertex (the thesis's ``M_i ~ (A, B2)_i``), plus the nominal point.
No solver here: verification reads these types without cvxpy.
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..lti import StateSpace


@dataclass(frozen=True)
class GeneralizedPlant:
    """One generalized plant: inputs ``w`` (through ``B1``) and ``u`` (``B2``), performance
    output ``z`` (``C``, ``D``) and, for static output feedback only, the measured ``y = C1 x``."""

    A: np.ndarray
    B1: np.ndarray
    B2: np.ndarray
    C: np.ndarray
    D: np.ndarray
    C1: np.ndarray | None = None

    def closed_loop(self, K: np.ndarray) -> StateSpace:
        """From ``w`` to ``z`` under ``u = K x`` (``u = K y`` under output feedback):
        ``(A + B2 K', B1, C + D K', 0)`` with ``K' = K C1``."""
        Kx = K if self.C1 is None else K @ self.C1
        return StateSpace.strictly_proper(self.A + self.B2 @ Kx, self.B1, self.C + self.D @ Kx)

    def transformed(self, T: np.ndarray, S: np.ndarray) -> "GeneralizedPlant":
        """The same system in coordinates ``x = T x~``, ``u = S u~``."""
        Ti = np.linalg.inv(T)
        return replace(self, A=Ti @ self.A @ T, B1=Ti @ self.B1, B2=Ti @ self.B2 @ S,
                       C=self.C @ T, D=self.D @ S,
                       C1=None if self.C1 is None else self.C1 @ T)


@dataclass(frozen=True)
class DesignProblem:
    """Vertices, nominal point and interior samples of one design (``name`` is the spec's)."""

    name: str
    vertices: tuple[GeneralizedPlant, ...]
    nominal: GeneralizedPlant
    samples: tuple[GeneralizedPlant, ...] = ()

    @property
    def n_states(self) -> int:
        return self.nominal.A.shape[0]

    @property
    def n_inputs(self) -> int:
        return self.nominal.B2.shape[1]
