"""Small quarter-car scenario files shared by the tests (written to a tmp dir, run, logged)."""
from __future__ import annotations

from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def artifact(name: str, *extra: str) -> str:
    """A [controller] body for ``controllers/<name>.json``, plus ``extra`` key lines."""
    return "\n".join([f'kind = "artifact"', f'path = "{REPO / "controllers" / f"{name}.json"}"', *extra])


def quarter_step(controller: str, duration: float, tables: str = "", seed: int | None = None) -> str:
    """The quarter car on a 2 cm road step under ``controller`` (a [controller] body); ``tables`` go
    between [model] and [road] ([model.uncertainty], [actuator], ...); [timing] last."""
    return f"""
[model]
name = "thesis-quarter"
{tables.strip()}
[road]
kind = "step"
amplitude = 0.02

[controller]
{controller}

[timing]
control_step = 1e-3
duration = {duration}
""" + ("" if seed is None else f"seed = {seed}\n")


def lift_off(purpose: str, fault_time: float, duration: float, seed: int = 0) -> str:
    """The quarter car (M_c +-20%) on a 10 cm step that lifts the wheel, under LQR with a 1.5 kN force
    limit, its actuator at 50% from ``fault_time``: every signal kind a log holds is exercised."""
    return f"""
description = "{purpose}: quarter car, 10 cm step (lift-off), actuator at 50% from {fault_time:g} s"
[model]
name = "thesis-quarter"
[model.uncertainty]
M_c = 0.2
[actuator]
force_limit = 1500.0
[[fault]]
actuator = "u"
time = {fault_time}
efficiency = 0.5
[road]
kind = "step"
amplitude = 0.1
[controller]
{artifact("thesis_quarter_lqr")}
[timing]
control_step = 1e-3
duration = {duration}
seed = {seed}
"""
