"""Worst-run logs: each controller's N worst runs of a campaign, re-simulated alone and logged (MCAP).

See :mod:`suspension_sim.campaign` (worst-run logs) for what "worst" is and how a log is checked
against its results row.
"""
from __future__ import annotations

import copy
import math
import os
from dataclasses import replace
from pathlib import Path
from typing import Callable, Sequence

from .. import metrics
from ..metrics import CORNERS, corner_name
from ..errors import SuspensionSimError
from ..log import read_log, slug, write_run
from ..model import probes
from ..scenario import build_run, parse_scenario, physics_step_for
from .jobs import METRIC_FIELDS, Job, job_rows
from .parse import Campaign
from .results import write_rows
from .summary import number

# a worst-run re-run against its results row: a batch of one rounds unlike the campaign's (package docstring)
REPRODUCE_RTOL, REPRODUCE_ATOL = 1e-9, 1e-12
REPRODUCED_FIELDS = (*METRIC_FIELDS, "iso_wk_rms", "measured_cost", "cost_energy")
EXACT_FIELDS = ("stable", "status", "bound_held")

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
        v, acc = number(r[by]), number(r["peak_body_acceleration"])
        return (r["stable"] is True, math.isnan(v), 0.0 if math.isnan(v) else -v,
                0.0 if math.isnan(acc) else -acc, i)

    out = {}
    for ctl in c.controllers:
        mine = [(i, r) for i, r in enumerate(rows) if r["controller"] == ctl.name]
        out[ctl.name] = [r for _, r in sorted(mine, key=rank)[:n]]
    return out


def write_worst_logs(c: Campaign, all_jobs: Sequence[Job], rows: list[dict], directory: Path, n: int,
                     say: Callable[[str], None] = lambda msg: None) -> list[dict]:
    """Re-run each controller's ``n`` worst runs, log each to ``directory``, and check it against its row.

    A log already in ``directory`` is kept (its logged metrics are checked instead).  Writes
    ``directory/index.csv`` (:data:`INDEX_COLUMNS`) and returns its rows, plus ``resumed`` per log.
    """
    try:
        directory.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise SuspensionSimError(f"cannot create ({exc.strerror})", file=str(directory)) from None
    where = {k: (j, i) for j in all_jobs for i, k in enumerate(j.keys)}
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
    write_rows(directory / "index.csv", list(INDEX_COLUMNS), entries)
    return entries


def _rank_text(row: dict, by: str) -> str:
    what = f"{by} {number(row[by]):.4g}"
    return what if row["stable"] is True else f"{row['status']}; {what}"   # the status says diverged/stopped


def _worst_log(c: Campaign, j: Job, i: int, row: dict, rank: int, path: Path) -> dict:
    """Write (or keep) the log of simulation ``i`` of job ``j``; its index entry."""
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


def point_scenario(c: Campaign, j: Job, i: int, why: str = "") -> dict:
    """Simulation ``i`` of job ``j`` as scenario data: the point's values as ``[model.parameters]``,
    no polytope, so the scenario's one simulation (``nominal``) is that run."""
    p = j.points[i]
    data = copy.deepcopy(dict(j.data))
    data["model"] = {**data["model"], "parameters": dict(p.values)}
    # the batch's physics step (chosen from all its points), not the one this point alone would get
    step = physics_step_for(j.scenario(), [(q.label, q.values) for q in j.points])
    data["physics"] = {**data.get("physics", {}), "timestep": step.step}
    fl = j.fault
    who = corner_name(fl.actuator) if fl and fl.actuator in CORNERS else fl.actuator if fl else ""
    fault = f"fault: actuator {who} at {fl.efficiency:g} from {fl.time:g} s" if fl else "no fault case"
    road = ", ".join(f"{k}={v}" for k, v in j.road_swept.items()) or "the base road"
    data["description"] = (f"campaign {c.name}: {why + ': ' if why else ''}controller {j.controller}, "
                           f"point {p.label}, {road}, {fault}, physics {j.physics}; results.csv job "
                           f"{j.keys[i]}")
    return data


def rerun(c: Campaign, j: Job, i: int, why: str = ""):
    """Re-simulate run ``i`` of job ``j`` alone, as ``suspension-sim run`` would run its scenario.

    Returns
    -------
    scenario, run, trajectories, metrics, row
        What :func:`~suspension_sim.log.write_run` takes, and the run's results row.
    """
    name = slug(f"{c.name} {j.controller} {j.keys[i]}")
    s = parse_scenario(point_scenario(c, j, i, why), name, None)
    r = build_run(s)
    tr = r.simulate(threads=1, engine=j.engine)
    if tr.interrupted:   # Ctrl-C: no half log
        raise KeyboardInterrupt
    table = metrics.compute(tr, [probes(m) for m in r.models])
    single = replace(j, keys=(j.keys[i],), points=(j.points[i],))
    return s, r, tr, table, job_rows(single, r, tr)[0]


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
        a, b = number(row.get(f)), number(other[f])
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


