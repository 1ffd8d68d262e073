"""One reproduced number beside the published one, and the verdict categories ``reproduce`` uses.

Every comparison row gets one of four verdicts, or is "ours only":

* ``REPRODUCES``: our value, written as the seed writes that kind of
  number (``Printed``: cut or rounded to the printed decimals), is the
  printed value.
* ``WITHIN``: not that, but within the tolerance the seed's own numbers
  show for that kind of number (``Printed.tolerance``; the row's note and
  the table's header say which).
* ``BEATS``: our certified bound is below the published one.
* ``DIFFERS``: none of these; the relative error says by how much.
* ``OURS_ONLY``: evidence we computed, with nothing published to compare with.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from . import resources

CONTROLLERS = resources.folder("controllers")

REPRODUCES = "reproduces to the printed digits"
WITHIN = "within the seed's tolerance"
BEATS = "beats the published bound"
DIFFERS = "does not reproduce"
OURS_ONLY = "ours only"
VERDICTS = (REPRODUCES, WITHIN, BEATS, DIFFERS)


@dataclass(frozen=True)
class Row:
    item: str
    published: float | str
    ours: float | str
    rel_error: float | None
    verdict: str          # one of VERDICTS, or OURS_ONLY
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


def decimals_of(value: float) -> int:
    """Decimals in the shortest repr of ``value`` (0.56 -> 2, 62.15 -> 2, 6.3 -> 1)."""
    text = repr(float(value))
    return 0 if "e" in text or text.endswith(".0") else len(text.split(".")[1])


@dataclass(frozen=True)
class Printed:
    """How a seed prints one kind of number, and the tolerance its own numbers show.

    Attributes
    ----------
    rule : str
        ``"cut"`` or ``"round"`` to ``decimals``.
    decimals : int
        The printed decimals (an entry printed with more keeps its own).
    tolerance : float or None
        Absolute; ``WITHIN`` if ``|ours - published| <= tolerance``.  None where
        the seed shows none.
    why : str
        Where ``tolerance`` comes from, printed with the table.
    """

    rule: str
    decimals: int
    tolerance: float | None = None
    why: str = ""

    def written(self, value: float, published: float) -> float:
        """``value`` as the seed would print it beside ``published``."""
        d = max(self.decimals, decimals_of(published))
        return truncated(value, d) if self.rule == "cut" else round(value, d)

    def verdict(self, ours: float, published: float) -> str:
        d = max(self.decimals, decimals_of(published))
        if abs(self.written(ours, published) - published) < 0.5 * 10 ** -d:
            return REPRODUCES
        if self.tolerance is not None and abs(ours - published) <= self.tolerance * (1 + 1e-12):
            return WITHIN
        return DIFFERS

    def describe(self, why: bool = True) -> str:
        how = "cut" if self.rule == "cut" else "rounded"
        digits = "the printed decimals" if self.decimals == 0 else \
            f"{self.decimals} decimal{'s' if self.decimals != 1 else ''}"
        text = f"{how} to {digits}"
        if self.tolerance is not None:
            text += f"; tolerance ±{self.tolerance:g}" + (f" ({self.why})" if why else "")
        return text


def compare(item, published, ours, printed: Printed, note: str = "") -> Row:
    """A printed number against ours, judged by ``printed``."""
    if isinstance(ours, str) or isinstance(published, str):
        verdict = DIFFERS
    else:
        verdict = printed.verdict(ours, published)
    return Row(item, published, ours, _rel(ours, published), verdict, note)


def compare_bound(item, published: float, ours: float | str, printed: Printed, note: str = "") -> Row:
    """A guaranteed bound: below the published one (and verified, or we would have none) beats it."""
    row = compare(item, published, ours, printed, note)
    if row.verdict == DIFFERS and not isinstance(ours, str) and ours < published:
        return dataclasses.replace(row, verdict=BEATS)
    return row


def compare_gain(item, published, ours, unit: float, note: str = "", rtol: float = 1e-3) -> Row:
    """Gains entrywise, in one sign convention (ours, ``u = K x``), both already scaled as printed.

    ``REPRODUCES`` if every entry, rounded to the printed ``unit``, is the
    printed one; ``WITHIN`` if every entry is within
    ``max(unit, rtol * largest entry)``.
    """
    pub = np.atleast_2d(np.array(published, dtype=float))
    ours = np.atleast_2d(np.asarray(ours, dtype=float))
    err = np.abs(ours - pub).max()
    written = np.round(ours / unit) * unit
    scale = np.abs(pub).max()
    if np.abs(written - pub).max() < 0.5 * unit:
        verdict = REPRODUCES
    elif err <= max(unit, rtol * scale):
        verdict = WITHIN
    else:
        verdict = DIFFERS
    digits = max(0, -int(math.floor(math.log10(unit) + 1e-9)))
    return Row(item, _matrix(pub, digits), _matrix(written, digits), float(err / scale), verdict, note)


def _matrix(M: np.ndarray, digits: int) -> str:
    return "[" + "; ".join(" ".join(f"{x:.{digits}f}" for x in row) for row in M) + "]"


def ours_only(item, ours, note: str = "", published="-") -> Row:
    return Row(item, published, ours, None, OURS_ONLY, note)
