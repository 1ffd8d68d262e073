"""Thesis 4-DOF half car (pitch plane): active (4.13) and passive (4.10).

States ``x = [y_sd, y_st, y_c, psi, and their rates]``: front and rear axles,
body heave at the centre of mass, body pitch (rad).  The body point over the
front axle moves ``y_c - l_d psi``, over the rear ``y_c + l_t psi``.  Road
heights ``w_d, w_t``; actuators ``u_d, u_t`` push the body up at each axle.

Misprint: the printed equation of motion for ``M_sd`` with controller reads
``-(K_p/M_sd)(y_sd - w_d + u_d)``; its own ``B2`` (-1/M_sd) is right and used.

Change of variables (5.14), corrected: the pitch offset is
``(w2 - w1)/(l_t + l_d)``, which is what reproduces the printed x_hat(0) (5.15).

Performance (5.13)::

    J = integral rho |u|^2 + alpha (x1^2 + x2^2) + delta x4^2
        + beta [(x1 - (x3 - l_d x4))^2 + (x2 - (x3 + l_t x4))^2] dt
"""
from __future__ import annotations

import numpy as np

from .base import Plant
from .family import PlantFamily, weighted_output
from .multibody import Corner, assemble, scale_actuators
from .outputs import corner_signals

STATES = ("y_sd", "y_st", "y_c", "psi", "dy_sd", "dy_st", "dy_c", "dpsi")
DISTURBANCES = ("w_d", "w_t")
ACTUATORS = ("d", "t")


def _attach(v):
    return {"d": np.array([0, 0, 1.0, -v["l_d"]]), "t": np.array([0, 0, 1.0, v["l_t"]])}


def build(values, passive: bool = False) -> Plant:
    v = values
    g = _attach(v)
    corners = [Corner(0, g["d"], k_p=v["K_p"], k_s=v["K_sd"] * passive, c_s=v["C_sd"] * passive),
               Corner(1, g["t"], k_p=v["K_p"], k_s=v["K_st"] * passive, c_s=v["C_st"] * passive)]
    A, B1, B2 = assemble(np.diag([v["M_sd"], v["M_st"], v["M_c"], v["I_xx"]]), corners)
    L = v["l_d"] + v["l_t"]
    E = np.zeros((8, 2))
    E[0, 0] = E[1, 1] = 1.0
    E[2] = [v["l_t"] / L, v["l_d"] / L]
    E[3] = [-1.0 / L, 1.0 / L]
    B2 = scale_actuators(B2, v, ACTUATORS)
    return Plant("thesis-half", dict(v), A, B1, B2,
                 STATES, DISTURBANCES, ACTUATORS, road_offset=E, passive=passive,
                 outputs=tuple(corner_signals(corners, ACTUATORS, A, B1, B2)))


def performance(values, weights):
    ld, lt = values["l_d"], values["l_t"]
    r = lambda *c: np.array(list(c) + [0] * 4, dtype=float)
    return weighted_output([
        ("handling_d", weights["alpha"], r(1, 0, 0, 0)),
        ("handling_t", weights["alpha"], r(0, 1, 0, 0)),
        ("pitch", weights["delta"], r(0, 0, 0, 1)),
        ("workspace_d", weights["beta"], r(1, 0, -1, ld)),
        ("workspace_t", weights["beta"], r(0, 1, -1, -lt)),
    ], len(ACTUATORS), weights["rho"])


MODEL = PlantFamily("thesis-half", STATES, DISTURBANCES, ACTUATORS,
                   weights={"alpha": 10.0, "beta": 1.0, "delta": 1.0, "rho": 8e-10}, step=(1.0, 1.5),
                   build=build, performance=performance)
