"""Re-run a logged run from its MCAP alone and compare it with the log.

:func:`materialize` turns a log back into a scenario: the scenario TOML (its
``scenario`` metadata, or the attachment), with the controller taken from
the attached artifact JSON (for ``kind = "spec"`` scenarios too: the
artifact synthesized at run time, so nothing is re-synthesized) and a CSV
road from the attached CSV, all written to a temporary directory that
stands in for the scenario's own.

:func:`replay` re-simulates with the same settings (model, parameter
points, physics, actuator, faults, road, controller, loop, seed) and
compares every logged signal.  The physics step is the logged one
(``run`` metadata ``physics_step``, in every log format), not chosen
again: a scenario without ``physics.timestep`` gets its step per batch
(:mod:`.timestep`), and a log from before that ran at the old default.
With the package versions the log records equal to the running ones the result must be bit-identical (NaN equals
NaN).  With other versions it passes if every value is within
``TOLERANCE``: ``|replayed - logged| <= ATOL + RTOL * max|logged|`` per
field and simulation (the field's scale), and says so.  An interrupted run
is replayed up to its logged length, and the common prefix compared.
"""
from __future__ import annotations

import json
import tempfile
import tomllib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .errors import SuspensionSimError
from .log import CALLABLE_ATTACHMENT, LTI_SUFFIX, Log, _versions, read_log, road_attachment_name

RTOL, ATOL = 1e-6, 1e-12
TOLERANCE = f"|replayed - logged| <= {ATOL:g} + {RTOL:g} * max|logged| per field"

# Trajectories array -> the layout key naming its columns
ARRAYS = {"x": "states", "qpos": "qpos", "qvel": "qvel", "act": "act", "command": "command", "ctrl": "ctrl",
          "strut_force": "strut_force", "rate_limited": "rate_limited", "tyre_force": "tyre_force",
          "tyre_length": "tyre_length"}


@dataclass
class Divergence:
    simulation: str
    time: float
    field: str
    logged: float
    replayed: float

    def __str__(self) -> str:
        return (f"first divergence: simulation {self.simulation}, t = {self.time:.6g} s, field {self.field}: "
                f"logged {self.logged!r}, replayed {self.replayed!r}")


@dataclass
class ReplayResult:
    ok: bool
    identical: bool
    same_versions: bool
    version_changes: dict            # name -> (logged, running)
    simulations: int
    samples: int                     # control samples compared (logged length)
    interrupted: bool
    divergence: Divergence | None
    max_abs_difference: float
    notes: list

    def summary(self) -> str:
        what = f"{self.simulations} simulation(s), {self.samples} control samples"
        if self.interrupted:
            what += " (interrupted run: the logged prefix)"
        if self.identical:
            head = f"identical: {what}, bit for bit"
        elif self.ok:
            head = (f"equal within tolerance ({TOLERANCE}): {what}; max |difference| "
                    f"{self.max_abs_difference:.3g}")
        else:
            head = f"DIFFERENT: {what}; {self.divergence}"
        lines = [head]
        if not self.same_versions:
            lines.append("package versions differ from the log's, so bit-identity is not expected: "
                         + ", ".join(f"{k} {a} -> {b}" for k, (a, b) in self.version_changes.items()))
        lines += self.notes
        return "\n".join(lines)


def scenario_source(log: Log) -> tuple[dict, str]:
    """The logged scenario as a TOML table, and its file name."""
    meta = log.metadata.get("scenario", {})
    name = meta.get("name") or "scenario"
    text = meta.get("source")
    if text is None:
        toml = [n for n in log.attachments if n.endswith(".toml")]
        if not toml:
            raise SuspensionSimError("the log holds no scenario (metadata or attachment)")
        text = log.attachments[toml[0]].decode()
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError:
        try:   # a scenario built from a table, not a file: logged as JSON
            data = json.loads(text)
        except json.JSONDecodeError:
            raise SuspensionSimError("the logged scenario is neither TOML nor JSON") from None
    if not isinstance(data, dict):
        raise SuspensionSimError("the logged scenario is not a table")
    return data, name


def materialize(log: Log, directory: str | Path):
    """The logged scenario, parsed, with its files (artifact, CSV road) from the log's attachments in
    ``directory``; returns a :class:`~suspension_sim.scenario.Scenario`."""
    from .scenario import parse_scenario
    directory = Path(directory)
    data, name = scenario_source(log)
    data = json.loads(json.dumps(data, default=str))   # a deep copy
    controller = data.get("controller")
    if isinstance(controller, dict) and controller.get("kind") == "lti":
        imported = [n for n in log.attachments if n.endswith(LTI_SUFFIX)]
        if not imported:
            raise SuspensionSimError("the log has no imported controller attached")
        (directory / "controller.json").write_bytes(log.attachments[imported[0]])
        controller["path"] = "controller.json"
    if isinstance(controller, dict) and controller.get("kind") == "callable":
        _check_callable(log, controller)
    if isinstance(controller, dict) and controller.get("kind") in ("artifact", "spec"):
        artifacts = [n for n in log.attachments if n.endswith(".json") and not n.endswith(LTI_SUFFIX)
                     and n != CALLABLE_ATTACHMENT]
        if not artifacts:
            raise SuspensionSimError("the log has no controller artifact attached")
        (directory / "controller.json").write_bytes(log.attachments[artifacts[0]])
        controller["kind"] = "artifact"   # the artifact the run used: no re-synthesis
        controller["path"] = "controller.json"
    road = data.get("road")
    if isinstance(road, dict) and road.get("kind") == "csv":
        key = road_attachment_name(str(road.get("path", "")))
        if key not in log.attachments:
            raise SuspensionSimError(f"the log has no attachment {key} (the CSV road); logs written before "
                                     f"CSV roads were attached cannot be replayed")
        (directory / "road.csv").write_bytes(log.attachments[key])
        road["path"] = "road.csv"
    file = directory / f"{name}.toml"
    return parse_scenario(data, name=name, file=str(file))


def _check_callable(log: Log, controller: dict) -> None:
    """A Python controller replays only as the same code: its target imported again, its module unchanged."""
    from .imported import CallableController, resolve_target

    logged = json.loads(log.attachments.get(CALLABLE_ATTACHMENT, b"{}") or b"{}")
    target = logged.get("target") or controller.get("target")
    if not target:
        raise SuspensionSimError("the run's controller was a Python callable with no target "
                                 "(\"module:factory\"): replay needs the same callable, and cannot import it")
    factory = resolve_target(target)
    now = CallableController(factory, ("y",), ("u",), target=target).fingerprint
    if logged.get("sha256") and now != logged["sha256"]:
        raise SuspensionSimError(f"the Python controller {target} has changed since the run (its module's "
                                 f"SHA-256 differs): replay needs the same callable")
    controller["target"] = target


def replay(path: str | Path, tolerance: bool | None = None) -> ReplayResult:
    """Re-simulate the run logged in ``path`` and compare; ``tolerance`` None: bit-identity if the
    versions match, else the tolerance; True/False force either."""
    from .scenario import build_run
    log = read_log(path)
    if log.failure:
        raise SuspensionSimError(f"the run failed before any simulation ({log.failure}): nothing to replay",
                                 file=str(path))
    tr0 = log.trajectories
    head = log.metadata.get("suspension_sim", {})
    logged_versions = {k[len("version."):]: v for k, v in head.items() if k.startswith("version.")}
    running = _versions()
    changes = {k: (v, running.get(k, "missing")) for k, v in logged_versions.items() if running.get(k) != v}
    engine = _engine(head.get("engine", "batch"), changes)   # logs before 0.3.0 ran on Batch
    same = not changes
    use_tol = (not same) if tolerance is None else tolerance
    notes = []
    with tempfile.TemporaryDirectory(prefix="suspension_sim_replay_") as tmp:
        s = materialize(log, tmp)
        r = build_run(s, physics_step=tr0.physics_step)   # the logged step, never chosen again
    if r.labels != tr0.labels:
        raise SuspensionSimError(f"the scenario rebuilds simulations {r.labels}, the log has {tr0.labels}",
                                 file=str(path))
    dt = s.loop.control_step
    if abs(dt - tr0.control_step) > 1e-15:
        raise SuspensionSimError(f"control step {dt!r} rebuilt, {tr0.control_step!r} logged", file=str(path))
    N = tr0.command.shape[1]
    N_full = s.loop.samples
    interrupted = bool(tr0.interrupted) or N < N_full
    if N != N_full:
        notes.append(f"the log holds {N} of {N_full} control samples (t <= {N * dt:g} s of "
                     f"{s.loop.duration:g} s): replayed and compared up to there")
    tr = r.simulate(engine=engine, samples=N)
    div, max_diff, identical = _compare(log, tr0, tr, N, use_tol)
    if div is None and not interrupted:
        for i, (a, b) in enumerate(zip(tr0.status, tr.status)):
            if (a.ok, a.reason) != (b.ok, b.reason):
                t = a.stopped_at if a.stopped_at is not None else (b.stopped_at or 0.0)
                div = Divergence(log.slugs[i], float(t), "status", f"{a.reason or 'ok'}", f"{b.reason or 'ok'}")
                identical = False
                break
    ok = div is None and (identical or use_tol)
    return ReplayResult(ok, identical, same, changes, tr.nsim, N, interrupted, div, max_diff, notes)


def _engine(logged: str, changes: dict) -> str:
    """The engine to replay with: the logged one, unless it is the compiled loop and that is not built
    here; the change is then recorded in ``changes`` (so the tolerance applies: the two engines round the
    law's sums differently)."""
    from . import compiled
    if logged == "compiled" and compiled.unavailable():
        changes["engine"] = ("compiled", "batch")
        return "batch"
    return logged if logged in ("compiled", "batch") else "auto"


def _columns(log: Log, array: str) -> list[str]:
    layout = json.loads(log.metadata["run"]["layout"])
    return layout[ARRAYS[array]] if array in ARRAYS else layout["road"]


def _compare(log: Log, tr0, tr, N: int, use_tol: bool):
    """The earliest divergence (by time, then simulation, then field order), the max |difference|, and
    whether every value is bit-identical."""
    dt = tr0.control_step
    best = None   # (k, i, order, Divergence)
    max_diff = 0.0
    identical = True
    order = 0
    arrays = list(ARRAYS) + ["road"]
    for array in arrays:
        a = np.asarray(getattr(tr0, array), float)
        b = np.asarray(getattr(tr, array), float)
        if array == "road":
            a, b = a[None], b[None]
        n = a.shape[1]
        b = b[:, :n]
        if a.shape != b.shape:
            raise SuspensionSimError(f"{array}: replayed shape {b.shape}, logged {a.shape}")
        same = (a == b) | (np.isnan(a) & np.isnan(b))
        if not same.all():
            identical = False
        diff = np.abs(a - b)
        finite = np.isfinite(diff)
        if finite.any():
            max_diff = max(max_diff, float(diff[finite].max()))
        if use_tol:
            with np.errstate(invalid="ignore"):
                scale = np.nanmax(np.abs(a), axis=1, keepdims=True) if a.size else 0
                scale = np.nan_to_num(scale)
                bad = ~same & ~(diff <= ATOL + RTOL * scale)
        else:
            bad = ~same
        names = _columns(log, array)
        for i in range(bad.shape[0]):
            hits = np.argwhere(bad[i])
            if not hits.size:
                continue
            k, j = (int(v) for v in hits[0])
            key = (k, i, order + j)
            if best is None or key < best[0]:
                sim = log.slugs[i] if array != "road" else "(shared road)"
                best = (key, Divergence(sim, k * dt, names[j] if j < len(names) else f"{array}[{j}]",
                                        float(a[i, k, j]), float(b[i, k, j])))
        order += a.shape[2]
    return (best[1] if best else None), max_diff, identical


def replay_text(path: str | Path) -> tuple[int, str]:
    """``(exit code, report)`` for the command line."""
    res = replay(path)
    return (0 if res.ok else 1), res.summary()
