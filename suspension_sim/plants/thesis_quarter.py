"""Thesis 2-DOF quarter car: active (4.4) and passive (4.1).

States ``x = [y_s, y_c, y_s', y_c']`` (m, m/s): ``y_s`` the axle (unsprung
mass ``M_s``), ``y_c`` the body (``M_c``).  Road height ``w`` (m).  The
actuator force ``u`` (N) pushes the body up and the axle down.

Performance (5.1), (5.5)-(5.6)::

    J = integral rho u^2 + alpha (x1 - w)^2 + beta (x1 - x2)^2 dt
"""
from __future__ import annotations

import numpy as np

from .base import Plant
from .family import PlantFamily, weighted_output
from .multibody import Corner, assemble, scale_actuators
from .outputs import corner_signals

STATES = ("y_s", "y_c", "dy_s", "dy_c")
DISTURBANCES = ("w",)
ACTUATORS = ("u",)


def build(values, passive: bool = False) -> Plant:
    v = values
    corner = Corner(wheel=0, body=np.array([0.0, 1.0]), k_p=v["K_p"],
                    k_s=v["K_s"] if passive else 0.0, c_s=v["C_s"] if passive else 0.0)
    A, B1, B2 = assemble(np.diag([v["M_s"], v["M_c"]]), [corner])
    B2 = scale_actuators(B2, v, ACTUATORS)
    return Plant("thesis-quarter", dict(v), A, B1, B2,
                 STATES, DISTURBANCES, ACTUATORS,
                 road_offset=np.array([[1.0], [1.0], [0.0], [0.0]]), passive=passive,
                 outputs=tuple(corner_signals([corner], [""], A, B1, B2)))


def performance(values, weights):
    row = lambda *c: np.array(c, dtype=float)
    return weighted_output([
        ("handling", weights["alpha"], row(1, 0, 0, 0)),      # x1 - w, after the change of variables
        ("workspace", weights["beta"], row(1, -1, 0, 0)),
    ], len(ACTUATORS), weights["rho"])


MODEL = PlantFamily("thesis-quarter", STATES, DISTURBANCES, ACTUATORS,
                   weights={"alpha": 10.0, "beta": 1.0, "rho": 8e-10}, step=(1.0,),
                   build=build, performance=performance)
