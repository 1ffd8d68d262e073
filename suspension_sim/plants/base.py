"""The linear plant: ``dx/dt = A x + B1 w + B2 u``, with named signals."""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Mapping

import numpy as np


@dataclass(frozen=True)
class Plant:
    """A linear suspension plant at one parameter point.

    Attributes
    ----------
    model : str
        Registry name, e.g. ``"thesis-quarter"``.
    parameters : Mapping[str, float]
        The parameter values it was built from.
    A, B1, B2 : ndarray
        State matrix, road (disturbance) input matrix, actuator input matrix.
    states, disturbances, actuators : tuple of str
        Names of x, w and u, in order.
    road_offset : ndarray or None
        ``E`` (n x n_w): the static state offset produced by constant road
        heights ``w``, so that ``x_hat = x - E w`` is the thesis's change of
        variables for step inputs (§5.1-5.2).  None where the model has no
        unique static offset (no suspension spring to fix the body, or ``w``
        not a height).
    passive : bool
        True if built with the passive suspension elements.
    """

    model: str
    parameters: Mapping[str, float]
    A: np.ndarray
    B1: np.ndarray
    B2: np.ndarray
    states: tuple[str, ...]
    disturbances: tuple[str, ...]
    actuators: tuple[str, ...]
    road_offset: np.ndarray | None
    passive: bool = False
    units: Mapping[str, str] = field(default_factory=dict)

    @property
    def n_states(self) -> int:
        return self.A.shape[0]
