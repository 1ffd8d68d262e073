"""Where a road step leaves the linear regime.

The thesis's steps are normalized (unit amplitude); MuJoCo needs a physical
one.  :func:`step_sweep` runs the closed loop at increasing amplitudes and
compares each response, divided by its amplitude, with the linear plant's
under the same zero-order hold.  Below the first nonlinearity that is
triggered (tyre lift-off, a bump stop, the force limit) the two agree to
the integrator's accuracy; the sweep names the first one triggered.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .controllers import Controller
from .model import CompiledModel, discretize, probes
from .plants import get_model
from .runner import LoopSettings, road_controls, run_batch


@dataclass(frozen=True)
class StepPoint:
    amplitude: float          # m
    deviation: float          # max |x/a - x_lin/a| / max |x_lin/a|
    triggered: tuple[str, ...]


def linear_response(cm: CompiledModel, controller: Controller, heights: np.ndarray, dt: float,
                    x0: np.ndarray | None = None, delay: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """States and commands ``(x, u)`` of the linear closed loop under the runner's zero-order hold.

    The reference the MuJoCo loop is checked against: the plant discretized
    exactly (matrix exponential) at the control step, the controller's law
    applied at each sample (one sample late with ``delay``), and the road
    held like the runner holds it.
    """
    plant = get_model(cm.name).build(cm.values, cm.options.passive)
    Ad, B1d, B2d = discretize(plant, dt)
    law = getattr(controller, "linear_law", controller.law)(plant.n_states, dt)   # accelerations by the linear map
    w = road_controls(cm, heights, dt)
    x = np.zeros((len(w) + 1, plant.n_states))
    u = np.zeros((len(w), B2d.shape[1]))
    if x0 is not None:
        x[0] = x0
    xi = np.zeros(law.A.shape[0]) if law.dynamic else None
    pending = np.zeros(B2d.shape[1])
    for k in range(len(w)):
        y = law.M @ x[k] + (law.W @ heights[k] if law.W is not None else 0.0)
        now = law.D @ y
        if xi is not None:
            now += law.C @ xi
            xi = law.A @ xi + law.B @ y
        u[k], pending = (pending, now) if delay else (now, now)
        x[k + 1] = Ad @ x[k] + B1d @ w[k] + B2d @ u[k]
    return x, u


def step_sweep(cm: CompiledModel, controller: Controller, amplitudes, duration: float = 2.0,
               dt: float = 1e-3) -> list[StepPoint]:
    """The step response's departure from linear at each amplitude (m, every wheel)."""
    settings = LoopSettings(duration=duration, control_step=dt)
    unit = np.ones((settings.samples + 1, len(cm.disturbances)))
    if cm.name == "quanser-bench":   # its road stage ramps over the first step
        unit[0] = 0.0
    x_lin, _ = linear_response(cm, controller, unit, dt)
    p = probes(cm)
    out = []
    for a in amplitudes:
        tr = run_batch([cm], a * unit, controller, settings)
        dev = float(np.abs(tr.x[0] / a - x_lin).max() / np.abs(x_lin).max())
        out.append(StepPoint(float(a), dev, _triggered(tr, p)))
    return out


def _triggered(tr, p) -> tuple[str, ...]:
    found = []
    if (tr.tyre_force[0] <= 0).any():
        found.append("tyre lift-off")
    travel = np.abs(tr.qpos[0][:, list(p.travel_qpos)]).max()
    if p.travel_limit is not None and travel >= p.travel_limit:
        found.append("bump stop")
    if p.force_limit is not None and np.abs(tr.strut_force[0]).max() >= p.force_limit * (1 - 1e-9):
        found.append("force limit")
    return tuple(found)


def linear_limit(points: list[StepPoint], tolerance: float = 1e-3) -> StepPoint | None:
    """The first point whose deviation exceeds ``tolerance``, or None."""
    return next((p for p in points if p.deviation > tolerance), None)
