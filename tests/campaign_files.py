"""Small quarter-car campaign files shared by the campaign tests."""
from __future__ import annotations

import csv
from pathlib import Path


def quarter_campaign(controllers: list[str], duration: float, points: str) -> str:
    """A campaign file on the quarter car's 2 cm step, without baselines; ``points`` is its [points] body."""
    names = ", ".join(f'"{c}"' for c in controllers)
    return f'''controllers = [{names}]
baselines = false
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
