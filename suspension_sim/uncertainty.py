"""Polytopic uncertainty over named physical parameters.

Each uncertain parameter is given as a relative half-range (``0.2`` means
±20% about its nominal value) or an absolute ``[low, high]``.  The vertices
are every combination of the bounds, in ``itertools.product`` order over the
parameters as listed (the first parameter varies slowest, low before high).
The nominal point is kept alongside.

Actuator efficiency (``actuator_efficiency``) and one actuator's failure
(``efficiency_<actuator>``, ``[0, 1]``) are dimensions like any other.
"""
from __future__ import annotations

import itertools
from dataclasses import dataclass
from typing import Mapping

import numpy as np

from .errors import SuspensionSimError
from .parameters import check_range, check_value


@dataclass(frozen=True)
class Polytope:
    """A box of parameter values around a nominal point.

    Attributes
    ----------
    nominal : dict
        All parameter values at the nominal point.
    bounds : dict
        ``{name: (low, high)}`` for each uncertain parameter, in order.
    """

    nominal: Mapping[str, float]
    bounds: Mapping[str, tuple[float, float]]

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(self.bounds)

    def vertices(self) -> list[dict[str, float]]:
        """Every corner of the box, as full parameter dicts."""
        corners = itertools.product(*self.bounds.values())
        return [{**self.nominal, **dict(zip(self.names, c))} for c in corners]

    def samples(self, n: int, seed: int = 0) -> list[dict[str, float]]:
        """``n`` points drawn uniformly inside the box (seeded)."""
        rng = np.random.default_rng(seed)
        lows = np.array([b[0] for b in self.bounds.values()])
        highs = np.array([b[1] for b in self.bounds.values()])
        pts = lows + (highs - lows) * rng.random((n, len(lows)))
        return [{**self.nominal, **dict(zip(self.names, map(float, p)))} for p in pts]

    def to_json(self) -> dict:
        return {name: [lo, hi] for name, (lo, hi) in self.bounds.items()}


def polytope(model: str, nominal: Mapping[str, float],
             spec: Mapping[str, object] | None, key_prefix: str = "plant.uncertainty") -> Polytope:
    """Build the polytope of ``spec`` (``{name: half_range | [low, high]}``)."""
    bounds: dict[str, tuple[float, float]] = {}
    for name, value in (spec or {}).items():
        key = f"{key_prefix}.{name}"
        if name not in nominal:
            raise SuspensionSimError(f"unknown parameter {name!r} for model {model!r}", key=key)
        if isinstance(value, (list, tuple)):
            if len(value) != 2:
                raise SuspensionSimError(f"must be a half-range or [low, high], got {value!r}", key=key)
            low, high = (check_range(model, name, v, key_prefix) for v in value)
        else:
            half = check_value(model, name, value, key_prefix)
            low, high = nominal[name] * (1 - half), nominal[name] * (1 + half)
            try:
                check_range(model, name, low, key_prefix)
            except SuspensionSimError:
                raise SuspensionSimError(f"half-range {half:g} puts the low vertex at {low:g}; give [low, high] "
                                         "or a half-range below 1", key=key) from None
            check_range(model, name, high, key_prefix)
        if not low <= high:
            raise SuspensionSimError(f"low {low:g} is above high {high:g}", key=key)
        bounds[name] = (low, high)
    return Polytope(dict(nominal), bounds)
