"""The controller artifact: a verified gain and its certificate, as JSON.

Convention: ``u = K x`` for the plant's own ``B2`` (``u = K y`` for static
output feedback, ``y`` the ``measured`` states).  The thesis prints ``-K``; the
paper writes ``u = -K y``.  Where ``change_of_variables`` is set, the gain acts
on ``x_hat = x - E w`` (thesis §5.1-5.2), ``w`` the road heights.
"""
from __future__ import annotations

import json
import math
from copy import deepcopy
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np

from .errors import SuspensionSimError
from .verification import Verification

FORMAT = "suspension_sim.artifact"
FORMAT_VERSION = 1


@dataclass(frozen=True)
class Artifact:
    name: str
    method: str
    plant: str
    passive: bool
    parameters: dict
    uncertainty: dict
    disturbance: str
    weights: dict
    states: tuple
    actuators: tuple
    measured: tuple | None
    change_of_variables: list | None
    K: list
    bound: float
    norm: str
    guaranteed_over_polytope: bool
    extra_bounds: dict
    vertices: list
    vertex_norms: list
    nominal_norm: float | None
    stable: bool
    solver: dict
    verification: Verification
    details: dict = field(default_factory=dict)
    spec: dict = field(default_factory=dict)
    version: str = ""

    @property
    def gain(self) -> np.ndarray:
        return np.array(self.K, dtype=float)

    @property
    def output_feedback(self) -> bool:
        return self.measured is not None

    def to_json(self) -> dict:
        body = {"format": FORMAT, "format_version": FORMAT_VERSION}
        body.update({f.name: getattr(self, f.name) for f in fields(self)})
        body = {k: (v.to_json() if isinstance(v, Verification) else deepcopy(v)) for k, v in body.items()}
        return _finite(body)

    def save(self, path: str | Path) -> None:
        path = Path(path)
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(json.dumps(self.to_json(), indent=1) + "\n")
        except OSError as exc:
            raise SuspensionSimError(f"cannot write artifact ({exc.strerror})", file=str(path)) from None


def load_artifact(path: str | Path) -> Artifact:
    path = Path(path)
    try:
        data = json.loads(path.read_text())
    except FileNotFoundError:
        raise SuspensionSimError("file not found", file=str(path)) from None
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise SuspensionSimError(f"not a JSON artifact ({exc})", file=str(path)) from None
    return from_json(data, str(path))


def from_json(data: Any, file: str | None = None) -> Artifact:
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise SuspensionSimError("not a suspension_sim controller artifact", file=file, key="format")
    if data.get("format_version") != FORMAT_VERSION:
        raise SuspensionSimError(f"artifact format version {data.get('format_version')!r}, this build reads {FORMAT_VERSION}",
                                 file=file, key="format_version")
    names = {f.name for f in fields(Artifact)}
    missing = [n for n in names if n not in data and n not in ("details", "spec", "version")]
    if missing:
        raise SuspensionSimError("missing field", file=file, key=missing[0])
    body = {k: v for k, v in data.items() if k in names}
    for key in ("states", "actuators", "measured"):
        if body.get(key) is not None:
            body[key] = tuple(body[key])
    body["verification"] = Verification.from_json(body["verification"])
    return Artifact(**body)


def _finite(obj):
    """JSON has no inf/nan: write them as strings."""
    if isinstance(obj, float) and not math.isfinite(obj):
        return str(obj)
    if isinstance(obj, dict):
        return {k: _finite(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_finite(v) for v in obj]
    if isinstance(obj, (np.floating, np.integer, np.bool_)):
        return obj.item()
    return obj
