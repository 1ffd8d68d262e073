"""Controllers as the loop runs them: linear laws, static or with their own state.

Every controller here measures ``y = M x + W w + noise`` (``x`` the plant
state in the plant's own coordinates, ``w`` the road heights at the sample;
``W = -M E`` is the thesis's change of variables ``x_hat = x - E w``) and
commands the strut forces ``u`` (N, positive pushes the body up):

* static: ``u = D y``;
* dynamic, discretized at the control rate: ``xi+ = A xi + B y``,
  ``u = C xi + D y``.

The loop folds ``D M`` into MuJoCo's state map once, so a static control
step costs one matrix product.  No synthesis here: artifacts are read,
never solved (the loop never imports cvxpy; a ``spec`` controller imports
the design code only when it is built).

A scenario's ``[controller]`` table is one configuration dataclass per
kind (:data:`CONTROLLER_KINDS`), which builds the controller for a run's
first compiled model.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType
from typing import TYPE_CHECKING, ClassVar, Mapping, Protocol

import numpy as np

from .artifact import Artifact, load_artifact
from .errors import SuspensionSimError
from .imported import CallableConfig, LTIConfig
from .lti import zoh

if TYPE_CHECKING:
    from .config import Table
    from .model import CompiledModel


@dataclass(frozen=True)
class Law:
    """``y = M x + W w + noise``; ``u = D y``, or ``xi+ = A xi + B y``, ``u = C xi + D y``.

    ``python``: a :class:`~suspension_sim.imported.CallableController`, whose ``law(t, y)`` gives
    ``u`` instead (``D`` then only carries the shape ``(nu, ny)``).
    ``acc``: ``(ny, n_states)`` or None; ``y += acc dx/dt`` with ``dx/dt`` from MuJoCo's ``qacc`` at the
    sample (measured accelerations; such a law runs on the numpy engine).
    ``preview``: the rows of ``y`` that are the road ahead
    (:class:`~suspension_sim.plants.outputs.Preview`), sampled from the road by the scenario.
    """

    M: np.ndarray
    W: np.ndarray | None
    D: np.ndarray
    A: np.ndarray | None = None
    B: np.ndarray | None = None
    C: np.ndarray | None = None
    python: object | None = None
    acc: np.ndarray | None = None
    preview: tuple = ()

    @property
    def dynamic(self) -> bool:
        return self.A is not None and self.A.size > 0

    @property
    def n_measured(self) -> int:
        return self.M.shape[0]


class Controller(Protocol):
    name: str

    def law(self, n_states: int, control_step: float) -> Law: ...


@dataclass(frozen=True)
class Passive:
    """No active force: the passive (or spring-less) suspension."""

    n_actuators: int
    name: str = "passive"

    def law(self, n_states: int, control_step: float) -> Law:
        return Law(np.zeros((0, n_states)), None, np.zeros((self.n_actuators, 0)))


@dataclass(frozen=True)
class StateFeedback:
    """``u = K (x - E w)``: ``E`` is the thesis's change of variables (§5.1-5.2), or None."""

    K: np.ndarray
    E: np.ndarray | None
    name: str = "state-feedback"

    def law(self, n_states: int, control_step: float) -> Law:
        return Law(np.eye(n_states), None if self.E is None else -self.E, self.K)


@dataclass(frozen=True)
class OutputFeedback:
    """``u = K y``, ``y = x[measured]`` (paper, static output feedback)."""

    K: np.ndarray
    measured: tuple[int, ...]
    name: str = "output-feedback"

    def law(self, n_states: int, control_step: float) -> Law:
        return Law(np.eye(n_states)[list(self.measured)], None, self.K)


@dataclass(frozen=True)
class Skyhook:
    """``u_i = -c v_i``, ``v_i`` the body's vertical velocity above corner ``i``.

    ``V`` maps the plant state to those velocities (``(nu, n)``).
    """

    damping: float
    V: np.ndarray
    name: str = "skyhook"

    def law(self, n_states: int, control_step: float) -> Law:
        return Law(self.V, None, -self.damping * np.eye(len(self.V)))


@dataclass(frozen=True)
class DynamicFeedback:
    """A continuous-time controller ``xi' = Ac xi + Bc y``, ``u = Cc xi + Dc y``.

    ``y = M x + W w``: measured plant states and road heights.  Discretized
    at the control rate by a zero-order hold on ``y`` (exact for the sampled
    input the loop gives it).
    """

    Ac: np.ndarray
    Bc: np.ndarray
    Cc: np.ndarray
    Dc: np.ndarray
    M: np.ndarray
    W: np.ndarray | None
    name: str = "dynamic-feedback"

    def law(self, n_states: int, control_step: float) -> Law:
        Ad, Bd = zoh(self.Ac, self.Bc, control_step)
        return Law(self.M, self.W, self.Dc, Ad, Bd, self.Cc)


def from_artifact(artifact: Artifact, model: str, states: tuple[str, ...],
                  actuators: tuple[str, ...], file: str | None = None,
                  disturbances: tuple[str, ...] | None = None) -> Controller:
    """The loop controller of a synthesized artifact, checked against the model it drives
    (``disturbances``, if given: the model's road inputs, which the change of variables must match)."""
    if artifact.plant != model:
        raise SuspensionSimError(f"artifact is for plant {artifact.plant!r}, the scenario's model is {model!r}",
                                 file=file, key="plant")
    if tuple(artifact.states) != tuple(states) or tuple(artifact.actuators) != tuple(actuators):
        raise SuspensionSimError("artifact's states/actuators do not match the model's", file=file, key="states")
    if isinstance(artifact.details, dict) and "realization" in artifact.details:
        return _dynamic(artifact, states, actuators, file)
    K = artifact.gain
    if artifact.output_feedback:
        idx = tuple(states.index(s) for s in artifact.measured)
        if K.shape != (len(actuators), len(idx)):
            raise SuspensionSimError(f"K has shape {K.shape}, expected {(len(actuators), len(idx))}", file=file, key="K")
        return OutputFeedback(K, idx, name=artifact.name)
    if K.shape != (len(actuators), len(states)):
        raise SuspensionSimError(f"K has shape {K.shape}, expected {(len(actuators), len(states))}", file=file, key="K")
    E = None if artifact.change_of_variables is None else np.array(artifact.change_of_variables, float)
    if E is not None and disturbances is not None and E.shape != (len(states), len(disturbances)):
        raise SuspensionSimError(f"has shape {E.shape}, expected {(len(states), len(disturbances))} (states x road "
                                 f"inputs {', '.join(disturbances)})", file=file, key="change_of_variables")
    return StateFeedback(K, E, name=artifact.name)


def _dynamic(artifact: Artifact, states: tuple[str, ...], actuators: tuple[str, ...],
             file: str | None) -> DynamicFeedback:
    """``details["realization"]``: ``(A, B, C, D)`` from inputs (plant state names, or ``"r"``,
    the road height) to the actuators; ``M`` selects the states, ``W`` maps ``r = w``."""
    real = artifact.details["realization"]
    try:
        Ac, Bc, Cc, Dc = (np.array(real[k], float).reshape(np.shape(real[k])) for k in "ABCD")
        inputs, outputs = list(real["inputs"]), list(real["outputs"])
    except (KeyError, TypeError, ValueError) as exc:
        raise SuspensionSimError(f"malformed realization ({exc})", file=file, key="details.realization") from None
    n, m = len(Ac), len(inputs)
    if Ac.size and Ac.shape != (n, n) or Bc.shape != (n, m) or Cc.shape != (len(actuators), n) \
            or Dc.shape != (len(actuators), m) or tuple(outputs) != tuple(actuators):
        raise SuspensionSimError("realization shapes do not match its inputs/outputs and the model's actuators",
                                 file=file, key="details.realization")
    M, W = np.zeros((m, len(states))), np.zeros((m, 1))
    for i, name in enumerate(inputs):
        if name == "r":
            W[i, 0] = 1.0
        elif name in states:
            M[i, states.index(name)] = 1.0
        else:
            raise SuspensionSimError(f"realization input {name!r} is neither a state nor \"r\"",
                                     file=file, key="details.realization.inputs")
    return DynamicFeedback(Ac, Bc, Cc, Dc, M, W if W.any() else None, name=artifact.name)


# ---------------------------------------------------------------- configurations: a scenario's [controller]
#
# One frozen dataclass per ``kind``.  Each parses its own keys (``parse``) and builds the loop controller
# for the first compiled model of a run (``build``, which returns the artifact too where there is one).
# A new kind (e.g. "lti": a state-space controller given inline, or "callable": a user's Python law) is one
# more class with ``kind``, ``parse`` and ``build``, added to CONTROLLER_KINDS.

class ControllerConfig(Protocol):
    kind: ClassVar[str]

    def build(self, first: "CompiledModel") -> tuple[Controller, Artifact | None]: ...


@dataclass(frozen=True)
class PassiveConfig:
    """``kind = "passive"``: no command."""

    kind: ClassVar[str] = "passive"

    @classmethod
    def parse(cls, t: "Table", base_dir: Path) -> "PassiveConfig":
        return cls()

    def build(self, first: "CompiledModel") -> tuple[Controller, Artifact | None]:
        return Passive(len(first.actuators)), None


@dataclass(frozen=True)
class ArtifactConfig:
    """``kind = "artifact"``: a synthesized artifact (JSON) at ``path``.

    ``artifact``: the artifact itself, already read (a campaign ships it with each job, so a Dask worker
    needs no shared file system); None reads ``path`` when the run is built.
    """

    path: Path
    artifact: Artifact | None = None
    kind: ClassVar[str] = "artifact"

    @classmethod
    def parse(cls, t: "Table", base_dir: Path) -> "ArtifactConfig":
        return cls((base_dir / t.get("path", str)).resolve())

    def build(self, first: "CompiledModel") -> tuple[Controller, Artifact | None]:
        artifact = self.artifact if self.artifact is not None else load_artifact(_existing(self.path))
        return from_artifact(artifact, first.name, first.states, first.actuators, file=str(self.path),
                             disturbances=first.disturbances), artifact


@dataclass(frozen=True)
class SpecConfig:
    """``kind = "spec"``: a design spec (TOML) at ``path``, synthesized when the run is built."""

    path: Path
    kind: ClassVar[str] = "spec"

    @classmethod
    def parse(cls, t: "Table", base_dir: Path) -> "SpecConfig":
        return cls((base_dir / t.get("path", str)).resolve())

    def build(self, first: "CompiledModel") -> tuple[Controller, Artifact | None]:
        from .design import run_design   # synthesis only here: the loop never imports cvxpy
        from .spec import load_spec
        artifact = run_design(load_spec(_existing(self.path)))
        return from_artifact(artifact, first.name, first.states, first.actuators, file=str(self.path),
                             disturbances=first.disturbances), artifact


@dataclass(frozen=True)
class SkyhookConfig:
    """``kind = "skyhook"``: ``u_i = -damping v_i`` (:class:`Skyhook`)."""

    damping: float
    kind: ClassVar[str] = "skyhook"

    @classmethod
    def parse(cls, t: "Table", base_dir: Path) -> "SkyhookConfig":
        return cls(t.positive("damping"))

    def build(self, first: "CompiledModel") -> tuple[Controller, Artifact | None]:
        return Skyhook(self.damping, skyhook_map(first)), None


CONTROLLER_KINDS: Mapping[str, type] = MappingProxyType(
    {c.kind: c for c in (PassiveConfig, ArtifactConfig, SpecConfig, SkyhookConfig, LTIConfig, CallableConfig)})


def skyhook_map(first: "CompiledModel") -> np.ndarray:
    """``V`` with ``v = V x``: the body's vertical velocity above each corner, from the plant state."""
    from .model import probes
    m = first.model
    G = np.zeros((len(first.actuators), 2 * m.nv + m.na))
    G[:, m.nv:2 * m.nv] = probes(first).body_velocity
    return G @ np.linalg.pinv(first.T)


def _existing(path: Path) -> Path:
    if not path.is_file():
        raise SuspensionSimError("file not found", file=str(path), key="controller.path")
    return path
