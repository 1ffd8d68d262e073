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
    """A scenario file, or the name of a shipped one, parsed and checked (nothing is compiled).

    Parameters
    ----------
    path : str or Path
        A scenario TOML file, or the name of a shipped scenario (``"bench_sof_15s"``,
        ``"quarter_step_lqr_20"``; see ``scenarios/``).

    Returns
    -------
    Scenario
        Every key checked (:mod:`suspension_sim.scenario` documents them).

    Raises
    ------
    SuspensionSimError
        A missing file, an unknown key or a bad value, naming the file and key.

    Examples
    --------
    >>> s = api.load_scenario("quarter_step_lqr_20")
    >>> s.model, s.loop.duration
    ('thesis-quarter', 2.0)
    """
    from .scenario import load_scenario as load

    return load(_shipped(path, ("scenarios",)))


def plant(model: str, parameters: dict[str, float] | None = None, passive: bool = False) -> "Plant":
    """The linear plant of ``model`` at nominal values with ``parameters`` applied.

    Parameters
    ----------
    model : str
        ``"thesis-quarter"``, ``"thesis-half"``, ``"thesis-full"`` or ``"quanser-bench"``.
    parameters : dict of str to float, optional
        Overrides of the nominal values (``suspension_sim.parameters`` lists them).
    passive : bool
        Thesis models: with the passive springs and dampers.

    Returns
    -------
    Plant
        ``dx/dt = A x + B1 w + B2 u``; ``.signals()`` lists what the loop can measure and
        ``.to_statespace(names)`` exports it to python-control with those names.

    Raises
    ------
    SuspensionSimError
        An unknown model or parameter, or a bad value.

    Examples
    --------
    >>> p = api.plant("thesis-quarter", {"M_c": 300.0})
    >>> p.A.shape, p.states
    ((4, 4), ('y_s', 'y_c', 'dy_s', 'dy_c'))
    """
    from .plants import build_plant

    return build_plant(model, parameters, passive)


def synthesize(spec: str | Path) -> "Artifact":
    """Synthesize and verify a design spec; the artifact is not saved (``artifact.save(path)`` does).

    Parameters
    ----------
    spec : str or Path
        A spec TOML file, or the name of a shipped one (``"thesis_quarter_lqr"``; see ``controllers/``).

    Returns
    -------
    Artifact
        The gain, the bound and the independent verification (eigenvalues, true norms, residuals).

    Raises
    ------
    SuspensionSimError
        A bad spec, or a design the solver cannot make.

    Examples
    --------
    >>> art = api.synthesize("thesis_quarter_lqr")          # doctest: +SKIP
    >>> art.gain.shape                                       # doctest: +SKIP
    (1, 4)
    """
    from .design import run_design
    from .spec import load_spec

    return run_design(load_spec(_shipped(spec, ("controllers",))))


def lti(system, inputs: Sequence[str] | None = None, outputs: Sequence[str] | None = None, unit: str = "N",
        sign: int = 1, name: str = "lti") -> "LTIController":
    """A controller designed elsewhere, as the loop runs it.

    Parameters
    ----------
    system : control.StateSpace, control.TransferFunction, str or Path
        A python-control system (continuous, or discrete with a numeric ``dt``), or a file:
        ``.npz``/``.mat`` with ``A, B, C, D`` (and ``dt``, ``inputs``, ``outputs``, ``unit``, ``sign``),
        or the ``.json`` that ``suspension-sim import`` writes.
    inputs, outputs : sequence of str, optional
        The measured signal names (``api.plant(model).signals()``, ``road_ahead_<d>``) and the
        model's actuators; default the system's own signal labels.  Ignored for a file.
    unit : {"N", "kN"}
        The command's unit.
    sign : {1, -1}
        1 if a positive command pushes the body up and the wheel down, -1 if it pulls.
    name : str

    Returns
    -------
    LTIController
        Checked: shapes, finite entries, unit, sign, distinct inputs.

    Raises
    ------
    SuspensionSimError
        A wrong shape, a non-finite entry, a missing or unknown unit or sign, an unreadable file.

    Examples
    --------
    >>> import control, numpy as np
    >>> K = control.ss([], [], [], [[-2066.2, -77.6]], inputs=["x1", "x2"], outputs=["F_c"])
    >>> c = api.lti(K, unit="N", sign=1)
    >>> c.inputs, c.n_states
    (('x1', 'x2'), 0)
    """
    from . import imported

    if isinstance(system, (str, Path)):
        return imported.load(system, name=None if name == "lti" else name)
    return imported.from_control(system, inputs, outputs, unit=unit, sign=sign, name=name)


def python_controller(factory: Callable[[], Callable[[float, np.ndarray], np.ndarray]], inputs: Sequence[str],
                      outputs: Sequence[str], unit: str = "N", sign: int = 1, name: str = "callable",
                      target: str | None = None) -> "CallableController":
    """A controller written in Python, ``u = law(t, y)``.

    It runs on the numpy engine, one call per simulation and control sample: slower than a linear law.

    Parameters
    ----------
    factory : callable
        ``factory()`` returns a new ``law(t, y) -> u`` for each simulation (a law may keep state).
    inputs : sequence of str
        The measured signal names, the order of ``y``.
    outputs : sequence of str
        The model's actuators, the order of ``u``.
    unit : {"N", "kN"}
    sign : {1, -1}
        1 if a positive command pushes the body up and the wheel down.
    name : str
    target : str, optional
        ``"module:attribute"`` naming ``factory``: ``replay`` imports it again (and refuses a changed
        module); without one, a log of the run cannot be replayed.

    Returns
    -------
    CallableController

    Raises
    ------
    SuspensionSimError
        A factory that is not callable, an unknown unit or sign, no inputs or outputs.

    Examples
    --------
    >>> import numpy as np
    >>> c = api.python_controller(lambda: (lambda t, y: np.array([-2066.2 * y[0]])), ["x1"], ["F_c"])
    >>> c.scale
    1.0
    """
    from .imported import CallableController

    return CallableController(factory, tuple(inputs), tuple(outputs), unit, sign, name, target)


def build(scenario: "str | Path | Scenario", controller: Any = None) -> "Run":
    """The scenario made concrete (models per simulation, road, controller), ready to :meth:`~Run.simulate`.

    Parameters
    ----------
    scenario : str, Path or Scenario
        A scenario file, a shipped scenario's name, or a parsed :class:`Scenario`.
    controller : optional
        Replaces the scenario's: an :class:`~suspension_sim.imported.LTIController`, a
        :class:`~suspension_sim.imported.CallableController` or a synthesized
        :class:`~suspension_sim.artifact.Artifact`.

    Returns
    -------
    Run
        One compiled model per simulation (nominal and the polytope's vertices) at the physics step
        ``Run.step`` chose, the road's heights, the controller.

    Raises
    ------
    SuspensionSimError
        A bad scenario or controller (a python-control system without its unit and sign, a
        controller for another model, a signal the model cannot measure).

    Examples
    --------
    >>> r = api.build("quarter_step_lqr_20")                 # doctest: +SKIP
    >>> len(r.models), r.step.step                           # doctest: +SKIP
    (9, 0.001)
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
    """Build and simulate ``scenario`` (every simulation of its sweep); write its MCAP log to ``log`` if given.

    An imported LTI controller's linear closed loop is checked at every simulation's point first; an
    unstable one is a warning.

    Parameters
    ----------
    scenario : str, Path or Scenario
        As for :func:`build`.
    controller : optional
        As for :func:`build`.
    log : str or Path, optional
        Write the run's MCAP log here.
    engine : {"auto", "compiled", "batch"}
        Who steps the simulations (:func:`~suspension_sim.runner.run_batch`).
    progress : callable, optional
        ``progress(fraction)``, about every 5% of the run.

    Returns
    -------
    Result
        The run, its trajectories, one metrics row per simulation, the log's path, and the imported
        controller's spectral radii.

    Raises
    ------
    SuspensionSimError
        As :func:`build`; ``engine="compiled"`` for a law the C loop cannot run.

    Examples
    --------
    >>> res = api.run("quarter_step_lqr_20", log="q.mcap")   # doctest: +SKIP
    >>> res.metrics[0].peak_body_acceleration                # doctest: +SKIP
    """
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
    """A run log read back into numpy arrays.

    Parameters
    ----------
    path : str or Path
        An MCAP run log (format 1 or 2).

    Returns
    -------
    Log
        ``log.trajectories`` (``.x``, ``.qpos``, ``.command``, ``.strut_force``, ... as
        ``(simulation, sample, column)`` arrays), ``.metadata``, ``.attachments``, ``.events``.

    Raises
    ------
    SuspensionSimError
        A file that is not a readable run log.

    Examples
    --------
    >>> log = api.read_log("q.mcap")                         # doctest: +SKIP
    >>> log.trajectories.x.shape                             # doctest: +SKIP
    (9, 2001, 4)
    """
    from .log import read_log as read

    return read(path)


def log_frame(path: str | Path):
    """A run log as a pandas ``DataFrame`` in long form.

    Parameters
    ----------
    path : str or Path
        An MCAP run log.

    Returns
    -------
    pandas.DataFrame
        One row per simulation and control sample; columns ``simulation``, ``t``, the plant states,
        ``command_<actuator>``, ``strut_force_<actuator>``, ``tyre_force_<corner>`` and
        ``road_<disturbance>``.

    Raises
    ------
    SuspensionSimError
        Without pandas (``pip install 'suspension-sim[pandas]'``), or for an unreadable log.

    Examples
    --------
    >>> df = api.log_frame("q.mcap")                         # doctest: +SKIP
    >>> df.groupby("simulation")["y_c"].max()                # doctest: +SKIP
    """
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
    """Run a campaign into ``output``; resumes a partial one there.

    Parameters
    ----------
    path : str or Path
        A campaign TOML file, or the name of a shipped one (``"quarter_beyond_polytope"``).
    output : str or Path
        The directory of its results (``results.csv``, summaries, plots, worst-run logs).
    workers : int, optional
        Local worker processes; default one per CPU.
    engine : {"auto", "compiled", "batch"}
    plots : bool
        Draw the plots.

    Returns
    -------
    Outcome
        The directory, every results row, how many simulations ran now and were found finished, the
        per-controller summaries, the seconds it took and the worst-run logs.

    Raises
    ------
    SuspensionSimError
        A bad campaign file, or results in ``output`` from another campaign.

    Examples
    --------
    >>> api.run_campaign("quarter_beyond_polytope", "out/qbp", workers=2)   # doctest: +SKIP
    """
    from .campaign import load_campaign, run_campaign as run_it

    out = Path(output)
    campaign = load_campaign(_shipped(path, ("campaigns",)), synth_dir=out / "controllers")
    return run_it(campaign, out, workers=workers, plots=plots, engine=engine)
