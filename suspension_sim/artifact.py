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

from .config import check_array, read_text
from .errors import SuspensionSimError
from .files import write_text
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
    def seed_sign(self) -> str | None:
        """Where the seed writes the gain with the other sign: one line giving it in the seed's sign, else
        None.  Every command shows ``K`` as ours (``u = K x``, or ``u = K y``) and this once beside it."""
        theirs = self.details.get("K_paper_convention") if isinstance(self.details, dict) else None
        if theirs is None:
            return None
        rows = "; ".join(", ".join(f"{v:.6g}" for v in row) for row in np.atleast_2d(np.asarray(theirs, float)))
        return f"the paper writes u = -K y, so in its sign K = [{rows}]"

    @property
    def output_feedback(self) -> bool:
        return self.measured is not None

    def to_json(self) -> dict:
        body = {"format": FORMAT, "format_version": FORMAT_VERSION}
        body.update({f.name: getattr(self, f.name) for f in fields(self)})
        body = {k: (v.to_json() if isinstance(v, Verification) else deepcopy(v)) for k, v in body.items()}
        return _finite(body)

    def save(self, path: str | Path) -> None:
        write_text(path, json.dumps(self.to_json(), indent=1) + "\n")   # complete, or the previous file


def load_artifact(path: str | Path) -> Artifact:
    path = Path(path)
    try:
        data = json.loads(read_text(path, "a JSON artifact"))
    except (json.JSONDecodeError, RecursionError) as exc:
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
    _check(body, file)
    for key in ("states", "actuators", "measured"):
        if body.get(key) is not None:
            body[key] = tuple(body[key])
    try:
        body["verification"] = Verification.from_json(body["verification"])
    except (KeyError, TypeError, ValueError, AttributeError) as exc:
        raise SuspensionSimError(f"malformed verification record ({exc})"[:200],
                                 file=file, key="verification") from None
    return Artifact(**body)


#: A gain entry past this (N per m, N per m/s) is a corrupt file, not a design: the stiffest shipped
#: gain is below 1e7.
MAX_GAIN = 1e12


def _check(body: dict, file: str | None) -> None:
    """Shapes, finiteness and signal names, so a corrupt artifact fails here, in one line, not in the loop."""
    def names(key, known=None, optional=False):
        v = body.get(key)
        if v is None and optional:
            return None
        if not isinstance(v, list) or not v or not all(isinstance(n, str) for n in v):
            raise SuspensionSimError(f"must be a list of names, got {v!r:.60}", file=file, key=key)
        bad = [n for n in v if known is not None and n not in known]
        if bad:
            raise SuspensionSimError(f"unknown state {bad[0]!r}; the artifact's states: {', '.join(known)}",
                                     file=file, key=key)
        return v
    for key in ("name", "method", "plant", "norm"):
        if not isinstance(body.get(key), str):
            raise SuspensionSimError(f"must be a string, got {body.get(key)!r:.60}", file=file, key=key)
    states, actuators = names("states"), names("actuators")
    measured = names("measured", states, optional=True)
    dynamic = isinstance(body.get("details"), dict) and "realization" in body["details"]
    shape = (None, None) if dynamic else (len(actuators), len(measured or states))
    check_array(body["K"], file=file, key="K", shape=shape, at_least=-MAX_GAIN, at_most=MAX_GAIN)
    if body.get("change_of_variables") is not None:
        check_array(body["change_of_variables"], file=file, key="change_of_variables", shape=(len(states), None))
    if dynamic:
        real = body["details"]["realization"]
        if not isinstance(real, dict):
            raise SuspensionSimError("must be a table", file=file, key="details.realization")
        for k in "ABCD":
            check_array(real.get(k), file=file, key=f"details.realization.{k}", at_least=-MAX_GAIN, at_most=MAX_GAIN)
    bound = body.get("bound")
    if isinstance(bound, str) and bound in ("inf", "nan"):   # as to_json writes a non-finite bound
        bound = float(bound)
    if isinstance(bound, bool) or not isinstance(bound, (int, float)):
        raise SuspensionSimError(f"expected a number, got {bound!r:.60}", file=file, key="bound")
    body["bound"] = float(bound)
    if not isinstance(body.get("verification"), dict):
        raise SuspensionSimError("must be a table", file=file, key="verification")
    if body["verification"].get("passed") and not math.isfinite(body["bound"]):
        raise SuspensionSimError(f"a verified design has a finite bound, got {bound!r}", file=file, key="bound")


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
