"""Scenario files (``scenarios/*.toml``): validated, built into a run, run as one batch.

:func:`parse_scenario` checks every key into a :class:`Scenario` of typed
parts (the controller's configuration, the road, the polytope, the loop's
settings) and compiles nothing; :func:`build_run` is the one way from a
scenario to a ready :class:`Run` (a model per simulation, the road's
heights, the controller), which ``run``, campaigns, ``replay``, ``report``
and ``linearity`` all use; :meth:`Run.simulate` runs it.

Example (every key; paths are relative to the scenario file)::

    description = "free text"
    [model]
    name = "thesis-quarter"           # plant registry name
    variant = "active"                # or "passive" (thesis passive springs)
    [model.parameters]                # overrides of nominal values
    M_c = 300.0
    [model.uncertainty]               # swept: nominal plus every vertex
    M_s = 0.2
    [physics]                         # model.PhysicsOptions
    timestep = 2e-4
    integrator = "RK4"
    unilateral_tyre = true
    travel_limits = true
    travel_limit = 0.08
    tyre = "point"                    # or "contact", "ring" (suspension_sim.tyres)
    road_grid = 0.02                  # m, ring: the heightfield's spacing
    speed = 10.0                      # m/s, ring: the car's speed where the road has none
    [actuator]
    force_limit = 3000.0              # N, MuJoCo forcerange
    rate_limit = 1e5                  # N/s, on the command
    lag = 0.005                       # s, first-order (MuJoCo filterexact)
    [[fault]]
    actuator = "u"
    time = 10.0
    efficiency = 0.5                  # 0: failed
    static = false                    # true: the static force is lost too
    [road]                            # see suspension_sim.road
    kind = "step"
    amplitude = 0.02
    [controller]
    kind = "artifact"                 # "passive", "artifact", "spec" or "skyhook"
    path = "../controllers/thesis_quarter_h2gc_20.json"
    start = 0.0                       # s, open loop before
    delay = false                     # one control sample late
    noise = 0.0                       # std of each measured signal
    [timing]
    control_step = 1e-3
    duration = 2.0
    seed = 0
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from .actuator import ActuatorSettings, Fault
from .artifact import Artifact
from .config import Table, load_toml
from .controllers import CONTROLLER_KINDS, Controller, ControllerConfig
from .errors import SuspensionSimError
from .model import TYRES, CompiledModel, PhysicsOptions, compile_model, corner_positions
from .parameters import resolve
from .plants import get_model, nominal_values
from .road import Road, WheelGeometry, parse_road
from .runner import LoopSettings, Trajectories, run_batch, substeps
from .tyres import run_physics
from .uncertainty import Polytope, polytope

CONTROLLERS = tuple(CONTROLLER_KINDS)


@dataclass(frozen=True)
class Scenario:
    """A parsed scenario: every value checked, nothing compiled (see :func:`build_run`).

    Attributes
    ----------
    parameters : Mapping[str, float]
        The ``[model.parameters]`` overrides; ``nominal`` all the values they give.
    uncertainty : Polytope
        The ``[model.uncertainty]`` box about ``nominal`` (no names: only the nominal point).
    road : Road
        The road, on the nominal model's wheels.
    controller : ControllerConfig
        One of :data:`~suspension_sim.controllers.CONTROLLER_KINDS`; its timing (start, delay,
        noise) is in ``loop``.
    source : Mapping
        The data it was parsed from (logged when there is no file).
    """

    name: str
    file: str | None
    description: str
    model: str
    passive: bool
    parameters: Mapping[str, float]
    uncertainty: Polytope
    physics: PhysicsOptions
    actuator: ActuatorSettings
    road: Road
    controller: ControllerConfig
    loop: LoopSettings
    source: Mapping[str, Any] = field(default_factory=dict)

    @property
    def base_dir(self) -> Path:
        return base_dir(self.file)

    @property
    def nominal(self) -> dict[str, float]:
        return dict(self.uncertainty.nominal)


def base_dir(file: str | None) -> Path:
    """The directory a scenario's relative paths start from: its file's, else the working directory."""
    return Path(file).resolve().parent if file else Path.cwd()


def load_scenario(path: str | Path) -> Scenario:
    return parse_scenario(load_toml(path), name=Path(path).stem, file=str(path))


def parse_scenario(data: Mapping[str, Any], name: str = "scenario", file: str | None = None) -> Scenario:
    """Validate scenario data (a TOML table) into a :class:`Scenario`; compiles nothing."""
    top = Table(data, "", file)
    description = top.get("description", str, "")
    model_tab = top.table("model")
    model = model_tab.get("name", str)
    try:
        plant = get_model(model)
    except SuspensionSimError as exc:
        raise SuspensionSimError(exc.message, file=file, key="model.name") from None
    passive = model_tab.get("variant", str, "active", choices=("active", "passive")) == "passive"
    params = model_tab.table("parameters")
    overrides = {k: params.raw(k) for k in list(params.data)}
    params.done()
    _reraise(file, lambda: resolve(model, overrides, plant.actuators, key_prefix="model.parameters"),
             "model.parameters")
    nominal = nominal_values(model, overrides)
    unc = model_tab.table("uncertainty")
    box = _reraise(file, lambda: polytope(model, nominal, {k: unc.raw(k) for k in list(unc.data)},
                                          "model.uncertainty"), "model.uncertainty")
    unc.done()
    model_tab.done()
    actuator, actuator_phys = _actuator(top, file, plant.actuators)
    physics = _physics(top.table("physics"), passive, **actuator_phys)
    road_tab = top.table("road")
    road = _reraise(file, lambda: parse_road(road_tab, wheel_geometry(model, nominal), base_dir(file)), "road")
    controller_tab = top.table("controller")
    controller = _controller(controller_tab, base_dir(file))
    timing = top.table("timing")
    loop = LoopSettings(
        duration=_positive(timing, "duration"), control_step=_positive(timing, "control_step", 1e-3),
        delay=controller_tab.get("delay", bool, False), controller_start=controller_tab.get("start", float, 0.0),
        noise=_noise(controller_tab), seed=timing.get("seed", int, 0))
    controller_tab.done()
    _reraise(file, lambda: substeps(loop.control_step, physics.timestep), "timing.control_step")
    if loop.seed < 0:
        raise timing.error("seed", f"must be >= 0, got {loop.seed}")
    steps = loop.duration / loop.control_step
    if steps < 1 - 1e-9 or abs(steps - round(steps)) > 1e-6 * steps:
        raise timing.error("duration", f"must be a whole number (>= 1) of control steps "
                                       f"({loop.control_step:g} s), got {loop.duration:g} s")
    timing.done()
    top.done()
    return Scenario(name, file, description, model, passive, overrides, box, physics, actuator, road,
                    controller, loop, dict(data))


def wheel_geometry(model: str, values: Mapping[str, float]) -> WheelGeometry:
    """Where the wheels of ``model`` at ``values`` are (from the model's corner positions, no MuJoCo)."""
    xy = corner_positions(model, values)
    return WheelGeometry(tuple(p[0] for p in xy.values()), tuple(p[1] for p in xy.values()), tuple(xy))


def _reraise(file, fn, key):
    try:
        return fn()
    except SuspensionSimError as exc:
        raise SuspensionSimError(exc.message, file=exc.file or file, key=exc.key or key) from None


def _positive(table: Table, key: str, default=...) -> float:
    value = table.get(key, float, default)
    if not value > 0:
        raise table.error(key, f"must be > 0, got {value!r}")
    return value


def _physics(t: Table, passive: bool, force_limit, lag) -> PhysicsOptions:
    d = PhysicsOptions()
    options = PhysicsOptions(
        unilateral_tyre=t.get("unilateral_tyre", bool, d.unilateral_tyre),
        travel_limits=t.get("travel_limits", bool, d.travel_limits),
        travel_limit=_positive(t, "travel_limit", None) if t.has("travel_limit") else None,
        actuator_force_limit=force_limit, actuator_lag=lag, passive=passive,
        integrator=t.get("integrator", str, "RK4", choices=("RK4", "Euler", "implicit", "implicitfast")),
        timestep=_positive(t, "timestep", 2e-4),
        tyre=t.get("tyre", str, d.tyre, choices=TYRES), road_grid=_positive(t, "road_grid", d.road_grid),
        speed=_positive(t, "speed", None) if t.has("speed") else None)
    t.done()
    return options


def _actuator(top: Table, file, actuators) -> tuple[ActuatorSettings, dict]:
    t = top.table("actuator")
    force_limit = t.get("force_limit", float, None)
    rate = t.get("rate_limit", float, None)
    lag = t.get("lag", float, None)
    for key, value in (("force_limit", force_limit), ("rate_limit", rate), ("lag", lag)):
        if value is not None and not value > 0:
            raise t.error(key, f"must be > 0, got {value!r}")
    t.done()
    raw = top.raw("fault", [])
    if not isinstance(raw, list):
        raise SuspensionSimError("must be an array of tables ([[fault]])", file=file, key="fault")
    faults = []
    for i, entry in enumerate(raw):
        f = Table(entry, f"fault[{i}]", file)
        name = f.get("actuator", str, choices=tuple(actuators))
        fault = Fault(name, f.get("time", float, 0.0), f.get("efficiency", float, 0.0), f.get("static", bool, False))
        f.done()
        faults.append(fault)
    settings = ActuatorSettings(rate, tuple(faults))
    _reraise(file, lambda: settings.check(tuple(actuators)), "fault")
    return settings, {"force_limit": force_limit, "lag": lag}


def _controller(t: Table, directory: Path) -> ControllerConfig:
    """The kind's own keys, as its configuration; the timing keys (start, delay, noise) are the loop's."""
    kind = t.get("kind", str, choices=CONTROLLERS)
    return CONTROLLER_KINDS[kind].parse(t, directory)


def _noise(t: Table) -> float | tuple[float, ...]:
    noise = t.get("noise", (float, list), 0.0)
    if isinstance(noise, list):
        if not all(isinstance(v, (int, float)) and not isinstance(v, bool) and v >= 0 for v in noise):
            raise t.error("noise", f"must be a number or a list of numbers >= 0, got {noise!r}")
        return tuple(float(v) for v in noise)
    if noise < 0:
        raise t.error("noise", f"must be >= 0, got {noise!r}")
    return noise


# ---------------------------------------------------------------- building the run

Compiler = Callable[[str, Mapping[str, float], PhysicsOptions], CompiledModel]


@dataclass(frozen=True)
class Run:
    """A scenario made concrete: models per simulation, road heights, controller; :meth:`simulate` runs it."""

    scenario: Scenario
    models: list[CompiledModel]
    labels: list[str]
    road: Road
    heights: np.ndarray          # (samples + 1, n_road) at the control instants
    controller: Controller
    artifact: Artifact | None

    def simulate(self, progress=None, threads: int | None = None, engine: str = "auto",
                 samples: int | None = None, on_chunk=None, chunk: float | None = None) -> Trajectories:
        """Every simulation, in one batch (:func:`~suspension_sim.runner.run_batch`); ``samples``: only the
        first that many control samples (a replay of an interrupted run); ``on_chunk``, ``chunk``: the
        runner's per-chunk hook (a live view)."""
        s = self.scenario
        loop = s.loop if samples is None or samples == s.loop.samples else \
            replace(s.loop, duration=samples * s.loop.control_step)
        return run_batch(self.models, self.heights[:loop.samples + 1], self.controller, loop, s.actuator,
                         labels=self.labels, progress=progress, threads=threads, engine=engine, road=self.road,
                         on_chunk=on_chunk, chunk=chunk)


def scenario_points(s: Scenario) -> list[tuple[str, dict[str, float]]]:
    """``(label, values)`` of each simulation of ``s``: nominal, then every polytope vertex but the nominal."""
    nominal, box = s.nominal, s.uncertainty
    points = [("nominal", nominal)]
    for i, v in enumerate(box.vertices()):
        if v != nominal:
            points.append((f"vertex {i + 1} (" + ", ".join(f"{k}={v[k]:.4g}" for k in box.names) + ")", v))
    return points


def build_run(s: Scenario, points: Sequence[tuple[str, Mapping[str, float]]] | None = None,
              compiler: Compiler = compile_model) -> Run:
    """The one way from a scenario to a run: compile a model per point, sample the road, build the controller.

    Parameters
    ----------
    s : Scenario
    points : sequence of (label, values), optional
        The simulations; default :func:`scenario_points` (nominal and the polytope's vertices).
    compiler : callable, optional
        ``compiler(model, values, physics)``: :func:`~suspension_sim.model.compile_model`, or a memoized
        one (a campaign compiles the same points for every batch).
    """
    points = scenario_points(s) if points is None else points
    physics = _reraise(s.file, lambda: run_physics(s.physics, s.road, s.loop.duration), "physics")
    models = [_reraise(s.file, lambda: compiler(s.model, v, physics), "physics") for _, v in points]
    heights = sample_road(s.road, s.loop)
    controller, artifact = s.controller.build(models[0])
    ny = controller.law(len(models[0].states), s.loop.control_step).n_measured
    noise = np.atleast_1d(s.loop.noise)
    if noise.size not in (1, ny):
        raise SuspensionSimError(f"has {noise.size} values, the controller measures {ny} signals",
                                 file=s.file, key="controller.noise")
    return Run(s, models, [label for label, _ in points], s.road, heights, controller, artifact)


def sample_road(road: Road, loop: LoopSettings) -> np.ndarray:
    """The road's heights at the loop's control instants ``0, dt, ..., N dt``."""
    return np.asarray(road.heights(np.arange(loop.samples + 1) * loop.control_step), float)


def run(s: Scenario, progress=None) -> tuple[Run, Trajectories]:
    """Build and run ``s``: every simulation of its sweep, in one batch."""
    r = build_run(s)
    return r, r.simulate(progress=progress)
