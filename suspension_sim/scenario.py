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
    timestep = 2e-4                   # s, 1e-6 (MIN_TIMESTEP) to 1 s; absent: chosen per batch (.timestep)
    integrator = "RK4"
    unilateral_tyre = true
    travel_limits = true
    travel_limit = 0.08
    tyre = "point"                    # or "contact", "ring" (suspension_sim.tyres)
    road_grid = 0.02                  # m, ring: the heightfield's spacing
    speed = 10.0                      # m/s, ring: the car's speed where the road has none
    rolling = false                   # ring, thesis cars: the car rolls over still roads (.tyres)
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
from . import budget
from .artifact import Artifact
from .config import MAX_COUNT, MAX_SECONDS, Table, load_toml
from .controllers import CONTROLLER_KINDS, Controller, ControllerConfig
from .errors import SuspensionSimError
from .model import TYRES, CompiledModel, PhysicsOptions, compile_model, corner_positions
from .parameters import resolve
from .plants import get_model, nominal_values
from .road import Road, WheelGeometry, parse_road
from .runner import LoopSettings, Trajectories, run_batch, substeps
from .timestep import StepChoice, choose, default_step, ladder_step
from .tyres import ring_contacts, ring_mode, run_physics
from .uncertainty import Polytope, polytope

CONTROLLERS = tuple(CONTROLLER_KINDS)
#: The smallest physics step (s) a scenario may ask for: 1 us is 200x finer than the default and 50x
#: finer than the converged reference of ``benchmarks/accuracy.py``; below it a run is hours of MuJoCo.
MIN_TIMESTEP = 1e-6
#: The largest physics step (s): far coarser than any of the models' modes can be stepped at.
MAX_TIMESTEP = 1.0
#: The largest bump-stop position (m).
MAX_TRAVEL_LIMIT = 10.0
#: The largest road height (m, either way) a run may command: no car's suspension spans more.
MAX_ROAD_HEIGHT = 10.0
#: The largest noise seed (TOML's largest integer).
MAX_SEED = 2 ** 63 - 1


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
    automatic_step : bool
        ``physics.timestep`` was not set: ``physics.timestep`` is the model's default, and
        :func:`build_run` reduces it per batch (:mod:`suspension_sim.timestep`).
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
    automatic_step: bool = False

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
    physics_tab = top.table("physics")
    automatic_step = not physics_tab.has("timestep")
    physics = _physics(physics_tab, passive, **actuator_phys)
    road_tab = top.table("road")
    road = _reraise(file, lambda: parse_road(road_tab, wheel_geometry(model, nominal), base_dir(file)), "road")
    controller_tab = top.table("controller")
    controller = _controller(controller_tab, base_dir(file))
    timing = top.table("timing")
    loop = LoopSettings(
        duration=_positive(timing, "duration"), control_step=_positive(timing, "control_step", 1e-3),
        delay=controller_tab.get("delay", bool, False),
        controller_start=controller_tab.nonnegative("start", 0.0, at_most=MAX_SECONDS),
        noise=_noise(controller_tab), seed=timing.count("seed", 0, maximum=MAX_SEED))
    controller_tab.done()
    if automatic_step:   # the default on the control step's ladder; build_run may reduce it
        physics = replace(physics, timestep=ladder_step(loop.control_step,
                                                        default_step(model, physics.integrator, physics.tyre)))
    _reraise(file, lambda: substeps(loop.control_step, physics.timestep), "timing.control_step")
    steps = loop.duration / loop.control_step
    if steps < 1 - 1e-9 or abs(steps - round(steps)) > 1e-6 * steps:
        raise timing.error("duration", f"must be a whole number (>= 1) of control steps "
                                       f"({loop.control_step:g} s), got {loop.duration:g} s")
    timing.done()
    top.done()
    return Scenario(name, file, description, model, passive, overrides, box, physics, actuator, road,
                    controller, loop, dict(data), automatic_step)


def wheel_geometry(model: str, values: Mapping[str, float]) -> WheelGeometry:
    """Where the wheels of ``model`` at ``values`` are (from the model's corner positions, no MuJoCo)."""
    xy = corner_positions(model, values)
    return WheelGeometry(tuple(p[0] for p in xy.values()), tuple(p[1] for p in xy.values()), tuple(xy))


def _reraise(file, fn, key):
    try:
        return fn()
    except SuspensionSimError as exc:
        raise SuspensionSimError(exc.message, file=exc.file or file, key=exc.key or key) from None


def _positive(table: Table, key: str, default=..., at_most: float = MAX_SECONDS) -> float:
    """A finite number in ``(0, at_most]`` (durations and steps: at most :data:`~.config.MAX_SECONDS`)."""
    return table.positive(key, default, at_most=at_most)


def _physics(t: Table, passive: bool, force_limit, lag) -> PhysicsOptions:
    d = PhysicsOptions()
    options = PhysicsOptions(
        unilateral_tyre=t.get("unilateral_tyre", bool, d.unilateral_tyre),
        travel_limits=t.get("travel_limits", bool, d.travel_limits),
        travel_limit=_positive(t, "travel_limit", None, at_most=MAX_TRAVEL_LIMIT),
        actuator_force_limit=force_limit, actuator_lag=lag, passive=passive,
        integrator=t.get("integrator", str, "RK4", choices=("RK4", "Euler", "implicit", "implicitfast")),
        timestep=_timestep(t, 2e-4),
        tyre=t.get("tyre", str, d.tyre, choices=TYRES), road_grid=_positive(t, "road_grid", d.road_grid),
        speed=_positive(t, "speed", None) if t.has("speed") else None,
        rolling=t.get("rolling", bool, d.rolling))
    t.done()
    return options


def _timestep(t: Table, default: float) -> float:
    """``physics.timestep`` in [:data:`MIN_TIMESTEP`, :data:`MAX_TIMESTEP`]."""
    return t.number("timestep", default, at_least=MIN_TIMESTEP, at_most=MAX_TIMESTEP)


def _actuator(top: Table, file, actuators) -> tuple[ActuatorSettings, dict]:
    t = top.table("actuator")
    force_limit = t.positive("force_limit", None)
    rate = t.positive("rate_limit", None)
    lag = t.positive("lag", None, at_most=MAX_SECONDS)
    t.done()
    raw = top.raw("fault", [])
    if not isinstance(raw, list):
        raise SuspensionSimError("must be an array of tables ([[fault]])", file=file, key="fault")
    faults = []
    for i, entry in enumerate(raw):
        f = Table(entry, f"fault[{i}]", file)
        name = f.get("actuator", str, choices=tuple(actuators))
        fault = Fault(name, f.nonnegative("time", 0.0, at_most=MAX_SECONDS), f.number("efficiency", 0.0),
                      f.get("static", bool, False))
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
    """One standard deviation for every measured signal, or a list of one per signal: finite, >= 0."""
    if isinstance(t.raw("noise"), list):
        return t.numbers("noise", min_length=1, max_length=MAX_COUNT, at_least=0.0)
    return t.nonnegative("noise", 0.0)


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
    step: StepChoice | None = None   # the physics step and why (build_run sets it)
    preview: np.ndarray | None = None  # (samples + 1, n) the road ahead, where the controller measures it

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
                         on_chunk=on_chunk, chunk=chunk,
                         preview=None if self.preview is None else self.preview[:loop.samples + 1])


def scenario_points(s: Scenario) -> list[tuple[str, dict[str, float]]]:
    """``(label, values)`` of each simulation of ``s``: nominal, then every polytope vertex but the nominal."""
    nominal, box = s.nominal, s.uncertainty
    points = [("nominal", nominal)]
    for i, v in enumerate(box.vertices()):
        if v != nominal:
            points.append((f"vertex {i + 1} (" + ", ".join(f"{k}={v[k]:.4g}" for k in box.names) + ")", v))
    return points


def build_run(s: Scenario, points: Sequence[tuple[str, Mapping[str, float]]] | None = None,
              compiler: Compiler = compile_model, physics_step: float | None = None) -> Run:
    """The one way from a scenario to a run: compile a model per point, sample the road, build the controller.

    Parameters
    ----------
    s : Scenario
    points : sequence of (label, values), optional
        The simulations; default :func:`scenario_points` (nominal and the polytope's vertices).
    compiler : callable, optional
        ``compiler(model, values, physics)``: :func:`~suspension_sim.model.compile_model`, or a memoized
        one (a campaign compiles the same points for every batch).
    physics_step : float, optional
        Pin the physics step (``replay``: the logged one).  Default: the scenario's ``physics.timestep``,
        or, where it sets none, the step :func:`physics_step_for` chooses for these points.

    The run's scenario is ``s`` with the step it runs at (``Run.scenario.physics.timestep``); ``Run.step``
    says why.
    """
    points = scenario_points(s) if points is None else points
    step = physics_step_for(s, points, physics_step)
    s = replace(s, physics=replace(s.physics, timestep=step.step))
    check_size(s, None, len(points))   # before compiling: a ring tyre's road grows with the duration
    physics = _reraise(s.file, lambda: run_physics(s.physics, s.road, s.loop.duration, s.model, s.loop.control_step),
                       "physics")
    first = _reraise(s.file, lambda: compiler(s.model, points[0][1], physics), "physics")
    check_size(s, first, len(points))
    models = [first] + [_reraise(s.file, lambda: compiler(s.model, v, physics), "physics") for _, v in points[1:]]
    heights = sample_road(s.road, s.loop)
    check_road(heights, s.loop.control_step, s.file)
    controller, artifact = s.controller.build(models[0])
    law = controller.law(len(models[0].states), s.loop.control_step)
    ny = law.n_measured
    noise = np.atleast_1d(s.loop.noise)
    if noise.size not in (1, ny):
        raise SuspensionSimError(f"has {noise.size} values, the controller measures {ny} signals",
                                 file=s.file, key="controller.noise")
    preview = sample_preview(s.road, s.loop, law.preview, s.file) if law.preview else None
    return Run(s, models, [label for label, _ in points], s.road, heights, controller, artifact, step, preview)


def physics_step_for(s: Scenario, points: Sequence[tuple[str, Mapping[str, float]]],
                     pinned: float | None = None) -> StepChoice:
    """The physics step a batch of ``points`` of ``s`` runs at: ``pinned`` if given, the scenario's own
    ``physics.timestep`` if it sets one, else :func:`~suspension_sim.timestep.choose`'s."""
    if pinned is not None:
        _reraise(s.file, lambda: substeps(s.loop.control_step, pinned), "physics.timestep")
        return StepChoice(float(pinned), "log")
    if not s.automatic_step:
        return StepChoice(s.physics.timestep, "scenario")
    p = s.physics
    contact = _reraise(s.file, lambda: _ring_contact(s, points), "physics") if p.tyre == "ring" else None
    step = _reraise(s.file, lambda: choose(s.model, points, p.integrator, p.passive, p.actuator_lag,
                                           s.loop.control_step, p.tyre, contact), "physics.timestep")
    if step.step < MIN_TIMESTEP:
        raise SuspensionSimError(f"the point {step.point} has a mode at {step.fastest:.4g} rad/s: a stable step "
                                 f"would be {step.step:.3g} s, below {MIN_TIMESTEP:g} s", file=s.file,
                                 key="physics.timestep")
    return step


def _ring_contact(s: Scenario, points: Sequence[tuple[str, Mapping[str, float]]]) -> tuple[float, float]:
    """The stiffest ring contact mode ``(w2, c)`` of the batch: as many contacts as its road admits at once
    (at the default step), on the stiffest point's tyre (:func:`~suspension_sim.timestep.contact_step`)."""
    physics = replace(s.physics, timestep=ladder_step(s.loop.control_step, default_step(
        s.model, s.physics.integrator, s.physics.tyre)))
    n = ring_contacts(physics, s.road, s.loop.duration, s.model)
    return max((ring_mode(s.model, values, n) for _, values in points), key=lambda mode: mode[0])


def check_size(s: Scenario, first: CompiledModel | None, simulations: int) -> None:
    """The run's records (samples x signals x simulations) and MuJoCo steps within :mod:`.budget`'s limit,
    checked before the road is sampled or anything is recorded.  ``first``: the first simulation's
    compiled model, for the exact count of signals; None, before anything is compiled, counts only
    the plant's states (fewer than the signals recorded, so this check is the weaker one)."""
    samples = s.loop.duration / s.loop.control_step + 1
    signals = len(get_model(s.model).states) if first is None else budget.signals(first)
    budget.check(samples, signals, simulations, file=s.file, key="timing.duration")
    budget.check_steps(s.loop.duration / s.physics.timestep, simulations, file=s.file, key="timing.duration")


def check_road(heights: np.ndarray, dt: float, file: str | None = None) -> None:
    """Road heights finite and within :data:`MAX_ROAD_HEIGHT` of the flat road, before anything runs."""
    bad = ~(np.abs(heights) <= MAX_ROAD_HEIGHT)
    if bad.any():
        k, j = np.argwhere(bad)[0]
        raise SuspensionSimError(f"reaches {heights[k, j]:.4g} m at t = {k * dt:g} s, past the limit of "
                                 f"+-{MAX_ROAD_HEIGHT:g} m", file=file, key="road")


def sample_road(road: Road, loop: LoopSettings) -> np.ndarray:
    """The road's heights at the loop's control instants ``0, dt, ..., N dt``."""
    return np.asarray(road.heights(np.arange(loop.samples + 1) * loop.control_step), float)


def sample_preview(road: Road, loop: LoopSettings, previews, file: str | None = None) -> np.ndarray:
    """The road ahead at the control instants: column ``j`` is road column ``previews[j].column``
    ``previews[j].distance`` metres ahead, i.e. ``distance / speed`` seconds later at the road's speed."""
    speed = getattr(road, "speed", None)
    if not speed:
        raise SuspensionSimError(f"the controller measures the road ahead, and a {road.describe().get('kind')!r} "
                                 f"road has no speed: give the road a speed (a bump, ISO 8608, or a step "
                                 f"with delay_rear = true and speed)", file=file, key="controller.inputs")
    t = np.arange(loop.samples + 1) * loop.control_step
    return np.column_stack([np.asarray(road.heights(t + p.distance / speed), float)[:, p.column] for p in previews])


def run(s: Scenario, progress=None) -> tuple[Run, Trajectories]:
    """Build and run ``s``: every simulation of its sweep, in one batch."""
    r = build_run(s)
    return r, r.simulate(progress=progress)
