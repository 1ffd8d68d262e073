"""Campaign jobs: one batch (a controller on a variant, over every point) and the results rows it gives.

A :class:`Job` is frozen and picklable, so it runs in any process (a local pool or a Dask worker); it
carries its controller's artifact, so a worker needs no shared file system.
"""
from __future__ import annotations

import functools
import hashlib
import json
import math
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, Callable, Mapping

import numpy as np

from .. import iso2631, metrics
from ..artifact import Artifact, load_artifact
from ..controllers import ArtifactConfig
from ..imported import LTIConfig, LTIController, load as load_lti
from ..metrics import Metrics
from ..model import CompiledModel, compile_model, probes
from ..plants import get_model
from ..road import CleatRoad, StepRoad
from ..runner import Trajectories
from ..scenario import Run, Scenario, build_run, parse_scenario
from .parse import PHYSICS_SWEPT, Campaign, ControllerEntry, FaultCase, Point, Variant, scenario_data

METRIC_FIELDS = tuple(f for f in Metrics.__dataclass_fields__ if f not in ("label", "ok", "status"))
COLUMNS = ("job", "batch", "controller", "point", "point_kind", "distance", "road", "fault_actuator",
           "fault_efficiency", "fault_time", "unilateral_tyre", "travel_limits", "tyre", "rolling",
           "stable", "status",
           *METRIC_FIELDS, "iso_wk_rms", "bound", "guaranteed", "measured_cost", "cost_energy", "bound_held")


@dataclass(frozen=True)
class Job:
    """One batch of a campaign: controller ``controller`` on one variant, at every point.

    Attributes
    ----------
    batch : str
        Hash of everything that defines the batch (controller, scenario data, loop).
    keys : tuple of str
        One results-row key per point (the batch and the point's values, hashed).
    data : Mapping
        The batch's scenario data (a scenario table; its controller's path absolute).
    file, campaign : str
        The campaign's file (or None) and name.
    controller : str
        The controller's name in the rows.
    points : tuple of Point
    parameters, road_keys : tuple of str
        The swept parameters and road keys (their row columns).
    road_swept : Mapping
        This variant's values of the swept road keys.
    fault : FaultCase or None
    physics : Mapping[str, bool]
        The variant's physics switches (their row columns).
    artifact : Artifact or None
        The controller's artifact, read once by the campaign.
    imported : LTIController or None
        An imported (``kind = "lti"``) controller, read once by the campaign.
    threads : int
    engine : str
        The runner's engine (:func:`~suspension_sim.runner.run_batch`).
    """

    batch: str
    keys: tuple[str, ...]
    data: Mapping[str, Any]
    file: str | None
    campaign: str
    controller: str
    points: tuple[Point, ...]
    parameters: tuple[str, ...]
    road_keys: tuple[str, ...]
    road_swept: Mapping[str, Any]
    fault: FaultCase | None
    physics: Mapping[str, bool]
    artifact: Artifact | None
    threads: int = 1
    engine: str = "auto"
    imported: LTIController | None = None

    def scenario(self) -> Scenario:
        """The batch's scenario, with the artifact or imported controller the job carries (no file read)."""
        s = parse_scenario(self.data, self.campaign, self.file)
        if self.artifact is not None:
            s = _with_artifact(s, self.artifact)
        if self.imported is not None:
            s = replace(s, controller=LTIConfig(s.controller.path, self.imported))
        return s

    def build(self) -> Run:
        """The batch, ready to run: one model per point (compiled once per process)."""
        return build_run(self.scenario(), [(p.label, p.values) for p in self.points], compiler=compiled_model)


def _with_artifact(s: Scenario, artifact: Artifact) -> Scenario:
    return replace(s, controller=ArtifactConfig(s.controller.path, artifact))


def _hash(obj) -> str:
    return hashlib.sha1(json.dumps(obj, sort_keys=True, default=str).encode()).hexdigest()[:16]


def _file_hash(path: str | None) -> str:
    return hashlib.sha1(Path(path).read_bytes()).hexdigest()[:16] if path else ""


def jobs(c: Campaign) -> list[Job]:
    """One job per batch: (controller, variant) over every point."""
    return [make_job(c, ctl, v) for ctl in c.controllers for v in c.variants_for(ctl)]


def make_job(c: Campaign, ctl: ControllerEntry, v: Variant) -> Job:
    """The job of controller ``ctl`` on variant ``v`` (any variant: tests run folded passive cases too)."""
    ctl_id = {"name": ctl.name, "kind": ctl.kind, "artifact": _file_hash(ctl.path)}
    if ctl.settings or ctl.fingerprint:   # a callable's target and module source, a skyhook's damping
        ctl_id |= {"settings": [list(kv) for kv in ctl.settings], "fingerprint": ctl.fingerprint}
    data = scenario_data(c.base, v, ctl)
    batch = _hash({"controller": ctl_id, "scenario": {k: val for k, val in data.items() if k != "controller"},
                   "loop": data["controller"] | {"path": None}})
    keys = tuple(_hash({"batch": batch, "values": p.values}) for p in c.points)
    return Job(batch, keys, data, c.file, c.name, ctl.name, tuple(c.points), tuple(c.parameters),
               tuple(c.road_keys), dict(v.road_swept), v.fault_label,
               {k: v.physics.get(k, default) for k, default in PHYSICS_SWEPT.items()},
               load_artifact(ctl.path) if ctl.kind == "artifact" else None,
               imported=load_lti(ctl.path) if ctl.kind == "lti" else None)


def run_job(job: Job, watch: Callable[[Run], Callable[[Trajectories], None] | None] | None = None) -> list[dict]:
    """Run one batch; return its rows.  Runs in any process (local pool or Dask worker).

    ``watch``: called with the built batch before it runs, it gives the runner's ``on_chunk`` hook
    (:func:`~suspension_sim.runner.run_batch`; ``campaign --live`` streams the running signals with it), or
    None.  Without it (every campaign without ``--live``) the runner has no hook at all.
    """
    r = job.build()
    tr = r.simulate(threads=job.threads, engine=job.engine, on_chunk=None if watch is None else watch(r))
    if tr.interrupted:    # Ctrl-C: the batch is not finished, so it must not be recorded as such
        raise KeyboardInterrupt
    return job_rows(job, r, tr)


def job_rows(job: Job, r: Run, tr: Trajectories) -> list[dict]:
    """The results rows of ``job``'s simulations ``tr`` (one per point of the job), run as ``r``."""
    dt = tr.control_step
    pr = [probes(m) for m in r.models]
    table = metrics.compute(tr, pr)
    acc = np.diff(tr.qvel[:, :, pr[0].heave_dof], axis=1) / dt
    artifact = r.artifact
    costs = _costs(r.scenario, artifact, tr, pr, [p.values for p in job.points])
    fl = job.fault
    rows = []
    for i, (m, p) in enumerate(zip(table, job.points)):
        n = acc.shape[1] if m.ok else max(1, int(round(tr.status[i].stopped_at / dt)))
        finite = np.all(np.isfinite(acc[i, :n]))
        wk = iso2631.weighted_rms(acc[i, :n], dt) if finite else float("nan")
        measured, energy = costs[i]
        bound = artifact.bound if artifact is not None else float("nan")
        held = "" if not math.isfinite(measured) else bool(m.ok and measured <= bound)
        row = {"job": job.keys[i], "batch": job.batch, "controller": job.controller, "point": p.label,
               "point_kind": p.kind, "distance": p.distance, "road": r.road.describe().get("kind", ""),
               "fault_actuator": fl.actuator if fl else "", "fault_efficiency": fl.efficiency if fl else 1.0,
               "fault_time": fl.time if fl else "", **job.physics, "stable": m.ok, "status": m.status}
        for f in METRIC_FIELDS:
            row[f] = getattr(m, f)
        row.update({"iso_wk_rms": wk, "bound": bound,
                    "guaranteed": bool(artifact.guaranteed_over_polytope) if artifact is not None else "",
                    "measured_cost": measured, "cost_energy": energy, "bound_held": held})
        for name in job.parameters:
            row[f"param_{name}"] = p.values[name]
        for k in job.road_keys:
            row[f"road_{k}"] = job.road_swept[k]
        rows.append(row)
    return rows


@functools.lru_cache(maxsize=1024)
def _compiled(model: str, values: tuple, physics) -> CompiledModel:
    return compile_model(model, dict(values), physics)


def compiled_model(model: str, values: Mapping[str, float], physics) -> CompiledModel:
    """:func:`~suspension_sim.model.compile_model`, memoized per process: every batch of a campaign
    compiles the same points (a cache of a pure function, not state a result depends on)."""
    return _compiled(model, tuple(sorted(values.items())), physics)


def _costs(s: Scenario, artifact, tr, pr, values) -> list[tuple[float, float]]:
    """``(measured_cost, cost_energy)`` per simulation; see the package docstring."""
    nan = float("nan")
    if artifact is None:
        return [(nan, nan)] * tr.nsim
    pm = get_model(s.model)
    dt = tr.control_step
    E = np.array(artifact.change_of_variables, float) if artifact.change_of_variables is not None else None
    scale = _step_scale(s, artifact, pm) if E is not None else None
    pulse = E is None and artifact.disturbance == "road" and isinstance(s.road, CleatRoad)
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
        if pulse:
            scale = _road_impulses(tr.road)
        out.append((math.sqrt(energy) / scale if scale else nan, energy))
    return out


def _road_impulses(road: np.ndarray) -> float:
    """``sum_k |w[k+1] - w[k]|`` (vector norm over the wheels, from the road at rest before ``t = 0``): the
    held road's jumps are impulses of road velocity, the input of a road-disturbance H2 design, whose
    response's energy is at most ``|impulse|^2 ||G||_2^2`` each; their sum, by the triangle inequality,
    bounds ``sqrt(int z'z dt) / sum_k |jump_k| <= ||G||_2 <= bound`` in the linear regime (package docstring)."""
    jumps = np.diff(np.vstack([np.zeros((1, road.shape[1])), road]), axis=0)
    return float(np.linalg.norm(jumps, axis=1).sum())


def _step_scale(s: Scenario, artifact, pm) -> float | None:
    """``a``: the road step's amplitudes over the design step's, where they are proportional; else None.
    Only for a simultaneous step (no rear delay)."""
    if artifact.disturbance != "step" or not isinstance(s.road, StepRoad) or s.road.speed is not None:
        return None
    step = np.asarray((artifact.spec.get("design") or {}).get("step") or pm.step, float)
    amp = np.broadcast_to(np.asarray(s.road.amplitude, float), step.shape)
    a = float(amp[0] / step[0])
    return a if a > 0 and np.allclose(amp, a * step) else None
