"""The Quanser active-suspension bench of the paper, eqs. (38)-(40), Table 1.

States, as the printed ``A`` of (38) implies::

    x1 = z_s - z_us      suspension deflection (m)
    x2 = z_s'            sprung-mass velocity (m/s)
    x3 = z_us - z_r      tyre deflection (m)
    x4 = z_us'           unsprung-mass velocity (m/s)

Misprint: (39) defines ``x2 = x1'`` and ``x4 = x3'``.  The printed ``A``
(row 1 ``[0 1 0 -1]``: ``x1' = x2 - x4``; row 3: ``x3' = x4`` less the road
velocity) only holds with the absolute velocities above, which is also the
Quanser manual's choice.  We keep the printed ``A`` and these states.

The disturbance is the road velocity ``z_r'`` (m/s), entering ``x3'`` and,
through the tyre damper ``B_us``, the unsprung mass.  The motor force
``u = F_c`` (N) pushes the sprung mass up; with efficiency ``k`` (40) the
plant sees ``k F_c``.
"""
from __future__ import annotations

import numpy as np

from .base import Plant
from .family import PlantFamily, weighted_output
from .multibody import scale_actuators
from .outputs import Signal

STATES = ("x1", "x2", "x3", "x4")
DISTURBANCES = ("dz_r",)
ACTUATORS = ("F_c",)


def build(values, passive: bool = True) -> Plant:
    v = values
    Ms, Mus, Bs, Bus, ks, kus = (v[k] for k in ("M_s", "M_us", "B_s", "B_us", "k_s", "k_us"))
    A = np.array([
        [0, 1, 0, -1],
        [-ks / Ms, -Bs / Ms, 0, Bs / Ms],
        [0, 0, 0, 1],
        [ks / Mus, Bs / Mus, -kus / Mus, -(Bs + Bus) / Mus],
    ])
    B1 = np.array([[0.0], [0.0], [-1.0], [Bus / Mus]])
    B2 = np.array([[0.0], [1 / Ms], [0.0], [-1 / Mus]])
    B2 = scale_actuators(B2, v, ACTUATORS)
    return Plant("quanser-bench", dict(v), A, B1, B2, STATES, DISTURBANCES, ACTUATORS, road_offset=None,
                 passive=True, outputs=_signals(A, B1, B2))


def _signals(A, B1, B2) -> tuple[Signal, ...]:
    """The bench's states are relative (x1 = z_s - z_us, x3 = z_us - z_r); no road height."""
    e = np.eye(4)
    w0, u0 = np.zeros(1), np.zeros(1)
    return (Signal("travel", "m", e[0], w0, u0), Signal("body_vel", "m/s", e[1], w0, u0),
            Signal("body_acc", "m/s^2", A[1], B1[1], B2[1], rate_of=e[1]), Signal("wheel_vel", "m/s", e[3], w0, u0),
            Signal("tyre_deflection", "m", -e[2], w0, u0))


def performance(values, weights):
    r = lambda *c: np.array(c, dtype=float)
    return weighted_output([
        ("deflection", weights["alpha"], r(1, 0, 0, 0)),
        ("tyre", weights["beta"], r(0, 0, 1, 0)),
    ], len(ACTUATORS), weights["rho"])


MODEL = PlantFamily("quanser-bench", STATES, DISTURBANCES, ACTUATORS,
                   weights={"alpha": 1.0, "beta": 1.0, "rho": 1e-6}, step=(),
                   build=build, performance=performance)
