"""Named output signals of a linear plant: everything the loop can measure.

Each signal is ``y = C x + Dw w + Du u`` in the plant's own coordinates and
SI units.  The names are the ones :meth:`Plant.to_statespace` exports and an
imported controller measures, so a design made on the exported plant plugs
straight back into the loop.  For a model with several corners every
per-corner signal is suffixed with the corner (``travel_de``); a model with
one corner has the bare names (``travel``).

========================  =====  ================================================
signal                    unit   meaning and sign
========================  =====  ================================================
*state name*              SI     a plant state, as in the plant's docstring
``travel``                m      body attachment above the wheel, from
                                 equilibrium (positive: extension)
``body_vel``              m/s    vertical velocity of the body above the corner
                                 (positive: up)
``body_acc``              m/s^2  vertical acceleration of the body above the
                                 corner (positive: up), measured from MuJoCo's
                                 ``qacc`` (so off-nominal points, lift-off, bump
                                 stops, limits and lag are in it); it depends
                                 on the command, so the loop samples it just
                                 before the new command, with the held one
``wheel_vel``             m/s    vertical velocity of the wheel (positive: up)
``tyre_deflection``       m      tyre compression from its static value
                                 (positive: compressed)
``road``                  m      road height under the wheel (multi-body models,
                                 whose disturbance is the road height)
``road_ahead_<d>``        m      preview: the road height ``d`` metres ahead of
                                 the wheel (``d`` a decimal number of metres,
                                 e.g. ``road_ahead_1.5``; per corner
                                 ``road_ahead_1.5_de``), i.e. the height the
                                 wheel meets ``d / speed`` seconds later at the
                                 road's ``speed`` (positive: up); every model
========================  =====  ================================================

``road_ahead_<d>`` is not a function of the plant's state and inputs (it is the
disturbance ahead of time), so :meth:`Plant.to_statespace` does not export
it: a preview design models the delay ``d / speed`` itself.  The loop samples
it from the scenario's road (:func:`suspension_sim.scenario.build_run`); a road
without a speed (a step without ``speed``, the square road, a CSV road) cannot
be previewed.

The command ``u`` is the strut force (N) on top of the static load, positive
pushing the body up and the wheel down.
"""
from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Sequence

import numpy as np

UNITS = {"travel": "m", "body_vel": "m/s", "body_acc": "m/s^2", "wheel_vel": "m/s",
         "tyre_deflection": "m", "road": "m"}


@dataclass(frozen=True)
class Signal:
    """``y = C x + Dw w + Du u`` (rows over the plant's states, disturbances, actuators).

    ``rate_of``: for an acceleration, the ``C`` row of the velocity it is the time derivative of
    (``y = rate_of . dx/dt``); the loop measures it from MuJoCo's ``qacc`` instead of this linear map.
    """

    name: str
    unit: str
    C: np.ndarray
    Dw: np.ndarray
    Du: np.ndarray
    rate_of: np.ndarray | None = None

    @property
    def feedthrough(self) -> bool:
        """True if the signal depends on the command itself (accelerations)."""
        return bool(np.any(self.Du != 0))


def corner_signals(corners, corner_names, A, B1, B2, disturbances_are_heights: bool = True):
    """The per-corner signals of a multi-body plant (``x = [X; X']``, corners from ``multibody``)."""
    n = A.shape[0] // 2
    nw, nu = B1.shape[1], B2.shape[1]
    zero_w, zero_u = np.zeros(nw), np.zeros(nu)
    out = []
    for i, (c, label) in enumerate(zip(corners, corner_names)):
        e = np.zeros(n)
        e[c.wheel] = 1.0
        g = np.asarray(c.body, float)
        pos = lambda row: np.concatenate([row, np.zeros(n)])
        vel = lambda row: np.concatenate([np.zeros(n), row])
        suffix = f"_{label}" if label else ""
        road = np.zeros(nw)
        road[i] = 1.0
        rows = [("travel", pos(g - e), zero_w, zero_u),
                ("body_vel", vel(g), zero_w, zero_u),
                ("body_acc", g @ A[n:], g @ B1[n:], g @ B2[n:], vel(g)),
                ("wheel_vel", vel(e), zero_w, zero_u),
                ("tyre_deflection", -pos(e), road, zero_u)]
        if disturbances_are_heights:
            rows.append(("road", np.zeros(2 * n), road, zero_u))
        out += [Signal(name + suffix, UNITS[name], *row) for name, *row in rows]
    return out


PREVIEW = "road_ahead"
_PREVIEW = re.compile(r"road_ahead_([0-9]+(?:\.[0-9]+)?)(?:_([a-z]+))?")


@dataclass(frozen=True)
class Preview:
    """A ``road_ahead_<d>`` signal: row ``row`` of ``y`` is road column ``column`` at ``distance`` m ahead."""

    row: int
    column: int
    distance: float


def parse_preview(name: str, corners: Sequence[str]) -> tuple[int, float] | None:
    """``(corner index, distance)`` of a ``road_ahead_<d>[_<corner>]`` name for a model whose road
    columns are the wheels ``corners`` (``("",)`` for one wheel), or None if it is not one."""
    match = _PREVIEW.fullmatch(name)
    if match is None:
        return None
    corner = match.group(2) or ""
    if corner not in corners:
        return None
    return corners.index(corner), float(match.group(1))


def state_signals(states, units, nw: int, nu: int):
    """One signal per plant state."""
    n = len(states)
    return [Signal(s, units.get(s, "SI"), np.eye(n)[i], np.zeros(nw), np.zeros(nu))
            for i, s in enumerate(states)]
