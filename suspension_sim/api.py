"""The Python API: what the command line does, as functions.

Every function takes paths or names of shipped files (``"quarter_step_lqr_20"``)
and raises :class:`~suspension_sim.errors.SuspensionSimError` on bad input.

>>> from suspension_sim import api
>>> scenario = api.load_scenario("quarter_step_lqr_20")   # doctest: +SKIP
>>> result = api.run(scenario, log="q.mcap")               # doctest: +SKIP
>>> result.metrics[0].peak_body_acceleration               # doctest: +SKIP

Your own controller (see the README, "Your own controller")::

    import control
    K = control.ss(...)                       # inputs named as plant.signals() names them
    result = api.run("quarter_step_lqr_20", controller=api.lti(K, unit="N", sign=1))

Importing this module imports neither MuJoCo nor cvxpy: each function imports
what it needs.
"""
from __future__ import annotations

import dataclasses
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable, Sequence

import numpy as np

from .errors import SuspensionSimError

if TYPE_CHECKING:
    from .artifact import Artifact
    from .imported import CallableController, LTIController
    from .log import Log
    from .metrics import Metrics
    from .plants.base import Plant
    from .runner import Trajectories
    from .scenario import Run, Scenario


def _shipped(path: str | Path, kinds: tuple[str, ...]) -> Path:
    from .resources import shipped

    found = shipped(path, kinds)
    return Path(path) if found is None else found


def load_scenario(path: str | Path) -> "Scenario":
    """A scenario file, or the name of a shipped one (``"bench_sof_15s"``), parsed and checked."""
    from .scenario import load_scenario as load

    return load(_shipped(path, ("scenarios",)))


def plant(model: str, parameters: dict[str, float] | None = None, passive: bool = False) -> "Plant":
    """The linear plant of ``model`` (``"thesis-quarter"``, ...): ``plant(...).to_statespace(names)``
    exports it to python-control with the signal names the loop measures."""
    from .plants import build_plant

    return build_plant(model, parameters, passive)


def synthesize(spec: str | Path) -> "Artifact":
    """Synthesize and verify a design spec (a file or a shipped spec's name); the artifact is not saved
    (``artifact.save(path)`` does)."""
    from .design import run_design
    from .spec import load_spec

    return run_design(load_spec(_shipped(spec, ("controllers",))))


def lti(system, inputs: Sequence[str] | None = None, outputs: Sequence[str] | None = None, unit: str = "N",
        sign: int = 1, name: str = "lti") -> "LTIController":
    """A controller designed elsewhere: a python-control ``StateSpace``/``TransferFunction``, or a file
    (``.npz``, ``.mat``, ``.json`` from ``suspension-sim import``)."""
    from . import imported

    if isinstance(system, (str, Path)):
        return imported.load(system, name=None if name == "lti" else name)
    return imported.from_control(system, inputs, outputs, unit=unit, sign=sign, name=name)


def python_controller(factory: Callable[[], Callable[[float, np.ndarray], np.ndarray]], inputs: Sequence[str],
                      outputs: Sequence[str], unit: str = "N", sign: int = 1, name: str = "callable",
                      target: str | None = None) -> "CallableController":
    """``u = law(t, y)`` in Python: ``factory()`` gives each simulation its own ``law``.  It runs on the
    numpy engine (slower than a linear law).  ``target`` (``"module:attribute"`` naming ``factory``)
    lets ``replay`` rebuild it; without one, a log of the run cannot be replayed."""
    from .imported import CallableController

    return CallableController(factory, tuple(inputs), tuple(outputs), unit, sign, name, target)


def build(scenario: "str | Path | Scenario", controller: Any = None) -> "Run":
    """The scenario made concrete (models per simulation, road, controller), ready to :meth:`~Run.simulate`.

    ``controller`` replaces the scenario's: an :class:`~suspension_sim.imported.LTIController`, a
    python-control system (its signal labels name what it measures and commands), a
    :class:`~suspension_sim.imported.CallableController` or a synthesized
    :class:`~suspension_sim.artifact.Artifact`.
    """
    from .scenario import build_run

    s = scenario if not isinstance(scenario, (str, Path)) else load_scenario(scenario)
    if controller is not None:
        config, table = _config(controller)
        timing = {k: v for k, v in s.source.get("controller", {}).items() if k in ("start", "delay", "noise")}
        # the log then records this controller, not the file's: replay rebuilds it from the log
        s = dataclasses.replace(s, controller=config, file=None,
                                source={**s.source, "controller": {**table, **timing}})
    return build_run(s)


def _config(controller):
    from .artifact import Artifact
    from .controllers import ArtifactConfig
    from .imported import CallableConfig, CallableController, LTIConfig, LTIController

    if isinstance(controller, LTIController):
        return LTIConfig(None, controller), {"kind": "lti", "path": "controller.json"}
    if isinstance(controller, CallableController):
        table = {"kind": "callable", "target": controller.target or "", "inputs": list(controller.inputs),
                 "unit": controller.unit, "sign": controller.sign}
        return CallableConfig(controller.target, controller.inputs, controller.unit, controller.sign,
                              controller), table
    if isinstance(controller, Artifact):
        return ArtifactConfig(Path(controller.name), controller), {"kind": "artifact", "path": "controller.json"}
    if hasattr(controller, "input_labels") and hasattr(controller, "output_labels"):   # python-control
        raise SuspensionSimError("a python-control system needs its command's unit and sign: pass "
                                 "api.lti(system, unit=..., sign=...)")
    raise SuspensionSimError(f"not a controller: {type(controller).__name__}")


@dataclass(frozen=True)
class Result:
    """A finished run: the built :class:`Run`, its trajectories, one metrics row per simulation, and the log.

    ``closed_loop_radii``: for an imported LTI controller, the spectral radius of its sampled-data
    loop with the linear plant at each simulation's point (below 1: stable), checked before the run.
    """

    run: "Run"
    trajectories: "Trajectories"
    metrics: list["Metrics"]
    log: Path | None
    closed_loop_radii: list[float] | None = None


def run(scenario: "str | Path | Scenario", controller: Any = None, log: str | Path | None = None,
        engine: str = "auto", progress: Callable[[float], None] | None = None) -> Result:
    """Build and simulate ``scenario`` (every simulation of its sweep); write its MCAP log to ``log`` if given."""
    from . import metrics
    from .log import write_run
    from .model import probes

    from .imported import ImportedLaw, vertex_radii

    r = build(scenario, controller)
    radii = None
    if isinstance(r.controller, ImportedLaw):
        radii = vertex_radii(r.controller, r.models, r.scenario.loop.control_step, delay=r.scenario.loop.delay)
        if max(radii) >= 1:
            warnings.warn(f"the imported controller's linear closed loop is unstable (spectral radius "
                          f"{max(radii):.6f})", stacklevel=2)
    tr = r.simulate(progress=progress, engine=engine)
    table = metrics.compute(tr, [probes(m) for m in r.models])
    path = None
    if log is not None:
        path = write_run(log, r.scenario, r, tr, table)
    return Result(r, tr, table, path, radii)


def read_log(path: str | Path) -> "Log":
    """A run log read back: trajectories as numpy arrays (``log.trajectories.x``, ``.command``, ...),
    metadata, attachments, events."""
    from .log import read_log as read

    return read(path)


def log_frame(path: str | Path):
    """A run log as a pandas ``DataFrame`` in long form: one row per simulation and control sample,
    columns ``simulation``, ``t``, the plant states, ``command_<actuator>``, ``strut_force_<actuator>``,
    ``tyre_force_<corner>`` and ``road_<disturbance>``.  Needs pandas (``pip install suspension-sim[pandas]``)."""
    try:
        import pandas as pd
    except ImportError:
        raise SuspensionSimError("reading a log into pandas needs pandas: pip install 'suspension-sim[pandas]'") \
            from None
    log = read_log(path)
    tr = log.trajectories
    states, actuators, corners = _names(log)
    frames = []
    N = tr.command.shape[1]
    for i, label in enumerate(tr.labels):
        cols = {"simulation": label, "t": tr.t[:N]}
        cols.update({s: tr.x[i, :N, j] for j, s in enumerate(states)})
        cols.update({f"command_{a}": tr.command[i, :, j] for j, a in enumerate(actuators)})
        cols.update({f"strut_force_{a}": tr.strut_force[i, :, j] for j, a in enumerate(actuators)})
        cols.update({f"tyre_force_{c}": tr.tyre_force[i, :, j] for j, c in enumerate(corners)})
        cols.update({f"road_{k}": tr.road[:N, k] for k in range(tr.road.shape[1])})
        frames.append(pd.DataFrame(cols))
    return pd.concat(frames, ignore_index=True)


def _names(log: "Log") -> tuple[list[str], list[str], list[str]]:
    from .plants import get_model

    model = get_model(log.metadata["scenario"]["model"])
    tr = log.trajectories
    corners = [str(j) for j in range(tr.tyre_force.shape[2])]
    return list(model.states)[:tr.x.shape[2]], list(model.actuators)[:tr.command.shape[2]], corners


def run_campaign(path: str | Path, output: str | Path, workers: int | None = None, engine: str = "auto",
                 plots: bool = True):
    """Run a campaign file (or a shipped campaign's name) into ``output``; resumes a partial one there."""
    from .campaign import load_campaign, run_campaign as run_it

    out = Path(output)
    campaign = load_campaign(_shipped(path, ("campaigns",)), synth_dir=out / "controllers")
    return run_it(campaign, out, workers=workers, plots=plots, engine=engine)
