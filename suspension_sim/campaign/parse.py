"""Campaign files: parsed, checked, and expanded into controllers, parameter points and variants.

See :mod:`suspension_sim.campaign` for the file's keys.  Nothing here runs a simulation; design specs
among the controllers are synthesized here, once.
"""
from __future__ import annotations

import copy
import itertools
import math
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from .. import budget, resources
from ..config import MAX_COUNT, MAX_SECONDS, Table, check_count, check_number, load_toml
from ..artifact import load_artifact
from ..errors import SuspensionSimError
from ..model import compile_model
from ..parameters import RANGE_FACTOR, check_range
from ..plants import get_model, nominal_values
from ..scenario import parse_scenario
from ..uncertainty import polytope

REPO_CONTROLLERS = resources.folder("controllers")
PHYSICS_SWITCHES = ("unilateral_tyre", "travel_limits")
# what a campaign may sweep under [physics], with its value where the base scenario gives none
PHYSICS_SWEPT = {"unilateral_tyre": True, "travel_limits": True, "tyre": "point", "rolling": False}
WORST_METRICS = ("peak_body_acceleration", "rms_body_acceleration", "iso_wk_rms", "peak_travel",
                 "peak_tyre_deflection", "dynamic_load_ratio", "lift_off_time", "peak_actuator_force",
                 "rms_actuator_force", "saturation_time", "measured_cost", "cost_energy")
#: The most worst-run logs per controller (``worst_logs``, ``--worst``): each is a re-run and an MCAP file.
MAX_WORST_LOGS = 1000
#: The most simulations of one campaign (points x batches): a day of MuJoCo and more on two cores.
MAX_SIMULATIONS = MAX_COUNT
#: The largest seed (TOML's largest integer).
MAX_SEED = 2 ** 63 - 1

@dataclass(frozen=True)
class Point:
    label: str
    kind: str              # nominal, vertex, interior, scaled, beyond
    values: Mapping[str, float]
    distance: float


@dataclass(frozen=True)
class FaultCase:
    """A swept fault case, as the results rows name it."""

    actuator: str          # an actuator name, or "all"
    efficiency: float
    time: float


@dataclass(frozen=True)
class Variant:
    """Everything of a batch but the controller: road, faults, physics switches."""

    road: Mapping[str, Any]          # the full [road] table
    road_swept: Mapping[str, Any]    # the swept keys only
    faults: tuple[Mapping[str, Any], ...]
    fault_label: FaultCase | None    # None: no swept fault (the base scenario's, if any)
    physics: Mapping[str, Any]       # the full [physics] table


@dataclass(frozen=True)
class ControllerEntry:
    """A campaign's controller: a ``[controller]`` kind of :data:`~suspension_sim.controllers.CONTROLLER_KINDS`.

    ``path``: the artifact's or imported (LTI) controller's file, absolute; ``settings``: the other
    ``[controller]`` keys of its kind (a callable's ``target``, ``inputs``, ``unit``, ``sign``; a skyhook's
    ``damping``); ``fingerprint``: what else identifies it in the job keys (a callable's module source hash).
    """

    name: str
    kind: str                  # passive, artifact, lti, callable or skyhook
    path: str | None = None
    settings: tuple[tuple[str, Any], ...] = ()
    fingerprint: str = ""

    @property
    def source(self) -> str:
        """Where it comes from, in words (the summary names it)."""
        if self.path:
            return self.path
        return ", ".join(f"{k} = {v}" for k, v in self.settings)


@dataclass(frozen=True)
class Campaign:
    name: str
    file: str | None
    description: str
    base: dict                 # scenario data, paths absolute, uncertainty removed
    model: str
    controllers: tuple[ControllerEntry, ...]
    points: tuple[Point, ...]
    parameters: tuple[str, ...]
    variants: tuple[Variant, ...]
    road_keys: tuple[str, ...]
    seed: int
    notes: tuple[str, ...] = ()
    worst_logs: int = 0
    worst_by: str = "peak_body_acceleration"
    passive_variants: tuple[Variant, ...] | None = None   # None: the passive runs every variant

    def variants_for(self, ctl: ControllerEntry) -> tuple[Variant, ...]:
        """The variants ``ctl`` runs: all, but the passive one folds the fault cases it cannot feel."""
        if ctl.kind == "passive" and self.passive_variants is not None:
            return self.passive_variants
        return self.variants

    @property
    def n_batches(self) -> int:
        return sum(len(self.variants_for(ctl)) for ctl in self.controllers)

    @property
    def n_simulations(self) -> int:
        return self.n_batches * len(self.points)


def load_campaign(path: str | Path, synth_dir: Path | None = None) -> Campaign:
    return parse_campaign(load_toml(path), name=Path(path).stem, file=str(path), synth_dir=synth_dir)


def parse_campaign(data: Mapping[str, Any], name: str = "campaign", file: str | None = None,
                   synth_dir: Path | None = None) -> Campaign:
    """Validate a campaign and expand it into controllers, points and variants.

    Design specs among the controllers are synthesized here, once (into
    ``synth_dir``, default a temporary directory), so batches only read artifacts.
    """
    top = Table(data, "", file)
    base_dir = Path(file).resolve().parent if file else Path.cwd()
    description = top.get("description", str, "")
    seed = top.count("seed", 0, maximum=MAX_SEED)
    base, base_file = _base(top, base_dir, file)
    model = base["model"]["name"]
    try:
        scenario = parse_scenario({**base, "controller": {**base["controller"], "kind": "passive"}}, name, base_file)
    except SuspensionSimError as exc:
        raise SuspensionSimError(exc.message, file=exc.file or file, key=exc.key) from None
    uncertainty = dict(base["model"].pop("uncertainty", {}) or {})

    raw_ctl = top.get("controllers", list, [])
    if not all(isinstance(c, (str, Mapping)) for c in raw_ctl):
        raise top.error("controllers", "must be a list of paths (artifacts .json, specs .toml, imported "
                                       "controllers .npz/.mat/.json), \"passive\", \"lqr\", or tables "
                                       "{kind = \"lti\" | \"callable\" | \"skyhook\", ...}")
    baselines = top.get("baselines", bool, True)
    notes: list[str] = []
    first = compile_model(scenario.model, dict(sorted(nominal_values(model, scenario.parameters).items())),
                          scenario.physics)
    controllers = _controllers(raw_ctl, baselines, model, base_dir, file, synth_dir, notes,
                               (first, scenario.loop.control_step))
    if not controllers:
        raise top.error("controllers", "empty sweep: no controller")

    points_tab = top.table("points")
    points, params = _points(points_tab, scenario, uncertainty, controllers, seed, file)
    roads_tab = top.table("roads")
    faults_tab = top.table("faults")
    physics_tab = top.table("physics")
    variants, road_keys = _variants(base, roads_tab, faults_tab, physics_tab, file)
    _check_simulations(len(points), len(controllers) * len(variants), file)
    worst_logs = top.count("worst_logs", 0, maximum=MAX_WORST_LOGS)
    worst_by = top.get("worst_by", str, "peak_body_acceleration", choices=WORST_METRICS)
    top.done()
    for v in variants:   # validate every road, fault and physics combination before running any
        data_v = scenario_data(base, v, PASSIVE)
        try:
            parse_scenario(data_v, name, base_file)
        except SuspensionSimError as exc:
            raise SuspensionSimError(exc.message, file=file, key=_campaign_key(exc.key)) from None
    passive_variants = None
    if any(ctl.kind == "passive" for ctl in controllers):
        passive_variants = _passive_variants(base, variants, points, name, base_file)
        folded = len(variants) - len(passive_variants)
        if folded:
            notes.append(f"passive: its {len(variants)} road/fault/physics case(s) run as {len(passive_variants)}: "
                         f"with no command and no static force a fault cannot change it (its rows have an empty "
                         f"fault_actuator)")
    c = Campaign(name, file, description, base, model, tuple(controllers), tuple(points), params, tuple(variants),
                 road_keys, seed, tuple(notes), worst_logs, worst_by,
                 None if passive_variants is None else tuple(passive_variants))
    check_worst(c, worst_logs, key="worst_logs")
    return c


PASSIVE = ControllerEntry("passive", "passive")


def check_worst(c: Campaign, n: int, key: str = "worst_logs") -> None:
    """Raise the one-line error for a worst-log count ``n`` that cannot be honoured."""
    file = c.file if key == "worst_logs" else None   # a command-line flag is not in the file
    check_count(n, file=file, key=key, maximum=MAX_WORST_LOGS)
    noise = np.atleast_1d(np.asarray(c.base["controller"].get("noise", 0.0), float))
    if n and np.any(noise != 0):
        raise SuspensionSimError("cannot log single runs of a campaign with measurement noise (the noise is "
                                 "drawn for the whole batch, so a run alone would not reproduce its row)",
                                 file=file, key=key)


def _passive_variants(base, variants, points, name, base_file) -> list[Variant]:
    """``variants`` with every fault case the passive suspension cannot feel replaced by the fault-free
    case, without repeats (see the module docstring)."""
    out: list[Variant] = []
    for v in variants:
        if v.faults and not _passive_feels(base, v, points, name, base_file):
            v = replace(v, faults=(), fault_label=None)
        if v not in out:
            out.append(v)
    return out


def _passive_feels(base, v: Variant, points, name, base_file) -> bool:
    """Whether a fault of ``v`` changes the passive run: only by removing a static force it has."""
    if not any(f.get("static", False) for f in v.faults):
        return False   # a derated command of 0 is 0: only the static force could change
    s = parse_scenario(scenario_data(base, v, PASSIVE), name, base_file)
    models = [compile_model(s.model, dict(sorted(p.values.items())), s.physics) for p in points]
    return static_force_lost(v.faults, models)


def static_force_lost(faults, models) -> bool:
    """Whether ``faults`` (fault tables) remove a non-zero static strut force of any of ``models``.

    A fault with ``static = true`` and efficiency ``e`` scales the static force (the feedforward) by
    ``e``; the passive variant's springs carry the weight, so its feedforward is 0 and nothing is lost.
    """
    for f in faults:
        if not f.get("static", False) or f.get("efficiency", 0.0) == 1.0:
            continue
        for m in models:
            if m.feedforward[list(m.actuators).index(f["actuator"])] != 0.0:
                return True
    return False


def _campaign_key(key: str | None) -> str | None:
    """A scenario key of a variant, as the campaign table that set it."""
    if key is None:
        return None
    for prefix, table in (("road", "roads"), ("fault", "faults")):
        if key == prefix or key.startswith(prefix + ".") or key.startswith(prefix + "["):
            return table + (key[len(prefix):] if prefix == "road" else "")
    return key


def _base(top: Table, base_dir: Path, file) -> tuple[dict, str | None]:
    """The base scenario's data, with every path made absolute."""
    # [physics] is the campaign's own table (scalars override, lists sweep): see _variants
    inline = {k: top.raw(k) for k in ("model", "actuator", "road", "timing", "controller", "fault")
              if top.has(k)}
    for k, v in inline.items():
        if k != "fault" and not isinstance(v, Mapping):
            raise top.error(k, f"must be a table, got {type(v).__name__}")
    if top.has("scenario"):
        path = (base_dir / top.get("scenario", str)).resolve()
        data = load_toml(path)
        data.pop("description", None)
        for k in ("model", "actuator", "road", "timing", "controller"):
            if k in data and not isinstance(data[k], Mapping):
                raise SuspensionSimError(f"must be a table, got {type(data[k]).__name__}", file=str(path), key=k)
        for k, v in inline.items():   # inline tables override the base scenario's, key by key
            if k == "fault":
                data[k] = copy.deepcopy(v)
            else:
                data[k] = {**(data.get(k) or {}), **copy.deepcopy(v)}
        sdir = path.parent
        sfile = str(path)
        if "model" not in data:
            raise SuspensionSimError("missing required table [model] (in the base scenario, or inline in the "
                                     "campaign)", file=str(path), key="model")
    else:
        if "model" not in inline:
            raise top.error("scenario", "missing: a base scenario path or inline [model], [road], [timing] tables")
        data = copy.deepcopy(inline)
        sdir, sfile = base_dir, file
    if not isinstance(data["model"].get("name"), str):
        where = file if "model" in inline else sfile
        if "name" not in data["model"]:
            raise SuspensionSimError("missing required key", file=where, key="model.name")
        raise SuspensionSimError(f"expected a string (a model name), got {data['model']['name']!r}"[:120],
                                 file=where, key="model.name")
    ctl = dict(data.get("controller") or {})
    for k in ("kind", "path", "damping", "target", "inputs", "unit", "sign"):   # the controllers' own keys
        ctl.pop(k, None)
    data["controller"] = ctl
    road = dict(data.get("road") or {"kind": "none"})
    if road.get("kind") == "csv" and isinstance(road.get("path"), str):
        road["path"] = str((sdir / road["path"]).resolve())
    data["road"] = road
    data.setdefault("timing", {})
    data["model"] = dict(data["model"])
    return data, sfile


def _controllers(raw, baselines, model, base_dir, file, synth_dir, notes, nominal) -> list[ControllerEntry]:
    entries: list[ControllerEntry] = []
    wanted = list(raw)
    if baselines:
        wanted += [b for b in ("passive", "lqr") if b not in wanted]
    lqr = REPO_CONTROLLERS / f"{model.replace('-', '_')}_lqr.json"

    def add(entry: ControllerEntry) -> None:
        if not any(e.name == entry.name for e in entries):
            entries.append(entry)

    for i, c in enumerate(wanted):
        key = f"controllers[{i}]" if i < len(raw) else "baselines"
        if isinstance(c, Mapping):
            entry = _configured(Table(c, key, file), base_dir, file, synth_dir, model, nominal, notes)
            if entry is not None:
                add(entry)
                continue
            c = c["path"]   # kind = "artifact" or "spec": as its path
        if c == "passive":
            entries.append(ControllerEntry("passive", "passive"))
            continue
        if c == "lqr":
            if not lqr.is_file():
                if i < len(raw):
                    raise SuspensionSimError(f"no LQR artifact for model {model!r} ({lqr.name})", file=file, key=key)
                notes.append(f"no LQR baseline for {model} ({lqr.name} not found)")
                continue
            path = lqr
        else:
            path = (base_dir / c).resolve()
            if not path.is_file():
                raise SuspensionSimError("file not found", file=str(path), key=key)
        if path.suffix in (".npz", ".mat") or (path.suffix == ".json" and _is_imported(path)):
            add(_imported(path, key, file, nominal, notes))
            continue
        if path.suffix == ".toml":
            path = _synthesize(path, synth_dir)
        art = load_artifact(path)
        if art.plant != model:
            raise SuspensionSimError(f"artifact is for plant {art.plant!r}, the campaign's model is {model!r}",
                                     file=str(path), key=key)
        add(ControllerEntry(art.name if art.name else path.stem, "artifact", str(path)))
    return entries


#: The [controller] kinds a campaign's controller table may name.
TABLE_KINDS = ("artifact", "spec", "lti", "callable", "skyhook", "passive")


def _configured(t: Table, base_dir: Path, file, synth_dir, model, nominal, notes) -> ControllerEntry | None:
    """A controller table ``{kind = ..., ...}``, parsed by its kind's configuration class (as a scenario's
    ``[controller]``); None for an artifact or a spec, which the caller reads from its ``path``."""
    from ..controllers import CONTROLLER_KINDS

    kind = t.get("kind", str, choices=TABLE_KINDS)
    if kind in ("artifact", "spec"):
        t.get("path", str)
        t.done()
        return None
    if kind == "passive":
        t.done()
        return PASSIVE
    config = CONTROLLER_KINDS[kind].parse(t, base_dir)
    t.done()
    if kind == "lti":
        if not config.path.is_file():
            raise SuspensionSimError("file not found", file=str(config.path), key=t.key("path"))
        return _imported(config.path, t.prefix, file, nominal, notes)
    controller = _checked_build(config, t.prefix, file, nominal)
    if kind == "callable":
        settings = (("target", config.target), ("inputs", config.inputs), ("unit", config.unit),
                    ("sign", config.sign))
        entry = ControllerEntry(controller.name, kind, None, settings, controller.controller.fingerprint or "")
        notes.append(f"{entry.name}: a Python controller ({config.target}) runs on the numpy engine, one call "
                     f"per simulation and control sample (slower than a linear law)")
        return entry
    return ControllerEntry(f"skyhook {config.damping:g}", kind, None, (("damping", config.damping),))


def _is_imported(path: Path) -> bool:
    """Whether a ``.json`` controller is an imported one (``suspension-sim import``), not an artifact."""
    from ..config import read_text
    import json
    from ..imported import FORMAT
    try:
        return json.loads(read_text(path, "a controller (JSON)")).get("format") == FORMAT
    except (ValueError, AttributeError):
        return False   # load_artifact says what is wrong with it


def _imported(path: Path, key: str, file, nominal, notes) -> ControllerEntry:
    """An imported LTI controller (.npz, .mat or the checked .json), checked against the campaign's model."""
    from ..imported import LTIConfig, load

    controller = load(path)
    _checked_build(LTIConfig(path, controller), key, file, nominal)
    kind = "continuous" if controller.dt is None else f"discrete, dt = {controller.dt:g} s"
    note = (f"{controller.name}: imported LTI controller {path.name} ({controller.n_states} state(s), {kind}, "
            f"measures {', '.join(controller.inputs)})")
    if note not in notes:
        notes.append(note)
    return ControllerEntry(controller.name, "lti", str(path))


def _checked_build(config, key: str, file, nominal):
    """The loop controller of ``config`` on the campaign's nominal model, its law formed once: wrong signal
    names, shapes or sample times are an error now, not in a worker."""
    first, control_step = nominal
    try:
        controller, _ = config.build(first)
        controller.law(len(first.states), control_step)
    except SuspensionSimError as exc:
        sub = (exc.key or "").removeprefix("controller.")
        raise SuspensionSimError(exc.message, file=exc.file or file, key=f"{key}.{sub}" if sub else key) from None
    return controller


def _synthesize(spec_path: Path, synth_dir: Path | None) -> Path:
    from ..design import run_design
    from ..spec import load_spec
    import tempfile

    out_dir = Path(synth_dir) if synth_dir else Path(tempfile.mkdtemp(prefix="campaign-synth-"))
    out = out_dir / f"{spec_path.stem}.json"
    if not out.is_file() or out.stat().st_mtime < spec_path.stat().st_mtime:
        run_design(load_spec(spec_path)).save(out)
    return out


def _number_list(t: Table, key: str, default, **bounds) -> list[float]:
    """A number or a non-empty list of them (a sweep), each finite and within ``bounds`` (as
    :func:`~suspension_sim.config.check_number`)."""
    value = t.get(key, (list, float), default)
    values = value if isinstance(value, list) else [value]
    if not values:
        raise t.error(key, "empty sweep")
    if len(values) > MAX_COUNT:
        raise t.error(key, f"must be <= {MAX_COUNT} values, got {len(values)}")
    return [check_number(v, file=t.file, key=t.key(key), **bounds) for v in values]


def _points(t: Table, scenario, overrides_uncertainty, controllers, seed, file):
    model = scenario.model
    nominal = nominal_values(model, scenario.parameters)
    spec = t.raw("uncertainty", None)
    if spec is not None and not isinstance(spec, Mapping):
        raise t.error("uncertainty", "must be a table {parameter = half-range or [low, high]}")
    spec = dict(spec) if spec is not None else overrides_uncertainty
    if not spec:
        arts = [c for c in controllers if c.kind == "artifact"]
        spec = dict(load_artifact(arts[0].path).uncertainty) if arts else {}
    try:
        box = polytope(model, nominal, spec, "points.uncertainty")
    except SuspensionSimError as exc:
        raise SuspensionSimError(exc.message, file=file, key=exc.key) from None
    want_nominal = t.get("nominal", bool, True)
    want_vertices = t.get("vertices", bool, True)
    interior = t.count("interior", 0)
    # factors on the nominal value (beyond) or the polytope's half-widths (scale): as far as a parameter may go
    scale = _number_list(t, "scale", [], above=0.0, at_most=RANGE_FACTOR) if t.has("scale") else []
    beyond_tab = t.table("beyond")
    beyond = {}
    for p in list(beyond_tab.data):
        if p not in nominal:
            raise beyond_tab.error(p, f"unknown parameter {p!r} for model {model!r}")
        beyond[p] = _number_list(beyond_tab, p, None, above=0.0, at_most=RANGE_FACTOR)
    beyond_tab.done()
    t.done()
    names = list(box.names) + [p for p in beyond if p not in box.names]
    n_corners = 2 ** len(box.names) if box.names else 0
    estimate = (int(want_nominal) + (n_corners if want_vertices else 0) + interior + len(scale) * n_corners
                + sum(map(len, beyond.values())))
    _check_batch_size(scenario, nominal, estimate, file)

    def dist(v):
        return max((abs(v[n] / nominal[n] - 1) if nominal[n] else abs(v[n]) for n in names), default=0.0)

    def label(v):
        return ", ".join(f"{n}={v[n]:.4g}" for n in names)

    points: list[Point] = []
    if want_nominal:
        points.append(Point("nominal", "nominal", dict(nominal), 0.0))
    if want_vertices and box.names:
        for i, v in enumerate(box.vertices()):
            points.append(Point(f"vertex {i + 1} ({label(v)})", "vertex", v, dist(v)))
    if interior:
        if not box.names:
            raise t.error("interior", "needs a polytope (points.uncertainty)")
        for i, v in enumerate(box.samples(interior, seed)):
            points.append(Point(f"interior {i + 1} ({label(v)})", "interior", v, dist(v)))
    for s in scale:
        if not box.names:
            raise t.error("scale", "needs a polytope (points.uncertainty)")
        for i, c in enumerate(itertools.product(*box.bounds.values())):
            v = dict(nominal)
            for n, x in zip(box.names, c):
                v[n] = nominal[n] + s * (x - nominal[n])
            if any(v[n] <= 0 for n in box.names):
                raise t.error("scale", f"factor {s:g} puts a parameter at or below 0")
            _check_point(model, v, box.names, file, t.key("scale"))
            points.append(Point(f"scale {s:g} vertex {i + 1} ({label(v)})", "scaled", v, dist(v)))
    for p, factors in beyond.items():
        for f in factors:
            v = dict(nominal)
            v[p] = nominal[p] * f
            _check_point(model, v, (p,), file, beyond_tab.key(p))
            points.append(Point(f"beyond {p} x{f:g} ({label(v)})", "beyond", v, dist(v)))
    if not points:
        raise SuspensionSimError("empty sweep: no parameter point (nominal, vertices, interior, scale, beyond)",
                                 file=file, key="points")
    return _distinct(points), tuple(names)


def _check_point(model: str, values: Mapping[str, float], names, file, key: str) -> None:
    """Each of ``names`` in ``values`` within its physical range (:func:`~suspension_sim.parameters.check_range`)."""
    for n in names:
        try:
            check_range(model, n, values[n], key)
        except SuspensionSimError as exc:
            raise SuspensionSimError(f"{n} = {values[n]:g}: {exc.message}", file=file, key=key) from None


def _check_batch_size(scenario, nominal: Mapping[str, float], n_points: int, file) -> None:
    """One batch runs every point at once: its records and MuJoCo steps within :mod:`~suspension_sim.budget`'s
    limit, checked before a point is generated (a batch is one :func:`~suspension_sim.runner.run_batch`)."""
    if n_points > MAX_SIMULATIONS:
        raise SuspensionSimError(f"{n_points} parameter points, past the limit of {MAX_SIMULATIONS}",
                                 file=file, key="points")
    first = compile_model(scenario.model, dict(sorted(nominal.items())), scenario.physics)
    loop = scenario.loop
    samples = loop.duration / loop.control_step + 1
    what = f"each batch of the campaign ({n_points} parameter point(s))"
    budget.check(samples, budget.signals(first), n_points, what=what, file=file, key="points")
    budget.check_steps(loop.duration / first.model.opt.timestep, n_points, what=what, file=file, key="points")


def _check_simulations(n_points: int, n_batches: int, file) -> None:
    if n_points * n_batches > MAX_SIMULATIONS:
        raise SuspensionSimError(f"{n_points} point(s) x {n_batches} batch(es) = {n_points * n_batches} "
                                 f"simulations, past the limit of {MAX_SIMULATIONS}: sweep fewer roads, faults, "
                                 f"physics cases or controllers", file=file, key="points")


def _distinct(points: list[Point]) -> list[Point]:
    """One point per parameter set: a vertex at the nominal (the bench's M_s range starts there) is one
    simulation, not two rows with one job key.  The first keeps its kind; its label names the others."""
    out: dict[tuple, Point] = {}
    for p in points:
        key = tuple(sorted(p.values.items()))
        q = out.get(key)
        out[key] = p if q is None else replace(q, label=f"{q.label} = {p.label}")
    return list(out.values())


def _variants(base, roads: Table, faults: Table, physics: Table, file):
    # roads
    fixed, swept = {}, {}
    for k in list(roads.data):
        v = roads.raw(k)
        if isinstance(v, list) and k != "amplitude_per_wheel":
            if not v:
                raise roads.error(k, "empty sweep")
            swept[k] = v
        else:
            fixed[k] = v
    roads.done()
    road_base = {**base["road"], **fixed}
    if "kind" in fixed and fixed["kind"] != base["road"].get("kind"):
        road_base = dict(fixed)
    road_keys = tuple(swept)
    _check_sweep(math.prod(map(len, swept.values())), file, "roads")
    road_variants = []
    for combo in itertools.product(*swept.values()):
        sw = dict(zip(road_keys, combo))
        road_variants.append(({**road_base, **sw}, sw))
    # faults
    if faults.data:
        actuators = faults.get("actuator", list, ["all"])
        if not actuators:
            raise faults.error("actuator", "empty sweep")
        if not all(isinstance(a, str) for a in actuators):
            raise faults.error("actuator", "must be actuator names or \"all\"")
        levels = _number_list(faults, "efficiency", [0.0], at_least=0.0, at_most=1.0)
        times = _number_list(faults, "time", [0.0], at_least=0.0, at_most=MAX_SECONDS)
        _check_sweep(len(road_variants) * len(actuators) * len(levels) * len(times), file, "faults")
        static = faults.get("static", bool, False)
        include_none = faults.get("include_none", bool, False)
        fault_variants = [((), None)] if include_none else []
        names = get_model(base["model"]["name"]).actuators
        for a, e, tt in itertools.product(actuators, levels, times):
            if a != "all" and a not in names:
                raise faults.error("actuator", f"unknown actuator {a!r}; this model has {', '.join(names)}")
            targets = names if a == "all" else (a,)
            fl = tuple({"actuator": n, "time": tt, "efficiency": e, "static": static} for n in targets)
            fault_variants.append((fl, FaultCase(a, e, tt)))
    else:
        fault_variants = [(tuple(base.get("fault") or ()), None)]
    faults.done()
    # physics switches
    phys_base = dict(base.get("physics") or {})
    fixed_p, swept_p = {}, {}
    for k in list(physics.data):
        v = physics.raw(k)
        if isinstance(v, list):
            if not v:
                raise physics.error(k, "empty sweep")
            if k not in PHYSICS_SWEPT:
                raise physics.error(k, f"only {', '.join(PHYSICS_SWEPT)} can be swept")
            swept_p[k] = v
        else:
            fixed_p[k] = v
    physics.done()
    n_faults = len(fault_variants)
    _check_sweep(len(road_variants) * n_faults * math.prod(map(len, swept_p.values())), file, "physics")
    phys_variants = [{**phys_base, **fixed_p, **dict(zip(swept_p, c))} for c in itertools.product(*swept_p.values())]
    variants = [Variant(r, rs, f, fl, p) for (r, rs), (f, fl), p in
                itertools.product(road_variants, fault_variants, phys_variants)]
    return variants, road_keys


def _check_sweep(n: int, file, key: str) -> None:
    """The road x fault x physics combinations, counted before they are expanded."""
    if n > MAX_SIMULATIONS:
        raise SuspensionSimError(f"{n} road/fault/physics combinations, past the limit of {MAX_SIMULATIONS}",
                                 file=file, key=key)


def scenario_data(base: dict, v: Variant, c: ControllerEntry) -> dict:
    data = copy.deepcopy({k: val for k, val in base.items() if k != "fault"})
    data["road"] = dict(v.road)
    data["physics"] = dict(v.physics)
    if v.faults:
        data["fault"] = [dict(f) for f in v.faults]
    ctl = dict(base.get("controller") or {})
    ctl["kind"] = c.kind
    if c.kind == "passive":   # the passive suspension: the thesis's springs and dampers, no force
        data["model"] = {**data["model"], "variant": "passive"}
    if c.path:
        ctl["path"] = c.path
    ctl.update({k: list(v) if isinstance(v, tuple) else v for k, v in c.settings})
    data["controller"] = ctl
    return data


