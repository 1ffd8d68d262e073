"""Linear plants, by registry name.

>>> from suspension_sim.plants import build_plant
>>> plant = build_plant("thesis-quarter")
>>> plant.A.shape
(4, 4)
"""
from __future__ import annotations

from typing import Mapping

from ..errors import SuspensionSimError
from ..parameters import resolve
from . import quanser_bench, thesis_full, thesis_half, thesis_quarter
from .base import Plant
from .family import PlantFamily

MODELS: dict[str, PlantFamily] = {m.MODEL.name: m.MODEL for m in
                                  (thesis_quarter, thesis_half, thesis_full, quanser_bench)}


def get_model(name: str) -> PlantFamily:
    try:
        return MODELS[name]
    except KeyError:
        raise SuspensionSimError(f"unknown model {name!r}; known: {', '.join(sorted(MODELS))}",
                                 key="plant.model") from None


def nominal_values(name: str, overrides: Mapping[str, float] | None = None) -> dict[str, float]:
    """Parameter values of model ``name``, nominal with ``overrides`` applied."""
    return resolve(name, overrides, get_model(name).actuators)


def build_plant(name: str, overrides: Mapping[str, float] | None = None, passive: bool = False) -> Plant:
    """The linear plant ``name`` at nominal values with ``overrides``."""
    model = get_model(name)
    return model.build(nominal_values(name, overrides), passive)


__all__ = ["Plant", "PlantFamily", "MODELS", "get_model", "nominal_values", "build_plant"]
