"""A run's report from its MCAP alone: metrics (CSV, JSON), figures, a one-page summary, and one HTML file.

Everything comes from the log (read through :func:`suspension_sim.log.read_log`):
the trajectories, the scenario (its logged source) and the per-simulation
parameter values, from which the models are recompiled for their probes
(static loads, travel joints, limits), and the attached controller artifact.
The metrics are recomputed from the logged trajectories with
:func:`suspension_sim.metrics.compute`; they equal the ``metrics`` metadata
the runner wrote (the report says whether they do).

The figures are :mod:`suspension_sim.report_figures`'s: every simulation
overlaid, the worst for each figure's metric highlighted and named with its
parameter values.  Simulations are named in full (``vertex 2 (M_s = 2.45
kg)``), never by their log slug; where the nominal point is itself a vertex
of the polytope it is simulated once, as ``nominal``, and the report says
which vertex it is (``nominal = vertex 1``).  ``--html`` writes
``report.html``: the same figures inline, the tables, the scenario and the
controller, in one file.
"""
from __future__ import annotations

import csv
import io
import json
import re
import tempfile
import textwrap
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import canvas
from . import report_figures as rf
from .errors import SuspensionSimError
from .html_report import Document, png_bytes, write_file
from .log import Log, read_log
from .metrics import COLUMNS, CORNER_LEGEND, LEGEND, table_rows

FIGURE_ORDER = ("body_acceleration", "handling", "suspension_workspace", "control_force", "body_displacement",
                "roll", "pitch", "singular_values")
CAPTIONS = {
    "body_acceleration": "Body acceleration, raw and ISO 2631-1 Wk-weighted; worst by peak |a| and by a_w.",
    "handling": "Tyre deflection per corner (one y-scale), lift-off line at minus the static deflection; "
                "worst by dynamic load ratio.",
    "suspension_workspace": "Suspension travel per corner (one y-scale), bump stops; worst by peak |travel|.",
    "control_force": "Strut force beyond its static part per actuator (one y-scale), force limit where set; "
                     "worst by peak |F - F_static|.",
    "body_displacement": "Body heave; worst by peak |heave|.",
    "roll": "Body roll angle; worst by peak |roll|.",
    "pitch": "Body pitch angle; worst by peak |pitch|.",
    "singular_values": "Closed-loop frequency response of the attached controller on the linear plant at each "
                       "simulation's parameters; every line named.",
}


def load(path: str | Path):
    """``(log, scenario, compiled models, probes, recomputed metrics)`` of the log at ``path``."""
    from .metrics import compute
    from .model import probes
    from .replay import materialize
    from .scenario import build_run
    log = read_log(path)
    if log.failure:
        raise SuspensionSimError(f"the run failed before any simulation ({log.failure}): nothing to report",
                                 file=str(path))
    with tempfile.TemporaryDirectory(prefix="suspension_sim_report_") as tmp:
        try:
            s = materialize(log, tmp)
            models = build_run(s, physics_step=log.trajectories.physics_step).models   # as logged
        except SuspensionSimError as exc:
            raise SuspensionSimError(f"cannot rebuild the logged scenario: {exc.message}", file=str(path)) from None
    tr = log.trajectories
    pr = [probes(m) for m in models]
    table = compute(tr, pr)
    return log, s, models, pr, table


# ---------------------------------------------------------------- names

@dataclass(frozen=True)
class Names:
    """How the report names a run's simulations."""

    short: list[str]            # "nominal", "vertex 2"
    full: list[str]             # "vertex 2 (M_s = 2.45 kg)"
    uncertain: list[str]        # the swept parameters, in the polytope's order
    units: dict[str, str]
    notes: list[str]            # "nominal = vertex 1 (...)": why a vertex number is missing


def simulation_names(log: Log, s) -> Names:
    from .parameters import parameter_set
    from .uncertainty import polytope
    tr = log.trajectories
    units = {k: p.unit for k, p in parameter_set(s.model).items()}
    box = s.uncertainty if hasattr(s.uncertainty, "vertices") else \
        polytope(s.model, tr.parameters[0], s.uncertainty, "model.uncertainty")
    uncertain = list(box.names)
    values = lambda p: ", ".join(f"{k} = {p[k]:.4g} {units.get(k, '')}".rstrip() for k in uncertain)
    short = [re.sub(r" \(.*$", "", lab) for lab in tr.labels]
    full = [f"{sh} ({values(p)})" if uncertain else sh for sh, p in zip(short, tr.parameters)]
    notes = []
    if uncertain:
        nominal = tr.parameters[0]
        same = [k + 1 for k, v in enumerate(box.vertices()) if v == nominal]
        if same and short[0] == "nominal":
            which = " and ".join(f"vertex {k}" for k in same)
            full[0] = f"nominal = {which} ({values(nominal)})"
            notes.append(f"nominal = {which}: the nominal parameters ({values(nominal)}) are a vertex of the "
                         f"polytope, so that point is simulated once, as 'nominal'; the vertices keep their "
                         f"numbers 1..{len(box.vertices())} in the polytope's order, so {which} is not listed "
                         "on its own.")
    return Names(short, full, uncertain, units, notes)


def _corner_note(pr) -> list[str]:
    return [CORNER_LEGEND] if any(c in ("de", "dd", "te", "td") for c in pr[0].names) else \
        (["corners: d = front, t = rear (thesis initials: dianteira, traseira)"] if "d" in pr[0].names else [])


# ---------------------------------------------------------------- the report

@dataclass
class Report:
    """Everything a report shows, computed once, written as files, a page and HTML."""

    path: Path
    log: Log
    scenario: object
    table: list
    names: Names
    figures: dict                  # name -> matplotlib Figure
    weighted_rms: np.ndarray       # a_w (m/s^2) per simulation
    phases: rf.Phases
    notes: list[str]


def build(path: str | Path) -> Report:
    """The :class:`Report` of the log at ``path`` (figures open; :func:`write_report` closes them)."""
    log, s, models, pr, table = load(path)
    names = simulation_names(log, s)
    tr = log.trajectories
    phases = rf.phases_of(s)
    figs = {}
    figs["body_acceleration"], aw = rf.body_acceleration(tr, pr, table, names.full, phases)
    figs["handling"] = rf.handling(tr, models, pr, table, names.full, phases)
    figs["suspension_workspace"] = rf.suspension_workspace(tr, pr, table, names.full, phases)
    figs["control_force"] = rf.control_force(tr, pr, table, names.full, list(models[0].actuators), phases)
    figs.update(rf.body_motion(tr, models, names.full, phases))
    sv = rf.singular_values(log, names.full)
    if sv is not None:
        figs["singular_values"] = sv
    notes = [*names.notes, *_corner_note(pr)]
    return Report(Path(path), log, s, table, names, figs, aw, phases, notes)


def write_report(path: str | Path, out: str | Path, html: bool = False) -> list[Path]:
    """Write the report of the log at ``path`` into ``out``; return the files written.

    With ``html``, also ``report.html``: one self-contained file.
    """
    r = build(path)
    out = Path(out)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise SuspensionSimError(f"cannot write ({exc.strerror})", file=str(out)) from None
    files = _write_metrics(out, r)
    pngs = {name: png_bytes(r.figures[name]) for name in FIGURE_ORDER if name in r.figures}
    for name, png in pngs.items():
        files.append(write_file(out / f"{name}.png", png))
    files += _summary(out, r, pngs)
    if html:
        files.append(write_file(out / "report.html", report_html(r, pngs)))
    return files


# ---------------------------------------------------------------- metrics

def metrics_match(log: Log, table) -> bool | None:
    """Whether recomputed metrics equal the runner's (None: the log has none)."""
    logged = log.metrics
    if not logged:
        return None
    mine = {sl: m.to_json() for sl, m in zip(log.slugs, table)}
    return json.loads(json.dumps(mine)) == logged


def _write_metrics(out: Path, r: Report) -> list[Path]:
    rows = [{"simulation": name, **m.to_json(), "iso_wk_rms": float(aw), "log_slug": sl}
            for name, m, aw, sl in zip(r.names.full, r.table, r.weighted_rms, r.log.slugs)]
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(rows[0]), lineterminator="\n")
    w.writeheader()
    for row in rows:
        w.writerow({k: ("" if v is None else repr(v) if isinstance(v, float) else v) for k, v in row.items()})
    units = {f: u for f, _, u, _ in COLUMNS}
    units = {f: ("m" if u == "mm" else u) for f, u in units.items()} | {"iso_wk_rms": "m/s^2"}
    body = {"scenario": r.log.metadata.get("scenario", {}).get("name"), "simulations": rows,
            "units": units, "notes": r.notes, "matches_runner_metrics": metrics_match(r.log, r.table)}
    return [write_file(out / "metrics.csv", buf.getvalue()),
            write_file(out / "metrics.json", json.dumps(body, indent=1) + "\n")]


def display_table(r: Report) -> tuple[list[str], list[list[str]]]:
    """The metrics table as the report shows it: short names, the swept parameters, a_w, units in every header."""
    headers, rows = table_rows(r.table, r.names.short)
    tr = r.log.trajectories
    ph = [f"{k} ({r.names.units.get(k, '1')})" for k in r.names.uncertain]
    headers = [headers[0], *ph, headers[1], headers[2], "a_w Wk rms (m/s^2)", *headers[3:]]
    out = []
    for i, row in enumerate(rows):
        name = "nominal = " + r.names.full[0].split(" = ", 1)[1].split(" (")[0] if (
            i == 0 and r.names.full[0].startswith("nominal = ")) else row[0]
        vals = [f"{tr.parameters[i][k]:.4g}" for k in r.names.uncertain]
        out.append([name, *vals, row[1], row[2], f"{r.weighted_rms[i]:.3f}", *row[3:]])
    return headers, out


def _text_table(headers, rows) -> str:
    split = [h.rsplit(" (", 1) for h in headers]
    top = [s[0] for s in split]
    units = [f"({s[1]}" if len(s) > 1 else "" for s in split]
    w = [max(len(a), len(b), *(len(row[j]) for row in rows)) for j, (a, b) in enumerate(zip(top, units))]
    line = lambda c: (f"{c[0]:<{w[0]}} " + " ".join(f"{x:>{w[j + 1]}}" for j, x in enumerate(c[1:-1]))
                      + f"  {c[-1]}").rstrip()
    out = [line(top), line(units)]
    return "\n".join([*out, "-" * len(out[0]), *(line(row) for row in rows)])


# ---------------------------------------------------------------- the one-page summary

def _info(r: Report) -> list[str]:
    sc = r.log.metadata.get("scenario", {})
    rn = r.log.metadata.get("run", {})
    head = r.log.metadata.get("suspension_sim", {})
    events = sum(len(v) for v in r.log.events.values())
    ok = sum(m.ok for m in r.table)
    match = {True: "equal the runner's", False: "DIFFER from the runner's",
             None: "(the log has no runner metrics)"}[metrics_match(r.log, r.table)]
    logged = next(iter((r.log.metrics or {}).values()), None)
    if logged is not None and set(logged) != set(r.table[0].to_json()):
        match = "cannot be compared with the runner's: the log's metrics have other fields (an older version)"
    lines = [f"model {sc.get('model', '?')}; controller {rn.get('controller', '?')}; "
             f"{len(r.table)} simulation(s), {r.log.duration:g} s simulated; {ok} of {len(r.table)} ok; "
             f"seed {head.get('seed')}; git {head.get('git_revision', '?')[:12]}; {events} event(s)",
             f"metrics recomputed from the logged trajectories {match}"]
    if r.phases.note():
        lines.append("phases: " + r.phases.note())
    bad = [f"{n}: {m.status}" for n, m in zip(r.names.full, r.table) if not m.ok]
    if bad:
        lines.append("stopped: " + "; ".join(bad))
    return lines


@canvas.styled
def _summary(out: Path, r: Report, pngs: dict) -> list[Path]:
    sc = r.log.metadata.get("scenario", {})
    W, H = 8.27, 11.69   # A4, inches
    fig = canvas.figure((W, H))
    y = 1 - 0.3 / H

    def text(s, size, **kw):
        nonlocal y
        fig.text(0.4 / W, y, s, fontsize=size, va="top", **kw)
        y -= (s.count("\n") + 1) * size * 1.3 / 72 / H

    text(f"suspension-sim run: {sc.get('name', '?')}", 14, weight="bold")
    wrap = lambda s, n=140: "\n".join(textwrap.wrap(s, n))
    for line in _info(r):
        text(wrap(line), 7.5)
    headers, rows = display_table(r)
    if len(rows) > 34:
        rows = rows[:33] + [["..."] + [""] * (len(headers) - 2) + [f"({len(rows) - 33} more in metrics.csv)"]]
    tab = _text_table(headers, rows)
    width = max(map(len, tab.splitlines()))
    fs = max(3.2, min(7.0, (W - 0.8) * 72 / (0.62 * width)))
    y -= 0.05 / H
    text(tab, fs, family="monospace")
    for line in [LEGEND, *r.notes]:
        text(wrap(line, 165), 6.0, color="0.25")
    keys = [k for k in FIGURE_ORDER if k in r.figures]
    _grid(fig, [r.figures[k] for k in keys], top=y - 0.1 / H, bottom=0.2 / H)
    files = []
    for name, dpi in (("summary.pdf", None), ("summary.png", 90)):
        files.append(write_file(out / name, canvas.saved(fig, name.rsplit(".", 1)[1], dpi)))
    files.append(write_file(out / "summary.md", _markdown(r)))
    return files


def _grid(page, figures, top: float, bottom: float) -> None:
    """Draw ``figures`` on ``page`` in two columns filling the space between ``bottom`` and ``top``.

    Each figure is laid out again at its cell's aspect (taller panels, not
    empty margins), rendered, and placed.
    """
    import matplotlib.image as mpimg
    if not figures:
        return
    W, H = page.get_figwidth(), page.get_figheight()
    rows = int(np.ceil(len(figures) / 2))
    cell_w = (W - 0.3) / 2
    cell_h = min((top - bottom) * H / rows, 1.5 * cell_w)
    for n, f in enumerate(figures):
        wide = 7.5
        rf.layout(f, (wide, wide * cell_h / cell_w))
        im = mpimg.imread(io.BytesIO(png_bytes(f, dpi=150)))
        row, col = divmod(n, 2)
        alone = n == len(figures) - 1 and col == 0
        x = (W - cell_w) / 2 if alone else 0.15 + col * cell_w
        ax = page.add_axes([x / W, top - (row + 1) * cell_h / H, cell_w / W, cell_h / H])
        ax.imshow(im, interpolation="antialiased")
        ax.axis("off")


def _markdown(r: Report) -> str:
    sc = r.log.metadata.get("scenario", {})
    headers, rows = display_table(r)
    md = [f"# Run {sc.get('name', '?')}", "", f"- log: `{r.path.name}`", *(f"- {x}" for x in _info(r)), "",
          "| " + " | ".join(headers) + " |", "|" + "---|" * len(headers),
          *("| " + " | ".join(row) + " |" for row in rows), "", LEGEND, "", *(f"- {n}" for n in r.notes), "",
          "Figures: " + ", ".join(f"[{k}]({k}.png)" for k in FIGURE_ORDER if k in r.figures)
          + "; one page: [summary.pdf](summary.pdf)", ""]
    return "\n".join(md)


# ---------------------------------------------------------------- HTML

def _controller_blocks(doc: Document, r: Report) -> None:
    art = rf.attached_artifact(r.log)
    rn = r.log.metadata.get("run", {})
    doc.heading("Controller")
    if art is None:
        doc.paragraph(f"{rn.get('controller', '?')}: no controller artifact in the log "
                      "(passive, skyhook or none).")
        return
    doc.table(["field", "value"], [
        ["name", art.name], ["method", art.method], ["plant", art.plant],
        ["norm", art.norm], ["bound", f"{art.bound:.6g}"],
        ["guaranteed over the polytope", str(bool(art.guaranteed_over_polytope))],
        ["weights", rf._weights(art)],
        ["uncertainty", ", ".join(f"{k}: {v}" for k, v in art.uncertainty.items()) or "none"]],
        caption="the controller artifact attached to the log", name="controller")
    K = np.atleast_2d(np.asarray(art.K, float))
    cols = list(art.measured or art.states)[:K.shape[1]]
    if len(cols) != K.shape[1]:
        cols = [f"input {j + 1}" for j in range(K.shape[1])]
    acts = [rf._actuator_name(a) for a in art.actuators][:K.shape[0]]
    if len(acts) != K.shape[0]:
        acts = [f"output {i + 1}" for i in range(K.shape[0])]
    doc.table(["u \\ y", *cols], [[a, *(f"{v:.6g}" for v in row)] for a, row in zip(acts, K)],
              caption="gain K as stored in the artifact (u = K y; y the measured outputs, or the state)"
              + (f"; {art.seed_sign}" if art.seed_sign else ""),
              name="gain")


def report_html(r: Report, pngs: dict) -> str:
    """The whole report as one self-contained HTML page."""
    sc = r.log.metadata.get("scenario", {})
    doc = Document(f"suspension-sim run: {sc.get('name', '?')}")
    doc.items(_info(r))
    if sc.get("description"):
        doc.paragraph(sc["description"])
    doc.heading("Metrics")
    headers, rows = display_table(r)
    doc.table(headers, rows, caption=LEGEND, name="metrics")
    for n in r.notes:
        doc.paragraph(n, note=True)
    doc.heading("Simulations")
    doc.table(["simulation", "parameters", "status"],
              [[sh, fu.split(" (", 1)[1].rstrip(")") if " (" in fu else "", m.status]
               for sh, fu, m in zip(r.names.short, r.names.full, r.table)], name="simulations")
    doc.heading("Figures")
    for name, png in pngs.items():
        doc.figure(png, CAPTIONS.get(name, name), name=name)
    _controller_blocks(doc, r)
    doc.heading("Scenario")
    src = next((v for k, v in r.log.attachments.items() if k.endswith(".toml")), None)
    if src is not None:
        doc.pre(src.decode("utf-8", "replace") if isinstance(src, bytes) else str(src))
    else:
        doc.paragraph("the log has no scenario source attached")
    doc.heading("Events")
    names = dict(zip(r.log.slugs, r.names.full))
    ev = [[names.get(sl, sl), f"{t:g}", msg] for sl, lst in r.log.events.items() for t, _, msg in lst]
    doc.table(["simulation", "time (s)", "event"], ev or [["-", "-", "no events"]], name="events")
    return doc.html()
