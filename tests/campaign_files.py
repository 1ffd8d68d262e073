"""Small quarter-car campaign files shared by the campaign tests."""
from __future__ import annotations

import csv
from pathlib import Path


def quarter_campaign(controllers: list[str], duration: float, points: str, header: str = "") -> str:
    """A campaign file on the quarter car's 2 cm step, without baselines; ``points`` is its [points] body."""
    names = ", ".join(f'"{c}"' for c in controllers)
    return quarter_campaign_toml(f"[{names}]", duration, points, header)


def quarter_campaign_toml(controllers: str, duration: float, points: str, header: str = "") -> str:
    """The same, with ``controllers`` as TOML (a list that may hold inline tables) and ``header`` lines
    (such as ``worst_logs = 1``) before [model]."""
    return f'''controllers = {controllers}
baselines = false
{header.strip()}
[model]
name = "thesis-quarter"
[road]
kind = "step"
amplitude = 0.02
[timing]
control_step = 1e-3
duration = {duration}
[points]
{points.strip()}
'''


def read(path: Path) -> list[dict]:
    """A CSV file's rows."""
    with path.open(newline="") as f:
        return list(csv.DictReader(f))
