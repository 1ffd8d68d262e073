"""Assembly of the thesis's linear suspension models from corner geometry.

Every thesis model is point-mass wheels under a rigid body.  Each corner i has
a wheel coordinate ``e_i`` and a body attachment point whose vertical
displacement is ``g_i . X``.  The suspension deflection is
``s_i = (e_i - g_i) . X``.  The tyre is a spring ``K_p`` from the road height
``w_i`` to the wheel.  An actuator pushes the body up at ``g_i`` and the wheel
down.  An anti-roll bar of torsional stiffness ``K_b`` between corners l and r
stores ``K_b/2 * ((s_l - s_r) / track)**2``.

Building the matrices this way, rather than copying the printed ones, is how
the misprints in (A.51) and (A.54) are avoided; tests compare the result with
the thesis's scalar equations of motion (4.4), (4.6)-(4.9), (A.31)-(A.37) and
(A.45)-(A.50), written out term by term.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Corner:
    wheel: int            # index of the wheel coordinate in X
    body: np.ndarray      # g_i: body attachment displacement = g_i . X
    k_s: float = 0.0      # passive spring (0 for the active models)
    c_s: float = 0.0      # passive damper
    k_p: float = 0.0      # tyre stiffness


def assemble(mass: np.ndarray, corners: list[Corner],
             anti_roll: list[tuple[int, int, float, float]] = ()):
    """State-space matrices ``(A, B1, B2)`` of ``M X'' + C X' + K X = F_w w + F_u u``.

    ``anti_roll`` holds ``(left_corner, right_corner, K_b, track)``.
    The state is ``x = [X; X']``.
    """
    n = mass.shape[0]
    K = np.zeros((n, n))
    C = np.zeros((n, n))
    Fw = np.zeros((n, len(corners)))
    Fu = np.zeros((n, len(corners)))
    d = []
    for i, c in enumerate(corners):
        e = np.zeros(n)
        e[c.wheel] = 1.0
        di = e - c.body
        d.append(di)
        K += c.k_s * np.outer(di, di) + c.k_p * np.outer(e, e)
        C += c.c_s * np.outer(di, di)
        Fw[:, i] = c.k_p * e
        Fu[:, i] = -di
    for left, right, k_b, track in anti_roll:
        rel = (d[left] - d[right]) / track
        K += k_b * np.outer(rel, rel)
    Minv = np.linalg.inv(mass)
    Z, I = np.zeros((n, n)), np.eye(n)
    A = np.block([[Z, I], [-Minv @ K, -Minv @ C]])
    B1 = np.vstack([np.zeros((n, len(corners))), Minv @ Fw])
    B2 = np.vstack([np.zeros((n, len(corners))), Minv @ Fu])
    return A, B1, B2


def scale_actuators(B2: np.ndarray, values, actuators) -> np.ndarray:
    """``B2`` with each column scaled by its efficiency (0 = failed)."""
    from ..parameters import efficiency_key

    gain = values.get("actuator_efficiency", 1.0)
    scale = [gain * values.get(efficiency_key(a), 1.0) for a in actuators]
    return B2 * np.asarray(scale)[None, :]
