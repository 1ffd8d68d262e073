"""Thesis 7-DOF full car with anti-roll bars: active (A.45)-(A.51), passive (A.31)-(A.37).

States ``x = [y_de, y_dd, y_te, y_td, y_c, theta, psi, and their rates]``:
wheels front-left (d=dianteira, e=esquerda), front-right, rear-left,
rear-right; body heave; roll ``theta``; pitch ``psi`` (rad).  The body corner
over wheel ``de`` moves ``y_c + b_c theta - l_d psi`` (left at +b_c, front at
-l_d psi), as in (A.7)-(A.8).  Road heights ``w_de ... w_td``; actuators
``de, dd, te, td``.

Corrections, each checked by the tests against the thesis's scalar equations:

* (A.51) reads ``l_d(u_de - u_dd)``; moment balance and (A.55) give
  ``l_d(u_de + u_dd)``.
* (A.54) misplaces the anti-roll entries (``-K_bd/2b_c`` in column psi,
  ``K_bd`` for ``K_bt`` in row te); the stiffness is rebuilt from the energy of
  the bars, which reproduces (A.45)-(A.50) exactly.
* (A.33)-(A.34) print ``y_c' + y_te'`` in the damper term; (A.40) and the
  geometry give ``y_c' - y_te'``.
* The labels of F_1 and F_2 are swapped between §4.5.2 and (A.56).

Performance (5.22)-(5.25)::

    J = integral rho |u|^2 + alpha sum(x1..x4)^2 + gamma x6^2 + delta x7^2
        + beta sum_i (x_i - corner_i)^2 dt
"""
from __future__ import annotations

import numpy as np

from .base import Plant
from .family import PlantFamily, weighted_output
from .multibody import Corner, assemble, scale_actuators
from .outputs import corner_signals

STATES = ("y_de", "y_dd", "y_te", "y_td", "y_c", "theta", "psi",
          "dy_de", "dy_dd", "dy_te", "dy_td", "dy_c", "dtheta", "dpsi")
DISTURBANCES = ("w_de", "w_dd", "w_te", "w_td")
ACTUATORS = ("de", "dd", "te", "td")


def corner_points(v) -> dict[str, np.ndarray]:
    """``g_i`` over the 7 coordinates: body displacement at each corner."""
    bc, ld, lt = v["b_c"], v["l_d"], v["l_t"]
    return {"de": np.array([0, 0, 0, 0, 1, bc, -ld]), "dd": np.array([0, 0, 0, 0, 1, -bc, -ld]),
            "te": np.array([0, 0, 0, 0, 1, bc, lt]), "td": np.array([0, 0, 0, 0, 1, -bc, lt])}


def build(values, passive: bool = False) -> Plant:
    v = values
    g = corner_points(v)
    ks = {"de": v["K_sd"], "dd": v["K_sd"], "te": v["K_st"], "td": v["K_st"]}
    cs = {"de": v["C_sd"], "dd": v["C_sd"], "te": v["C_st"], "td": v["C_st"]}
    corners = [Corner(i, g[a], k_p=v["K_p"], k_s=ks[a] * passive, c_s=cs[a] * passive)
               for i, a in enumerate(ACTUATORS)]
    mass = np.diag([v["M_de"], v["M_dd"], v["M_te"], v["M_td"], v["M_c"], v["I_zz"], v["I_xx"]])
    track = 2 * v["b_c"]
    A, B1, B2 = assemble(mass, corners, anti_roll=[(0, 1, v["K_bd"], track), (2, 3, v["K_bt"], track)])
    B2 = scale_actuators(B2, v, ACTUATORS)
    return Plant("thesis-full", dict(v), A, B1, B2,
                 STATES, DISTURBANCES, ACTUATORS, road_offset=None, passive=passive,
                 outputs=tuple(corner_signals(corners, ACTUATORS, A, B1, B2)))


def performance(values, weights):
    g = corner_points(values)
    rows = []
    for i, a in enumerate(ACTUATORS):
        e = np.zeros(7)
        e[i] = 1.0
        rows.append((f"handling_{a}", weights["alpha"], np.r_[e, np.zeros(7)]))
    for j, name, w in ((5, "roll", weights["gamma"]), (6, "pitch", weights["delta"])):
        e = np.zeros(14)
        e[j] = 1.0
        rows.append((name, w, e))
    for i, a in enumerate(ACTUATORS):
        e = np.zeros(7)
        e[i] = 1.0
        rows.append((f"workspace_{a}", weights["beta"], np.r_[e - g[a], np.zeros(7)]))
    return weighted_output(rows, len(ACTUATORS), weights["rho"])


MODEL = PlantFamily("thesis-full", STATES, DISTURBANCES, ACTUATORS,
                   weights={"alpha": 10.0, "beta": 1.0, "gamma": 10.0, "delta": 10.0, "rho": 8e-10},
                   step=(1.0, 1.0, 1.0, 1.0), build=build, performance=performance)
