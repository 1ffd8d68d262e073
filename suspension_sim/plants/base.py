"""The linear plant: ``dx/dt = A x + B1 w + B2 u``, with named signals."""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Mapping, Sequence

import numpy as np

from ..errors import SuspensionSimError
from .outputs import Signal, parse_preview, state_signals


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
    outputs : tuple of Signal
        The named signals beyond the states (travel, body velocity and
        acceleration, wheel velocity, tyre deflection, road per corner);
        see :mod:`suspension_sim.plants.outputs`.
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
    outputs: tuple[Signal, ...] = ()

    @property
    def n_states(self) -> int:
        return self.A.shape[0]

    def signals(self) -> dict[str, Signal]:
        """Every named signal, by name: the states, then :attr:`outputs`."""
        states = state_signals(self.states, self.units, self.B1.shape[1], self.B2.shape[1])
        return {s.name: s for s in (*states, *self.outputs)}

    @property
    def corners(self) -> tuple[str, ...]:
        """The corner of each road column (disturbance ``w_<corner>``; ``""`` for a one-wheel model)."""
        return tuple(d[2:] if d.startswith("w_") else "" for d in self.disturbances)

    def preview(self, name: str) -> tuple[int, float] | None:
        """``(road column, distance in m)`` of a ``road_ahead_<d>[_<corner>]`` signal name, else None
        (see :mod:`suspension_sim.plants.outputs`)."""
        return parse_preview(name, self.corners)

    def to_statespace(self, outputs: Sequence[str] | None = None):
        """This plant as a ``control.StateSpace`` with inputs ``[w; u]`` and named outputs.

        Parameters
        ----------
        outputs : sequence of str, optional
            Signal names (see :meth:`signals`); default the states.  These are
            the names an imported controller measures in the loop.
        """
        import control

        known = self.signals()
        outputs = list(self.states if outputs is None else outputs)
        ahead = [o for o in outputs if o not in known and self.preview(o) is not None]
        if ahead:
            raise SuspensionSimError(f"{ahead[0]!r} is the road ahead, not an output of the plant: a preview "
                                     f"design models its delay (distance / speed) itself")
        unknown = [o for o in outputs if o not in known]
        if unknown:
            raise SuspensionSimError(f"unknown signal {unknown[0]!r}; known: {', '.join(known)}")
        C = np.array([known[o].C for o in outputs]).reshape(len(outputs), self.n_states)
        D = np.array([np.concatenate([known[o].Dw, known[o].Du]) for o in outputs]).reshape(len(outputs), -1)
        return control.ss(self.A, np.hstack([self.B1, self.B2]), C, D,
                          inputs=[*self.disturbances, *self.actuators], outputs=outputs,
                          states=list(self.states))
