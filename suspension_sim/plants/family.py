"""A plant family: what each plant module declares (signal names, weights, builders)."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Mapping

import numpy as np

from .base import Plant


@dataclass(frozen=True)
class PlantFamily:
    """A family of linear plants over a parameter table.

    Attributes
    ----------
    name : str
        Registry name (also the parameter-set name).
    states, disturbances, actuators : tuple of str
    weights : Mapping[str, float]
        Performance weights and their defaults (the thesis's symbols).
    step : tuple of float
        Default step amplitudes per road input for ``disturbance = "step"``.
    build : callable
        ``build(values, passive) -> Plant``.
    performance : callable
        ``performance(values, weights) -> (C, D, output_names)``, the
        controlled output ``z = C x + D u`` whose energy is the thesis's cost.
    """

    name: str
    states: tuple[str, ...]
    disturbances: tuple[str, ...]
    actuators: tuple[str, ...]
    weights: Mapping[str, float]
    step: tuple[float, ...]
    build: Callable[[Mapping[str, float], bool], Plant]
    performance: Callable[[Mapping[str, float], Mapping[str, float]], tuple[np.ndarray, np.ndarray, tuple[str, ...]]]


def weighted_output(rows: list[tuple[str, float, np.ndarray]], n_inputs: int, rho: float):
    """Stack ``sqrt(weight) * row . x`` outputs and ``sqrt(rho) * u``.

    This is the factor ``[C; 0], [0; D]`` of the thesis's ``C'C`` and
    ``D'D = rho I`` (C'D = 0), built from the cost's terms rather than by
    factoring the printed ``C'C`` (5.6), (5.17), (5.24).
    """
    n = rows[0][2].size
    names = [name for name, w, _ in rows if w > 0]
    C = [np.sqrt(w) * r for _, w, r in rows if w > 0]
    C = np.array(C).reshape(len(C), n)
    C = np.vstack([C, np.zeros((n_inputs, n))])
    D = np.vstack([np.zeros((len(names), n_inputs)), np.sqrt(rho) * np.eye(n_inputs)])
    names += [f"u_{i}" for i in range(n_inputs)]
    return C, D, tuple(names)
