"""Ride, handling and actuator metrics of a run, per simulation.

All from :class:`~suspension_sim.runner.Trajectories` and the model's
:class:`~suspension_sim.model.Probes`, at the control rate:

* body acceleration: the body's vertical (heave) acceleration, the finite
  difference of its recorded velocity (the mean over each control step);
* suspension travel: the travel joints, against the bump-stop position;
* tyre deflection: road height minus the wheel's height change (positive
  compresses the tyre); dynamic load ratio ``max |F - F_static| / F_static``;
* lift-off: time with zero tyre force (any wheel);
* actuator force: the dynamic part ``F - F_static`` (what the controller
  adds to the force that carries the static load), its peak and its RMS; the
  static part ``F_static`` on its own (largest over the struts; 0 where
  springs carry the weight); time at the force limit (which bounds the total
  force), and time rate-limited.

Corners are named as in the thesis, Portuguese initials: ``de`` dianteira
esquerda (front left), ``dd`` dianteira direita (front right), ``te``
traseira esquerda (rear left), ``td`` traseira direita (rear right); the half
car's ``d`` and ``t`` are its front and rear.  :func:`corner_name` spells
them out.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from .model import Probes
from .runner import Trajectories

_AT_LIMIT = 1e-9   # relative: a force this close to its limit is saturated

CORNERS = {"de": "front left", "dd": "front right", "te": "rear left", "td": "rear right",
           "d": "front", "t": "rear"}
CORNER_LEGEND = ("corners: de = front left, dd = front right, te = rear left, td = rear right "
                 "(thesis initials: dianteira/traseira, esquerda/direita)")


def corner_name(corner: str) -> str:
    """``"de"`` -> ``"front left (de)"``; the one corner of a quarter car or bench (``""``) is ``"wheel"``."""
    if not corner:
        return "wheel"
    full = CORNERS.get(corner)
    return f"{full} ({corner})" if full else corner


@dataclass(frozen=True)
class Metrics:
    label: str
    ok: bool
    status: str
    peak_body_acceleration: float     # m/s^2
    rms_body_acceleration: float      # m/s^2
    peak_travel: float                # m, any corner
    travel_limit: float | None        # m
    peak_tyre_deflection: float       # m, compression
    dynamic_load_ratio: float         # 1
    lift_off_time: float              # s, any wheel off the road
    peak_actuator_force: float        # N, dynamic part |F - F_static|, any strut
    rms_actuator_force: float         # N, dynamic part F - F_static, all struts
    static_actuator_force: float      # N, largest |F_static| of the struts
    saturation_time: float            # s, any strut at its force limit
    rate_limited_time: float          # s, any strut rate-limited

    def to_json(self) -> dict:
        return asdict(self)


# (field, table header, unit, scale from SI to the unit) of every number in the table
COLUMNS = (
    ("peak_body_acceleration", "acc pk", "m/s^2", 1.0),
    ("rms_body_acceleration", "acc rms", "m/s^2", 1.0),
    ("peak_travel", "travel pk", "mm", 1e3),
    ("travel_limit", "stop", "mm", 1e3),
    ("peak_tyre_deflection", "tyre defl pk", "mm", 1e3),
    ("dynamic_load_ratio", "DLR", "1", 1.0),
    ("lift_off_time", "lift-off", "s", 1.0),
    ("peak_actuator_force", "F dyn pk", "N", 1.0),
    ("rms_actuator_force", "F dyn rms", "N", 1.0),
    ("static_actuator_force", "F static", "N", 1.0),
    ("saturation_time", "sat", "s", 1.0),
    ("rate_limited_time", "rate lim", "s", 1.0),
)
LEGEND = ("units: in each header; DLR = max |F_tyre - F_static| / F_static; F dyn = strut force minus its static part "
          "(peak and RMS of the same signal); F static = the static strut force, largest strut (0: springs "
          "carry the weight); sat = time at the force limit; rate lim = time rate-limited")


def compute(tr: Trajectories, probes: list[Probes]) -> list[Metrics]:
    """The :class:`Metrics` of every simulation of ``tr``; ``probes`` has one per simulation."""
    dt = tr.control_step
    p = probes[0]
    tyre_static = np.array([q.tyre_static for q in probes])[:, None, :]
    strut_static = np.array([q.strut_static for q in probes])[:, None, :]
    acc = np.diff(tr.qvel[:, :, p.heave_dof], axis=1) / dt
    travel = tr.qpos[:, :, list(p.travel_qpos)] - tr.qpos[:, :1, list(p.travel_qpos)]
    deflection = tr.road[None] - tr.tyre_length   # the tyre's length is 0 at equilibrium
    load = tr.tyre_force / tyre_static
    dyn_force = tr.strut_force - strut_static
    out = []
    for i in range(tr.nsim):
        st = tr.status[i]
        n = len(acc[i]) if st.ok else max(1, int(round(st.stopped_at / dt)))
        f = tr.strut_force[i, :n]
        sat = (np.abs(f) >= p.force_limit * (1 - _AT_LIMIT)).any(axis=1) if p.force_limit else np.zeros(n, bool)
        out.append(Metrics(
            label=tr.labels[i], ok=st.ok, status=st.reason or "ok",
            peak_body_acceleration=float(np.abs(acc[i, :n]).max()),
            rms_body_acceleration=_rms(acc[i, :n]),
            peak_travel=float(np.abs(travel[i, :n]).max()), travel_limit=p.travel_limit,
            peak_tyre_deflection=float(deflection[i, :n].max()),
            dynamic_load_ratio=float(np.abs(load[i, :n] - 1).max()),
            lift_off_time=float((tr.tyre_force[i, :n] <= 0).any(axis=1).sum() * dt),
            peak_actuator_force=_peak(dyn_force[i, :n]), rms_actuator_force=_rms(dyn_force[i, :n]),
            static_actuator_force=_peak(strut_static[i, 0]),
            saturation_time=float(sat.sum() * dt),
            rate_limited_time=float(tr.rate_limited[i, :n].any(axis=1).sum() * dt)))
    return out


def _rms(a: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(a)))) if a.size else 0.0


def _peak(a: np.ndarray) -> float:
    return float(np.abs(a).max()) if a.size else 0.0


def table_rows(metrics: list[Metrics], names: list[str] | None = None) -> tuple[list[str], list[list[str]]]:
    """``(headers, rows)``: every header with its unit, numbers formatted, one row per simulation.

    ``names`` replaces the labels in the first column (default: the labels).
    """
    headers = ["simulation", *(f"{h} ({u})" for _, h, u, _ in COLUMNS), "status"]
    rows = []
    for k, m in enumerate(metrics):
        cells = [m.label if names is None else names[k]]
        for f, _, unit, scale in COLUMNS:
            v = getattr(m, f)
            cells.append("-" if v is None else f"{v * scale:.{_digits(unit, f)}f}")
        rows.append([*cells, m.status])
    return headers, rows


def _digits(unit: str, field: str) -> int:
    if field == "travel_limit":
        return 0
    return {"m/s^2": 3, "mm": 2, "1": 3, "s": 3, "N": 1}[unit]


def format_table(metrics: list[Metrics], names: list[str] | None = None) -> str:
    """One line per simulation, fixed columns, every header with its unit, a legend line (``units: ...``)."""
    headers, rows = table_rows(metrics, names)
    w = [max(len(h), *(len(r[j]) for r in rows)) for j, h in enumerate(headers)]

    def line(cells):
        first = f"{cells[0]:<{w[0]}}"
        mid = " ".join(f"{c:>{w[j + 1]}}" for j, c in enumerate(cells[1:-1]))
        return f"{first}  {mid}  {cells[-1]}".rstrip()

    head = line(headers)
    return "\n".join([head, "-" * len(head), *(line(r) for r in rows), LEGEND])
