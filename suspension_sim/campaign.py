"""Robustness campaigns: many controllers, parameter points, roads, faults and physics switches.

A campaign file (TOML, every key checked; paths relative to the file)::

    description = "free text"
    scenario = "../scenarios/full_bump_50.toml"   # the base: model, physics, actuator, road,
                                                  # controller timing ([controller] start/delay/noise)
    # ... or the scenario's own tables inline: [model], [physics], [actuator], [road], [timing],
    # [controller] (start, delay, noise), [[fault]]; with a base scenario they override its keys
    # ([physics] is below: its scalars override the base's, its lists are sweeps)
    controllers = ["../controllers/thesis_full_h2gc_50.json",   # artifacts (.json)
                   "../controllers/thesis_half_hinfgc_20.toml"] # or design specs (.toml): synthesized once
    baselines = true          # add "passive" and the model's LQR artifact (controllers/<model>_lqr.json)
    seed = 0                  # interior samples
    worst_logs = 0            # MCAP logs of each controller's N worst runs, in DIR/worst/ (see below)
    worst_by = "peak_body_acceleration"   # what "worst" ranks by: one of WORST_METRICS
    [points]
    nominal = true
    vertices = true           # every vertex of the polytope
    interior = 8              # uniform samples inside it (seeded)
    scale = [1.5, 2.0]        # the vertices of the polytope enlarged about nominal by these factors
    uncertainty = {M_s = 0.2} # the polytope; default the base scenario's [model.uncertainty], else
                              # the first artifact's design polytope
    [points.beyond]           # one parameter at a time, the others nominal: factors on the nominal value
    M_s = [0.3, 2.0, 3.0]
    [roads]                   # road keys; a list is a sweep dimension, a scalar overrides the base road
    amplitude = [0.01, 0.05]
    speed_kmh = [40.0, 70.0]
    [faults]                  # every combination of these is one fault case (plus none if no table)
    actuator = ["all", "de"]  # "all": every actuator derated together
    efficiency = [1.0, 0.5, 0.0]
    time = [0.0]
    static = false            # true: the static force is lost too
    include_none = false      # true: also the case without a fault
    [physics]                 # nonlinearity switches; a list is a sweep dimension
    unilateral_tyre = [true, false]
    travel_limits = [true]

Every combination of (controller, road, fault, physics) is one **batch**:
one :func:`~suspension_sim.runner.run_batch` call over all parameter points
(one MuJoCo ``Batch``, per-simulation models through ``set_models``).

Results: ``DIR/results.csv``, one row per simulation (see :data:`COLUMNS`
for the fixed columns; then ``param_<name>`` for every swept parameter and
``road_<key>`` for every swept road key).  Rows are appended batch by batch,
each with its ``job`` key (a hash of everything that defines the
simulation), so an interrupted campaign rerun skips the finished batches.

The LMI bound against the measured cost: for an artifact designed with the
step change of variables (``disturbance = "step"``) on a step road whose
amplitudes are ``a`` times the design step, ``measured_cost = sqrt(int z'z
dt) / a`` with ``z = C (x - E w) + D u`` from the plant's performance output
at that point's parameters, the artifact's weights and the strut's actual
dynamic force ``u``; that is the vertex's H2 norm in the linear limit and
``bound_held = measured_cost <= bound``.  Otherwise (road-disturbance designs,
output-feedback costs on initial conditions, non-step roads) only
``cost_energy = int z'z dt`` is reported and ``bound_held`` is empty.
Baselines without a certificate (passive) have no bound.

``distance`` is a point's largest relative deviation from nominal,
``max_i |v_i / nominal_i - 1|``; the summaries give, per controller, the
smallest distance at which a run diverged.

The passive baseline and faults: a fault scales the strut's *dynamic*
command, and with ``static = true`` its static force too (see
:mod:`suspension_sim.actuator`).  The passive suspension has no command,
and its springs carry the weight (its static force is 0), so no fault case
can change its run.  It therefore runs each fault case it cannot feel once,
as the fault-free case: its rows have an empty ``fault_actuator`` (and
``fault_efficiency = 1``), one per point, road and physics case, instead of
one per fault case.  A fault case is kept for it only if it removes a
non-zero static force (:func:`static_force_lost`), which no shipped
passive model has; the campaign's notes say how many cases were folded.

Worst-run logs (``worst_logs = N`` or ``suspension-sim campaign --worst N``):
after the campaign, each controller's N worst runs (over all its points,
roads, fault and physics cases) are re-simulated, in this process, and
logged, one MCAP file each, ``DIR/worst/<controller>_<job>.mcap``, with
``DIR/worst/index.csv`` listing the current selection by rank.  **Worst**
(:func:`worst_rows`): runs that diverged or were stopped (``stable``
false) first, then the largest ``worst_by`` (default the peak body
acceleration, which every run has, and which bump-stop impacts, tyre
lift-off and actuator saturation all show up in); a run without a value
of ``worst_by`` (``measured_cost`` of the passive or a non-step design)
ranks after those with one, and ties (and those) go by peak body
acceleration, then results order.  Each run is expressed as a scenario
(the campaign's base with the point's values as ``[model.parameters]``
and no polytope, the variant's road, faults and physics, the controller's
artifact) and run through the ``suspension-sim run`` path
(:func:`~suspension_sim.scenario.build_run`, ``run_batch``,
:func:`~suspension_sim.log.write_run`), so the log carries that scenario
(as JSON) and the artifact, opens with ``suspension-sim inspect`` and is
re-simulated bit for bit by ``suspension-sim replay``.  Its one simulation
is labelled ``nominal`` (the scenario's only point); the log's scenario
description names the campaign point, controller and job.  The re-run is
checked against its results row: ``stable``, ``status`` and ``bound_held``
exactly, every metric, ``iso_wk_rms``, ``measured_cost`` and
``cost_energy`` within ``REPRODUCE_RTOL`` relative (``index.csv`` gives the
largest relative difference; the CLI exits 1 if a run is not reproduced).
The tolerance because the campaign ran the simulation in a batch of all
its points: the loop forms the state feedback as matrix products over
every simulation's row, which round differently from a batch of one (in
the last bits: up to 6e-15 relative seen, on the quarter car's LQR
batches of 44).  A campaign with
measurement noise cannot be re-run one simulation at a time (the runner
draws the noise for the whole batch), so ``worst_logs`` with
``[controller] noise`` is an error.  Finished logs are kept on a rerun
(their logged metrics are checked against the row); a torn one is
written again.
"""
from __future__ import annotations

import copy
import csv
import functools
import hashlib
import io
import itertools
import json
import math
import os
import sys
import time
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Callable, Mapping

import numpy as np

from . import resources
from .config import Table, load_toml
from .errors import SuspensionSimError
from .metrics import Metrics

REPO_CONTROLLERS = resources.folder("controllers")
PHYSICS_SWITCHES = ("unilateral_tyre", "travel_limits")
METRIC_FIELDS = tuple(f for f in Metrics.__dataclass_fields__ if f not in ("label", "ok", "status"))
COLUMNS = ("job", "batch", "controller", "point", "point_kind", "distance", "road", "fault_actuator",
           "fault_efficiency", "fault_time", "unilateral_tyre", "travel_limits", "stable", "status",
           *METRIC_FIELDS, "iso_wk_rms", "bound", "guaranteed", "measured_cost", "cost_energy", "bound_held")
SUMMARY_METRICS = ("peak_body_acceleration", "rms_body_acceleration", "iso_wk_rms", "peak_travel",
                   "dynamic_load_ratio", "lift_off_time", "peak_actuator_force", "saturation_time",
                   "measured_cost")

WORST_METRICS = ("peak_body_acceleration", "rms_body_acceleration", "iso_wk_rms", "peak_travel",
                 "peak_tyre_deflection", "dynamic_load_ratio", "lift_off_time", "peak_actuator_force",
                 "rms_actuator_force", "saturation_time", "measured_cost", "cost_energy")
# a worst-run re-run against its results row: a batch of one rounds unlike the campaign's (module docstring)
REPRODUCE_RTOL, REPRODUCE_ATOL = 1e-9, 1e-12
REPRODUCED_FIELDS = (*METRIC_FIELDS, "iso_wk_rms", "measured_cost", "cost_energy")
EXACT_FIELDS = ("stable", "status", "bound_held")

SIMULATIONS_RUN = 0   # simulations this process has run (tests check resume with it)


# ---------------------------------------------------------------- parsing

@dataclass(frozen=True)
class Point:
    label: str
    kind: str              # nominal, vertex, interior, scaled, beyond
    values: Mapping[str, float]
    distance: float


@dataclass(frozen=True)
class Variant:
    """Everything of a batch but the controller: road, faults, physics switches."""

    road: Mapping[str, Any]          # the full [road] table
    road_swept: Mapping[str, Any]    # the swept keys only
    faults: tuple[Mapping[str, Any], ...]
    fault_label: tuple[str, float, float] | None    # (actuator, efficiency, time)
    physics: Mapping[str, Any]       # the full [physics] table


@dataclass(frozen=True)
class ControllerEntry:
    name: str
    kind: str                  # passive or artifact
    path: str | None = None    # absolute artifact path


@dataclass
class Campaign:
    name: str
    file: str | None
    description: str
    base: dict                 # scenario data, paths absolute, uncertainty removed
    model: str
    controllers: list[ControllerEntry]
    points: list[Point]
    parameters: tuple[str, ...]
    variants: list[Variant]
    road_keys: tuple[str, ...]
    seed: int
    notes: list[str] = field(default_factory=list)
    worst_logs: int = 0
    worst_by: str = "peak_body_acceleration"
    passive_variants: list[Variant] | None = None   # None: the passive runs every variant

    def variants_for(self, ctl: ControllerEntry) -> list[Variant]:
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
    from .scenario import parse_scenario   # noqa: the scenario validates the base

    top = Table(data, "", file)
    base_dir = Path(file).resolve().parent if file else Path.cwd()
    description = top.get("description", str, "")
    seed = top.get("seed", int, 0)
    if seed < 0:
        raise top.error("seed", f"must be >= 0, got {seed}")
    base, base_file = _base(top, base_dir, file)
    model = base["model"]["name"]
    try:
        scenario = parse_scenario({**base, "controller": {**base["controller"], "kind": "passive"}}, name, base_file)
    except SuspensionSimError as exc:
        raise SuspensionSimError(exc.message, file=exc.file or file, key=exc.key) from None
    uncertainty = dict(base["model"].pop("uncertainty", {}) or {})

    raw_ctl = top.get("controllers", list, [])
    if not all(isinstance(c, str) for c in raw_ctl):
        raise top.error("controllers", "must be a list of strings (artifact or spec paths, \"passive\", \"lqr\")")
    baselines = top.get("baselines", bool, True)
    notes: list[str] = []
    controllers = _controllers(raw_ctl, baselines, model, base_dir, file, synth_dir, notes)
    if not controllers:
        raise top.error("controllers", "empty sweep: no controller")

    points_tab = top.table("points")
    points, params = _points(points_tab, model, scenario.parameters, uncertainty, controllers, seed, file)
    roads_tab = top.table("roads")
    faults_tab = top.table("faults")
    physics_tab = top.table("physics")
    variants, road_keys = _variants(base, roads_tab, faults_tab, physics_tab, file)
    worst_logs = top.get("worst_logs", int, 0)
    worst_by = top.get("worst_by", str, "peak_body_acceleration", choices=WORST_METRICS)
    top.done()
    for v in variants:   # validate every road, fault and physics combination before running any
        data_v = _scenario_data(base, v, PASSIVE)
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
    c = Campaign(name, file, description, base, model, controllers, points, params, variants,
                 road_keys, seed, notes, worst_logs, worst_by, passive_variants)
    check_worst(c, worst_logs, key="worst_logs")
    return c


PASSIVE = ControllerEntry("passive", "passive")


def check_worst(c: Campaign, n: int, key: str = "worst_logs") -> None:
    """Raise the one-line error for a worst-log count ``n`` that cannot be honoured."""
    file = c.file if key == "worst_logs" else None   # a command-line flag is not in the file
    if n < 0:
        raise SuspensionSimError(f"must be >= 0, got {n}", file=file, key=key)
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
    from .scenario import parse_scenario

    if not any(f.get("static", False) for f in v.faults):
        return False   # a derated command of 0 is 0: only the static force could change
    s = parse_scenario(_scenario_data(base, v, PASSIVE), name, base_file)
    models = [_compiled(s.model, tuple(sorted(p.values.items())), s.physics) for p in points]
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
    if top.has("scenario"):
        path = (base_dir / top.get("scenario", str)).resolve()
        data = load_toml(path)
        data.pop("description", None)
        for k, v in inline.items():   # inline tables override the base scenario's, key by key
            if k == "fault" or not isinstance(v, Mapping):
                data[k] = copy.deepcopy(v)
            else:
                data[k] = {**(data.get(k) or {}), **copy.deepcopy(v)}
        sdir = path.parent
        sfile = str(path)
    else:
        if "model" not in inline:
            raise top.error("scenario", "missing: a base scenario path or inline [model], [road], [timing] tables")
        data = copy.deepcopy(inline)
        sdir, sfile = base_dir, file
    ctl = dict(data.get("controller") or {})
    ctl.pop("kind", None)
    ctl.pop("path", None)
    ctl.pop("damping", None)
    data["controller"] = ctl
    road = dict(data.get("road") or {"kind": "none"})
    if road.get("kind") == "csv" and "path" in road:
        road["path"] = str((sdir / road["path"]).resolve())
    data["road"] = road
    data.setdefault("timing", {})
    data["model"] = dict(data["model"])
    return data, sfile


def _controllers(raw, baselines, model, base_dir, file, synth_dir, notes) -> list[ControllerEntry]:
    from .artifact import load_artifact

    entries: list[ControllerEntry] = []
    wanted = list(raw)
    if baselines:
        wanted += [b for b in ("passive", "lqr") if b not in wanted]
    lqr = REPO_CONTROLLERS / f"{model.replace('-', '_')}_lqr.json"
    for i, c in enumerate(wanted):
        key = f"controllers[{i}]" if i < len(raw) else "baselines"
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
        if path.suffix == ".toml":
            path = _synthesize(path, synth_dir)
        art = load_artifact(path)
        if art.plant != model:
            raise SuspensionSimError(f"artifact is for plant {art.plant!r}, the campaign's model is {model!r}",
                                     file=str(path), key=key)
        name = art.name if art.name else path.stem
        if any(e.name == name for e in entries):
            continue
        entries.append(ControllerEntry(name, "artifact", str(path)))
    return entries


def _synthesize(spec_path: Path, synth_dir: Path | None) -> Path:
    from .design import run_design
    from .spec import load_spec
    import tempfile

    out_dir = Path(synth_dir) if synth_dir else Path(tempfile.mkdtemp(prefix="campaign-synth-"))
    out = out_dir / f"{spec_path.stem}.json"
    if not out.is_file() or out.stat().st_mtime < spec_path.stat().st_mtime:
        run_design(load_spec(spec_path)).save(out)
    return out


def _number_list(t: Table, key: str, default, minimum=None) -> list[float]:
    value = t.get(key, (list, float), default)
    values = value if isinstance(value, list) else [value]
    if not values:
        raise t.error(key, "empty sweep")
    out = []
    for v in values:
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise t.error(key, f"must be numbers, got {v!r}")
        if minimum is not None and not v > minimum:
            raise t.error(key, f"must be > {minimum:g}, got {v!r}")
        out.append(float(v))
    return out


def _points(t: Table, model, overrides, uncertainty, controllers, seed, file):
    from .artifact import load_artifact
    from .plants import nominal_values
    from .uncertainty import polytope

    nominal = nominal_values(model, overrides)
    spec = t.raw("uncertainty", None)
    if spec is not None and not isinstance(spec, Mapping):
        raise t.error("uncertainty", "must be a table {parameter = half-range or [low, high]}")
    spec = dict(spec) if spec is not None else uncertainty
    if not spec:
        arts = [c for c in controllers if c.kind == "artifact"]
        spec = dict(load_artifact(arts[0].path).uncertainty) if arts else {}
    try:
        box = polytope(model, nominal, spec, "points.uncertainty")
    except SuspensionSimError as exc:
        raise SuspensionSimError(exc.message, file=file, key=exc.key) from None
    want_nominal = t.get("nominal", bool, True)
    want_vertices = t.get("vertices", bool, True)
    interior = t.get("interior", int, 0)
    if interior < 0:
        raise t.error("interior", f"must be >= 0, got {interior}")
    scale = _number_list(t, "scale", [], minimum=0.0) if t.has("scale") else []
    beyond_tab = t.table("beyond")
    beyond = {}
    for p in list(beyond_tab.data):
        if p not in nominal:
            raise beyond_tab.error(p, f"unknown parameter {p!r} for model {model!r}")
        beyond[p] = _number_list(beyond_tab, p, None, minimum=0.0)
    beyond_tab.done()
    t.done()
    names = list(box.names) + [p for p in beyond if p not in box.names]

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
            points.append(Point(f"scale {s:g} vertex {i + 1} ({label(v)})", "scaled", v, dist(v)))
    for p, factors in beyond.items():
        for f in factors:
            v = dict(nominal)
            v[p] = nominal[p] * f
            points.append(Point(f"beyond {p} x{f:g} ({label(v)})", "beyond", v, dist(v)))
    if not points:
        raise SuspensionSimError("empty sweep: no parameter point (nominal, vertices, interior, scale, beyond)",
                                 file=file, key="points")
    return _distinct(points), tuple(names)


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
        levels = _number_list(faults, "efficiency", [0.0])
        times = _number_list(faults, "time", [0.0])
        static = faults.get("static", bool, False)
        include_none = faults.get("include_none", bool, False)
        fault_variants = [((), None)] if include_none else []
        from .plants import get_model
        names = get_model(base["model"]["name"]).actuators
        for a, e, tt in itertools.product(actuators, levels, times):
            if a != "all" and a not in names:
                raise faults.error("actuator", f"unknown actuator {a!r}; this model has {', '.join(names)}")
            targets = names if a == "all" else (a,)
            fl = tuple({"actuator": n, "time": tt, "efficiency": e, "static": static} for n in targets)
            fault_variants.append((fl, (a, e, tt)))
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
            if k not in PHYSICS_SWITCHES:
                raise physics.error(k, f"only {', '.join(PHYSICS_SWITCHES)} can be swept")
            swept_p[k] = v
        else:
            fixed_p[k] = v
    physics.done()
    phys_variants = [{**phys_base, **fixed_p, **dict(zip(swept_p, c))} for c in itertools.product(*swept_p.values())]
    variants = [Variant(r, rs, f, fl, p) for (r, rs), (f, fl), p in
                itertools.product(road_variants, fault_variants, phys_variants)]
    return variants, road_keys


def _scenario_data(base: dict, v: Variant, c: ControllerEntry) -> dict:
    data = copy.deepcopy({k: val for k, val in base.items() if k != "fault"})
    data["road"] = dict(v.road)
    data["physics"] = dict(v.physics)
    if v.faults:
        data["fault"] = [dict(f) for f in v.faults]
    ctl = dict(base.get("controller") or {})
    ctl["kind"] = c.kind
    if c.kind == "passive":   # the passive suspension: the thesis's springs and dampers, no force
        data["model"] = {**data["model"], "variant": "passive"}
    if c.kind == "artifact":
        ctl["path"] = c.path
    data["controller"] = ctl
    return data


# ---------------------------------------------------------------- jobs

def _hash(obj) -> str:
    return hashlib.sha1(json.dumps(obj, sort_keys=True, default=str).encode()).hexdigest()[:16]


def _file_hash(path: str | None) -> str:
    return hashlib.sha1(Path(path).read_bytes()).hexdigest()[:16] if path else ""


def jobs(c: Campaign) -> list[dict]:
    """One picklable job per batch: (controller, variant) over every point."""
    return [make_job(c, ctl, v) for ctl in c.controllers for v in c.variants_for(ctl)]


def make_job(c: Campaign, ctl: ControllerEntry, v: Variant) -> dict:
    """The job of controller ``ctl`` on variant ``v`` (any variant: tests run folded passive cases too)."""
    ctl_id = {"name": ctl.name, "kind": ctl.kind, "artifact": _file_hash(ctl.path)}
    data = _scenario_data(c.base, v, ctl)
    batch = _hash({"controller": ctl_id, "scenario": {k: val for k, val in data.items() if k != "controller"},
                   "loop": data["controller"] | {"path": None}})
    keys = [_hash({"batch": batch, "values": p.values}) for p in c.points]
    return {
        "batch": batch, "keys": keys, "data": data, "file": c.file, "name": c.name,
        "controller": ctl.name, "points": [(p.label, p.kind, dict(p.values), p.distance) for p in c.points],
        "parameters": list(c.parameters), "road_keys": list(c.road_keys),
        "road_swept": dict(v.road_swept), "fault_label": v.fault_label,
        "physics": {k: v.physics.get(k, True) for k in PHYSICS_SWITCHES},
        "threads": 1,
        # the artifact itself travels with the job: Dask workers need no shared file system
        "artifact": json.loads(Path(ctl.path).read_text()) if ctl.path else None,
    }


def run_job(job: dict) -> list[dict]:
    """Run one batch; return its rows.  Runs in any process (local pool or Dask worker)."""
    global SIMULATIONS_RUN
    from .artifact import from_json
    from .controllers import from_artifact
    from .runner import run_batch
    from .scenario import _make_controller, _wheels_and_road, parse_scenario

    s = parse_scenario(job["data"], job["name"], job["file"])
    models = [_compiled(s.model, tuple(sorted(values.items())), s.physics) for _, _, values, _ in job["points"]]
    _, road = _wheels_and_road(s)
    N = int(round(s.loop.duration / s.loop.control_step))
    heights = np.asarray(road.heights(np.arange(N + 1) * s.loop.control_step), float)
    if job.get("artifact") is not None:
        artifact = from_json(job["artifact"], job["data"]["controller"].get("path"))
        controller = from_artifact(artifact, s.model, models[0].states, models[0].actuators,
                                   file=job["data"]["controller"].get("path"))
    else:
        controller, artifact = _make_controller(s, models[0])
    labels = [p[0] for p in job["points"]]
    tr = run_batch(models, heights, controller, s.loop, s.actuator, labels=labels, threads=job.get("threads"),
                   engine=job.get("engine", "auto"))
    if tr.interrupted:    # Ctrl-C: the batch is not finished, so it must not be recorded as such
        raise KeyboardInterrupt
    SIMULATIONS_RUN += len(models)
    return job_rows(job, s, road, artifact, models, tr)


def job_rows(job: dict, s, road, artifact, models, tr) -> list[dict]:
    """The results rows of ``job``'s simulations ``tr`` (one per point of the job).

    Parameters
    ----------
    job : dict
        The job (its points, keys and labels name the rows).
    s : Scenario
        The batch's scenario (model, road table for the step scale).
    road : Road
    artifact : Artifact or None
    models : list of CompiledModel
        One per point.
    tr : Trajectories
    """
    from . import iso2631, metrics
    from .model import probes

    dt = tr.control_step
    pr = [probes(m) for m in models]
    table = metrics.compute(tr, pr)
    acc = np.diff(tr.qvel[:, :, pr[0].heave_dof], axis=1) / dt
    costs = _costs(s, artifact, tr, pr, [p[2] for p in job["points"]])
    rows = []
    for i, (m, (label, kind, values, distance)) in enumerate(zip(table, job["points"])):
        n = acc.shape[1] if m.ok else max(1, int(round(tr.status[i].stopped_at / dt)))
        finite = np.all(np.isfinite(acc[i, :n]))
        wk = iso2631.weighted_rms(acc[i, :n], dt) if finite else float("nan")
        measured, energy = costs[i]
        bound = artifact.bound if artifact is not None else float("nan")
        held = "" if not math.isfinite(measured) else bool(m.ok and measured <= bound)
        fl = job["fault_label"]
        row = {"job": job["keys"][i], "batch": job["batch"], "controller": job["controller"], "point": label,
               "point_kind": kind, "distance": distance, "road": road.describe().get("kind", ""),
               "fault_actuator": fl[0] if fl else "", "fault_efficiency": fl[1] if fl else 1.0,
               "fault_time": fl[2] if fl else "", **job["physics"], "stable": m.ok, "status": m.status}
        for f in METRIC_FIELDS:
            row[f] = getattr(m, f)
        row.update({"iso_wk_rms": wk, "bound": bound,
                    "guaranteed": bool(artifact.guaranteed_over_polytope) if artifact is not None else "",
                    "measured_cost": measured, "cost_energy": energy, "bound_held": held})
        for p in job["parameters"]:
            row[f"param_{p}"] = values[p]
        for k in job["road_keys"]:
            row[f"road_{k}"] = job["road_swept"][k]
        rows.append(row)
    return rows


@functools.lru_cache(maxsize=1024)
def _compiled(model: str, values: tuple, physics):
    """Compiled models, kept per process: every batch of a campaign runs the same points."""
    from .model import compile_model

    return compile_model(model, dict(values), physics)


def _costs(s, artifact, tr, pr, values) -> list[tuple[float, float]]:
    """``(measured_cost, cost_energy)`` per simulation; see the module docstring."""
    nan = float("nan")
    if artifact is None:
        return [(nan, nan)] * tr.nsim
    from .plants import get_model

    pm = get_model(s.model)
    dt = tr.control_step
    E = np.array(artifact.change_of_variables, float) if artifact.change_of_variables is not None else None
    scale = _step_scale(s, artifact, pm) if E is not None else None
    out = []
    for i in range(tr.nsim):
        if not tr.status[i].ok:
            out.append((nan, nan))
            continue
        C, D, _ = pm.performance(values[i], artifact.weights)
        x = tr.x[i][:-1]
        if E is not None:
            x = x - tr.road @ E.T
        u = tr.strut_force[i] - pr[i].strut_static[None]
        if C.shape[1] != x.shape[1]:
            out.append((nan, nan))
            continue
        z = x @ C.T + u @ D.T
        energy = float(np.sum(z ** 2) * dt)
        out.append((math.sqrt(energy) / scale if scale else nan, energy))
    return out


def _step_scale(s, artifact, pm) -> float | None:
    if artifact.disturbance != "step" or s.road_table.get("kind") != "step" or s.road_table.get("delay_rear"):
        return None
    step = np.asarray((artifact.spec.get("design") or {}).get("step") or pm.step, float)
    amp = np.broadcast_to(np.asarray(s.road_table.get("amplitude"), float), step.shape)
    a = float(amp[0] / step[0])
    return a if a > 0 and np.allclose(amp, a * step) else None


# ---------------------------------------------------------------- running

@dataclass
class Outcome:
    directory: Path
    rows: list[dict]
    ran: int            # simulations run now
    skipped: int        # simulations found finished
    summaries: dict
    seconds: float
    worst: list[dict] = field(default_factory=list)   # the worst-run logs (see write_worst_logs)


def run_campaign(c: Campaign, out_dir: str | Path, scheduler: str | None = None, workers: int | None = None,
                 progress: Callable[[int, int, float], None] | None = None, plots: bool = True,
                 say: Callable[[str], None] = lambda msg: None, worst: int | None = None,
                 engine: str = "auto") -> Outcome:
    """Run every batch of ``c`` not yet in ``out_dir/results.csv``; write results, summaries and plots.

    ``worst`` (default the campaign's ``worst_logs``): log each controller's that many worst runs
    into ``out_dir/worst/`` (:func:`write_worst_logs`).  ``engine``: the runner's
    (:func:`~suspension_sim.runner.run_batch`); it does not enter the job keys, since both engines give
    the same rows up to rounding.
    """
    n_worst = c.worst_logs if worst is None else worst
    check_worst(c, n_worst, key="worst_logs" if worst is None else "--worst")
    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise SuspensionSimError(f"cannot create ({exc.strerror})", file=str(out)) from None
    csv_path = out / "results.csv"
    header = list(COLUMNS) + [f"param_{p}" for p in c.parameters] + [f"road_{k}" for k in c.road_keys]
    done = _read_done(csv_path, header)
    all_jobs = [dict(j, engine=engine) for j in jobs(c)]
    todo = [j for j in all_jobs if not all(k in done for k in j["keys"])]
    skipped = sum(len(j["keys"]) for j in all_jobs) - sum(len(j["keys"]) for j in todo)
    if skipped:
        say(f"resuming: {skipped} finished simulation(s) in {csv_path}, {sum(len(j['keys']) for j in todo)} to run")
    workers = workers or (os.cpu_count() or 1)
    total = sum(len(j["keys"]) for j in all_jobs)
    start = time.perf_counter()
    count = [skipped]

    def finished(rows):
        _append(csv_path, header, rows)
        for r in rows:
            done[r["job"]] = r
        count[0] += len(rows)
        if progress is not None:
            progress(count[0], total, time.perf_counter() - start)

    if progress is not None:
        progress(count[0], total, 0.0)
    if todo:
        if scheduler:
            _run_dask(todo, scheduler, finished)
        elif workers > 1 and len(todo) > 1:
            _run_pool(todo, workers, finished)
        else:
            for j in todo:
                j = dict(j, threads=workers)
                finished(run_job(j))
    seconds = time.perf_counter() - start
    _write_all(csv_path, header, [done[k] for j in all_jobs for k in j["keys"]])
    back = _read_done(csv_path, header)   # every row as the file holds it: one type per column
    rows = [back[k] for j in all_jobs for k in j["keys"]]
    summaries = summarize(rows, c)
    (out / "summary.json").write_text(json.dumps(summaries, indent=1, default=_json) + "\n")
    (out / "summary.txt").write_text(format_summary(summaries, c) + "\n")
    if plots:
        make_plots(rows, c, out / "plots")
    logs = write_worst_logs(c, all_jobs, rows, out / "worst", n_worst, say) if n_worst else []
    return Outcome(out, rows, count[0] - skipped, skipped, summaries, seconds, logs)


def _run_pool(todo, workers, finished) -> None:
    import concurrent.futures as cf
    import multiprocessing

    ctx = multiprocessing.get_context("forkserver")
    # workers fork from a server that has imported these once (scipy.signal alone takes seconds)
    ctx.set_forkserver_preload(["suspension_sim.campaign", "suspension_sim.iso2631", "suspension_sim.scenario",
                                "suspension_sim.metrics", "mujoco"])
    with cf.ProcessPoolExecutor(max_workers=workers, mp_context=ctx) as pool:
        futures = [pool.submit(run_job, j) for j in todo]
        try:
            for f in cf.as_completed(futures):
                finished(f.result())
        except KeyboardInterrupt:
            for f in futures:
                f.cancel()
            raise


def _run_dask(todo, scheduler, finished) -> None:
    try:
        from distributed import Client, as_completed
    except ImportError:
        raise SuspensionSimError("--scheduler needs Dask: pip install 'suspension-sim[campaign]'") from None
    try:
        client = Client(scheduler, timeout="5s")
    except (OSError, TimeoutError, ValueError) as exc:
        raise SuspensionSimError(f"cannot reach the Dask scheduler at {scheduler} "
                                 f"({str(exc).splitlines()[0] if str(exc) else type(exc).__name__})") from None
    try:
        futures = client.map(run_job, todo, pure=False)
        for f in as_completed(futures):
            finished(f.result())
    finally:
        client.close()


def _read_done(path: Path, header: list[str]) -> dict[str, dict]:
    """Rows already in ``path`` (with the same columns), by job key; a torn last line is dropped."""
    if not path.is_file():
        return {}
    with path.open(newline="") as f:
        reader = csv.reader(f)
        head = next(reader, None)
        if head != header:
            raise SuspensionSimError("has other columns than this campaign's: use another output directory",
                                     file=str(path))
        rows = {}
        for rec in reader:
            if len(rec) == len(header):
                row = dict(zip(header, rec))
                rows[row["job"]] = _typed(row)
    return rows


def _typed(row: dict) -> dict:
    out = {}
    for k, v in row.items():
        if v in ("True", "False"):
            out[k] = v == "True"
        else:
            try:
                out[k] = float(v) if k not in ("job", "batch") else v
            except ValueError:
                out[k] = v
    return out


def _append(path: Path, header: list[str], rows: list[dict]) -> None:
    new = not path.is_file()
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=header, lineterminator="\n")
    if new:
        w.writeheader()
    for r in rows:
        w.writerow({k: _cell(r.get(k, "")) for k in header})
    with path.open("a", newline="") as f:
        f.write(buf.getvalue())
        f.flush()
        os.fsync(f.fileno())


def _write_all(path: Path, header: list[str], rows: list[dict]) -> None:
    tmp = path.with_suffix(".csv.tmp")
    with tmp.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=header, lineterminator="\n")
        w.writeheader()
        for r in rows:
            w.writerow({k: _cell(r.get(k, "")) for k in header})
    os.replace(tmp, path)


def _cell(v):
    if isinstance(v, float):
        return repr(v) if math.isfinite(v) else ("" if math.isnan(v) else str(v))
    if v is None:
        return ""
    return v


def _json(o):
    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    return str(o)


# ---------------------------------------------------------------- worst-run logs

INDEX_COLUMNS = ("controller", "rank", "file", "job", "point", "road", "fault_actuator", "fault_efficiency",
                 "fault_time", "unilateral_tyre", "travel_limits", "stable", "status", "by", "value",
                 "reproduced", "max_relative_difference", "difference")


def worst_rows(rows: list[dict], c: Campaign, n: int, by: str | None = None) -> dict[str, list[dict]]:
    """Per controller, its ``n`` worst rows, worst first.

    Diverged or stopped runs (``stable`` not true) first, then by ``by`` (default the campaign's
    ``worst_by``) descending; a row without a value of ``by`` ranks after those with one.  Ties (and
    rows without ``by``) go by peak body acceleration descending, then by their order in ``rows``.
    """
    by = by or c.worst_by

    def rank(item):
        i, r = item
        v, acc = _num(r[by]), _num(r["peak_body_acceleration"])
        return (r["stable"] is True, math.isnan(v), 0.0 if math.isnan(v) else -v,
                0.0 if math.isnan(acc) else -acc, i)

    out = {}
    for ctl in c.controllers:
        mine = [(i, r) for i, r in enumerate(rows) if r["controller"] == ctl.name]
        out[ctl.name] = [r for _, r in sorted(mine, key=rank)[:n]]
    return out


def write_worst_logs(c: Campaign, all_jobs: list[dict], rows: list[dict], directory: Path, n: int,
                     say: Callable[[str], None] = lambda msg: None) -> list[dict]:
    """Re-run each controller's ``n`` worst runs, log each to ``directory``, and check it against its row.

    A log already in ``directory`` is kept (its logged metrics are checked instead).  Writes
    ``directory/index.csv`` (:data:`INDEX_COLUMNS`) and returns its rows, plus ``resumed`` per log.
    """
    from .log import slug

    try:
        directory.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise SuspensionSimError(f"cannot create ({exc.strerror})", file=str(directory)) from None
    where = {k: (j, i) for j in all_jobs for i, k in enumerate(j["keys"])}
    picks = worst_rows(rows, c, n)
    total = sum(len(v) for v in picks.values())
    entries: list[dict] = []
    for name, chosen in picks.items():
        for rank, row in enumerate(chosen, 1):
            j, i = where[row["job"]]
            path = directory / f"{slug(name)}_{row['job']}.mcap"
            entry = _worst_log(c, j, i, row, rank, path)
            entries.append(entry)
            verdict = ("reproduces its row" if entry["reproduced"] else
                       f"DOES NOT reproduce its row ({entry['difference']})")
            say(f"worst logs: {len(entries)}/{total} {name} #{rank} ({_rank_text(row, c.worst_by)}) "
                f"{row['point']}: {'kept' if entry['resumed'] else 'wrote'} {path}, {verdict}")
    _write_all(directory / "index.csv", list(INDEX_COLUMNS), entries)
    return entries


def _rank_text(row: dict, by: str) -> str:
    what = f"{by} {_num(row[by]):.4g}"
    return what if row["stable"] is True else f"{row['status']}; {what}"   # the status says diverged/stopped


def _worst_log(c: Campaign, j: dict, i: int, row: dict, rank: int, path: Path) -> dict:
    """Write (or keep) the log of simulation ``i`` of job ``j``; its index entry."""
    from .log import write_run

    entry = {k: row.get(k, "") for k in INDEX_COLUMNS if k in row}
    entry.update(controller=row["controller"], rank=rank, file=path.name, by=c.worst_by, value=row[c.worst_by])
    logged = _logged_row(path)
    if logged is None:
        scenario, run, tr, table, logged = rerun(c, j, i, f"worst run #{rank} of controller {row['controller']} "
                                                             f"(by {c.worst_by}, diverged first)")
        partial = path.with_suffix(".mcap.partial")   # never leave a torn log where a finished one goes
        write_run(partial, scenario, run, tr, table)
        os.replace(partial, path)
        entry["resumed"] = False
    else:
        entry["resumed"] = True
    bad, rel = row_difference(row, logged)
    entry.update(reproduced=bad is None, max_relative_difference=rel,
                 difference="" if bad is None else f"{bad}: row {row[bad]!r}, re-run {logged[bad]!r}")
    return entry


def _logged_row(path: Path) -> dict | None:
    """The metrics a finished worst-run log holds, as row fields; None if there is none to keep."""
    from .log import read_log

    if not path.is_file():
        return None
    try:
        log = read_log(path, signals=False)
    except SuspensionSimError:   # unreadable (e.g. from an older format): write it again
        return None
    metrics_ = list(log.metrics.values())
    if len(metrics_) != 1:
        return None
    m = metrics_[0]
    return {"stable": m["ok"], "status": m["status"], **{f: m[f] for f in METRIC_FIELDS}}


def point_scenario(c: Campaign, j: dict, i: int, why: str = "") -> dict:
    """Simulation ``i`` of job ``j`` as scenario data: the point's values as ``[model.parameters]``,
    no polytope, so the scenario's one simulation (``nominal``) is that run."""
    label, _, values, _ = j["points"][i]
    data = copy.deepcopy(j["data"])
    data["model"] = {**data["model"], "parameters": dict(values)}
    fl = j["fault_label"]
    fault = f"fault {fl[0]} at {fl[1]:g} from {fl[2]:g} s" if fl else "no fault case"
    road = ", ".join(f"{k}={v}" for k, v in j["road_swept"].items()) or "the base road"
    data["description"] = (f"campaign {c.name}: {why + ': ' if why else ''}controller {j['controller']}, "
                           f"point {label}, {road}, {fault}, physics {j['physics']}; results.csv job "
                           f"{j['keys'][i]}")
    return data


def rerun(c: Campaign, j: dict, i: int, why: str = ""):
    """Re-simulate run ``i`` of job ``j`` alone, through the ``suspension-sim run`` path.

    Returns
    -------
    scenario, run, trajectories, metrics, row
        What :func:`~suspension_sim.log.write_run` takes, and the run's results row.
    """
    from . import metrics
    from .log import slug
    from .model import probes
    from .runner import run_batch
    from .scenario import build_run, parse_scenario

    name = slug(f"{c.name} {j['controller']} {j['keys'][i]}")
    s = parse_scenario(point_scenario(c, j, i, why), name, None)
    r = build_run(s)
    tr = run_batch(r.models, r.heights, r.controller, s.loop, s.actuator, labels=r.labels, threads=1,
                   engine=j.get("engine", "auto"))
    if tr.interrupted:   # Ctrl-C: no half log
        raise KeyboardInterrupt
    table = metrics.compute(tr, [probes(m) for m in r.models])
    single = dict(j, keys=[j["keys"][i]], points=[j["points"][i]])
    return s, r, tr, table, job_rows(single, s, r.road, r.artifact, r.models, tr)[0]


def row_difference(row: dict, other: dict) -> tuple[str | None, float]:
    """The first field where ``other`` does not reproduce ``row`` (None if it does), and the largest
    relative difference of the numeric fields both have.

    :data:`EXACT_FIELDS` must be equal; :data:`REPRODUCED_FIELDS` within ``REPRODUCE_ATOL +
    REPRODUCE_RTOL * max(|a|, |b|)`` (NaN equals NaN, an infinity only itself).
    """
    first, worst = None, 0.0
    for f in EXACT_FIELDS:
        if f in other and _exact(row.get(f)) != _exact(other[f]) and first is None:
            first = f
    for f in REPRODUCED_FIELDS:
        if f not in other:
            continue
        a, b = _num(row.get(f)), _num(other[f])
        if (math.isnan(a) and math.isnan(b)) or a == b:
            continue
        diff = abs(a - b)
        scale = max(abs(a), abs(b))
        worst = max(worst, diff / scale if scale else math.inf)
        if not diff <= REPRODUCE_ATOL + REPRODUCE_RTOL * scale and first is None:
            first = f
    return first, worst


def _exact(v):
    """Empty, None and NaN are one value (a CSV cell reads them all back as empty)."""
    if v is None or v == "" or (isinstance(v, float) and math.isnan(v)):
        return ""
    return v


# ---------------------------------------------------------------- summaries

def _num(v) -> float:
    try:
        return float(v)
    except (TypeError, ValueError):
        return float("nan")


def summarize(rows: list[dict], c: Campaign) -> dict:
    """Per controller: worst case and percentiles of each metric, the bound, stability margin."""
    out = {}
    for ctl in c.controllers:
        rs = [r for r in rows if r["controller"] == ctl.name]
        stable = [r for r in rs if r["stable"] is True]
        s: dict[str, Any] = {"runs": len(rs), "diverged": len(rs) - len(stable)}
        for mname in SUMMARY_METRICS:
            vals = np.array([_num(r[mname]) for r in stable])
            vals = vals[np.isfinite(vals)]
            if vals.size:
                worst = max(stable, key=lambda r: _num(r[mname]) if math.isfinite(_num(r[mname])) else -np.inf)
                s[mname] = {"worst": float(vals.max()), "p50": float(np.percentile(vals, 50)),
                            "p95": float(np.percentile(vals, 95)), "worst_point": worst["point"]}
        held = [r["bound_held"] for r in rs if isinstance(r["bound_held"], bool)]
        s["bound"] = next((_num(r["bound"]) for r in rs if math.isfinite(_num(r["bound"]))), None)
        s["bound_checked_runs"] = len(held)
        s["bound_held_fraction"] = (sum(held) / len(held)) if held else None
        violated = [_num(r["distance"]) for r in rs if r["bound_held"] is False]
        s["first_bound_violation_distance"] = min(violated) if violated else None
        bad = [_num(r["distance"]) for r in rs if r["stable"] is not True]
        s["first_unstable_distance"] = min(bad) if bad else None
        good = [_num(r["distance"]) for r in stable if not bad or _num(r["distance"]) < min(bad)]
        s["max_stable_distance_before"] = max(good) if good else None
        out[ctl.name] = s
    return out


def format_summary(summaries: dict, c: Campaign) -> str:
    folded = ("" if c.passive_variants is None or len(c.passive_variants) == len(c.variants) else
              f" (the passive: {len(c.passive_variants)} case(s), see the note)")
    lines = [f"campaign {c.name}: {c.model}, {len(c.controllers)} controller(s) x {len(c.variants)} case(s) "
             f"x {len(c.points)} point(s) = {c.n_simulations} simulations{folded}"]
    lines += [f"note: {n}" for n in c.notes]
    short = {"peak_body_acceleration": "acc pk", "rms_body_acceleration": "acc rms", "iso_wk_rms": "Wk rms",
             "peak_travel": "travel", "dynamic_load_ratio": "DLR", "lift_off_time": "lift-off",
             "peak_actuator_force": "F pk", "saturation_time": "sat", "measured_cost": "cost"}
    w = max(10, *(len(n) for n in summaries))
    lines.append(f"{'controller':<{w}} {'runs':>5} {'div':>4} " + " ".join(f"{short[m]:>17}" for m in SUMMARY_METRICS)
                 + "   bound held                 unstable at")
    lines.append(f"{'':<{w}} {'':>5} {'':>4} " + " ".join(f"{'worst / p95':>17}" for _ in SUMMARY_METRICS))
    for name, s in summaries.items():
        cells = []
        for m in SUMMARY_METRICS:
            v = s.get(m)
            cells.append(f"{v['worst']:8.4g}/{v['p95']:<8.4g}" if v else f"{'-':>17}")
        held = "-" if s["bound_held_fraction"] is None else f"{s['bound_held_fraction'] * 100:.0f}% of {s['bound_checked_runs']}"
        if s["first_bound_violation_distance"] is not None:
            held += f" (fails at {s['first_bound_violation_distance'] * 100:.0f}%)"
        unstable = "never" if s["first_unstable_distance"] is None else f"{s['first_unstable_distance'] * 100:.0f}%"
        lines.append(f"{name:<{w}} {s['runs']:>5} {s['diverged']:>4} " + " ".join(cells) + f"   {held:<26} {unstable:>11}")
    lines.append("units: m/s^2, m, N, s; cost = sqrt(int z'z)/a (step designs); fails at / unstable at = "
                 "smallest relative parameter deviation max|v/nominal - 1| of a run over the bound / diverged")
    return "\n".join(lines)


# ---------------------------------------------------------------- plots

PLOT_METRICS = ("iso_wk_rms", "peak_travel", "dynamic_load_ratio", "peak_actuator_force", "measured_cost")


def make_plots(rows: list[dict], c: Campaign, directory: Path) -> list[Path]:
    """Metric against each parameter, bound against measured cost, pass/fail over two parameters."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    directory.mkdir(parents=True, exist_ok=True)
    written = []
    names = [ctl.name for ctl in c.controllers]
    colors = {n: plt.cm.tab10(i % 10) for i, n in enumerate(names)}
    metrics_ = [m for m in PLOT_METRICS if any(math.isfinite(_num(r[m])) for r in rows)]
    for p in c.parameters:
        fig, axes = plt.subplots(1, len(metrics_), figsize=(3.6 * len(metrics_), 3.2), squeeze=False)
        for ax, m in zip(axes[0], metrics_):
            for n in names:
                rs = [r for r in rows if r["controller"] == n]
                ok = [r for r in rs if r["stable"] is True]
                ax.scatter([_num(r[f"param_{p}"]) for r in ok], [_num(r[m]) for r in ok], s=10,
                           color=colors[n], label=n)
                bad = [r for r in rs if r["stable"] is not True]
                if bad:
                    ax.scatter([_num(r[f"param_{p}"]) for r in bad], [0.0] * len(bad), marker="x",
                               color=colors[n])
            ax.set_xlabel(p)
            ax.set_title(m, fontsize=9)
        axes[0][0].legend(fontsize=7)
        fig.tight_layout()
        written.append(_save(fig, directory / f"metric_vs_{p}.png", plt))
    measured = [r for r in rows if math.isfinite(_num(r["measured_cost"])) and math.isfinite(_num(r["bound"]))]
    if measured:
        fig, ax = plt.subplots(figsize=(5, 4))
        for n in names:
            rs = [r for r in measured if r["controller"] == n]
            if rs:
                ax.scatter([_num(r["bound"]) for r in rs], [_num(r["measured_cost"]) for r in rs], s=12,
                           color=colors[n], label=n)
        top = max(max(_num(r["bound"]), _num(r["measured_cost"])) for r in measured)
        ax.plot([0, top], [0, top], "k--", lw=0.8, label="measured = bound")
        ax.set_xlabel("LMI bound")
        ax.set_ylabel("measured cost sqrt(int z'z)/a")
        ax.legend(fontsize=7)
        fig.tight_layout()
        written.append(_save(fig, directory / "bound_vs_measured.png", plt))
    if len(c.parameters) >= 2:
        p, q = c.parameters[:2]
        fig, axes = plt.subplots(1, len(names), figsize=(3.4 * len(names), 3.2), squeeze=False)
        for ax, n in zip(axes[0], names):
            rs = [r for r in rows if r["controller"] == n]
            for r in rs:
                if r["stable"] is not True:
                    style = dict(marker="x", color="red")
                elif r["bound_held"] is False:
                    style = dict(marker="s", color="orange")
                else:
                    style = dict(marker="o", color="green")
                ax.scatter(_num(r[f"param_{p}"]), _num(r[f"param_{q}"]), s=14, **style)
            ax.set_xlabel(p)
            ax.set_ylabel(q)
            ax.set_title(n, fontsize=9)
        fig.suptitle("pass (green o), bound exceeded (orange s), diverged (red x)", fontsize=9)
        fig.tight_layout()
        written.append(_save(fig, directory / f"passfail_{p}_{q}.png", plt))
    return written


def _save(fig, path: Path, plt) -> Path:
    fig.savefig(path, dpi=80)
    plt.close(fig)
    return path


def progress_bar(stream=None) -> Callable[[int, int, float], None]:
    """A one-line progress bar: runs done, elapsed, ETA."""
    stream = stream or sys.stderr
    tty = stream.isatty()
    first = [None]

    def report(done: int, total: int, elapsed: float) -> None:
        if first[0] is None:
            first[0] = done
        new = done - first[0]
        eta = elapsed / new * (total - done) if new else float("nan")
        width = 30
        fill = int(width * done / total) if total else width
        eta_s = f"ETA {eta:.0f} s" if math.isfinite(eta) else "ETA ?"
        line = f"[{'#' * fill}{'.' * (width - fill)}] {done}/{total} runs, {elapsed:.0f} s, {eta_s}"
        print(("\r" + line) if tty else line, end="" if tty else "\n", file=stream, flush=True)
        if tty and done >= total:
            print(file=stream, flush=True)
    return report
