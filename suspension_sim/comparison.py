"""One reproduced number beside the published one: the row both ``reproduce`` sections print."""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

from . import resources

CONTROLLERS = resources.folder("controllers")


@dataclass(frozen=True)
class Row:
    item: str
    published: float | str
    ours: float | str
    rel_error: float | None
    verdict: str          # "reproduces", "does not reproduce"
    note: str = ""

    def to_json(self) -> dict:
        return dataclasses.asdict(self)


def _rel(ours, published) -> float | None:
    if isinstance(ours, str) or isinstance(published, str) or published == 0:
        return None
    return abs(ours - published) / abs(published)


def truncated(value: float, digits: int) -> float:
    """``value`` cut (not rounded) to ``digits`` decimals, as the thesis's tables print."""
    f = 10 ** digits
    return math.floor(value * f + 1e-9) / f


def compare(item, published, ours, ok: bool, note="") -> Row:
    return Row(item, published, ours, _rel(ours, published), "reproduces" if ok else "does not reproduce", note)
