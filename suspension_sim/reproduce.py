"""The seeds' published results recomputed, side by side with ours.

Every "ours" number here is computed now from the specs in ``controllers/``;
:mod:`suspension_sim.published` holds only the printed values compared with.
Where a published number does not reproduce, the row says so and carries the
evidence (for example the exact state-feedback H-infinity optimum, which no
gain can beat).
"""
from __future__ import annotations

import dataclasses
import itertools
import json
import re
import subprocess
import sys
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import analysis, resources
from .comparison import (BEATS, CONTROLLERS, DIFFERS, OURS_ONLY, REPRODUCES, VERDICTS, WITHIN, Printed, Row,
                         compare, compare_bound, compare_gain, ours_only)
from .design import build_design, run_design
from .errors import InfeasibleDesign, SuspensionSimError
from .plants import build_plant
from .published import THESIS, VERTEX_ORDER
from .sof_reproduce import paper_rows
from .spec import load_spec
from .verification import norms_of


def _spec(name: str, **changes):
    spec = load_spec(CONTROLLERS / f"{name}.toml")
    return dataclasses.replace(spec, **changes) if changes else spec


def thesis_order(polytope, model: str) -> list[int] | None:
    """Indices of our vertices in the thesis's printed order (None if unknown)."""
    order = VERTEX_ORDER.get(model)
    if order is None:
        return None
    ours = polytope.vertices()
    levels = [(name, polytope.bounds[name] if end == "low" else polytope.bounds[name][::-1]) for name, end in order]
    index = []
    for combo in itertools.product(*(vals for _, vals in levels)):
        point = dict(zip((n for n, _ in levels), combo))
        index.append(next(i for i, v in enumerate(ours) if all(v[k] == point[k] for k in point)))
    return index


@dataclass
class Section:
    """The rows of one seed's part, and the reading rules they were judged by."""

    rows: list[Row]
    rules: list[str] = field(default_factory=list)


# -- how the thesis prints its numbers ------------------------------------------------------------

def _hinf_spread() -> float:
    """The spread of the thesis's own printings of one number: the quarter car's LQR nominal H-infinity norm."""
    q = THESIS["quarter"]
    printed = [q["hinfgc_20"]["lqr"][-1], q["hinfgc_50"]["lqr"][-1], q["mixed_20"]["lqr_hinf"][-1]]
    return round(max(printed) - min(printed), 10)


#: Vertex tables: cut to 2 decimals (the evidence is printed with the quarter car's section).
H2_TABLE = Printed("cut", 2)
#: H-infinity tables: cut, and within one more unit for cutting and the seed's own spread.
HINF_TABLE = Printed("cut", 2, tolerance=round(_hinf_spread() + 0.01, 10),
                     why=f"one unit of the last printed digit for cutting, plus {_hinf_spread():g}, the spread of "
                         "the thesis's own printings of the quarter car's LQR nominal H-infinity norm: 6.32 in "
                         "table 5.3, 6.31 in tables 5.4 and 5.6")
#: Table 5.11 prints 1 decimal (a few entries 2).
FULL_TABLE = Printed("cut", 1)
#: Bounds: rounded to the printed decimals (0.7945, 1.9208, 6.39 ...).
BOUND = Printed("round", 0)

GAIN_RULE = ("gains (ours u = K x; the thesis prints -K): every entry rounded to the printed unit equals the "
             "printed one, or within the seed's tolerance max(one printed unit, 1e-3 of the largest entry): "
             "its parameters carry 4 significant digits, and K_p's last printed digit alone moves the "
             "quarter-car LQR gain by 1.9e-4 of its largest entry")


def table_rows(label: str, ours: list[float], published: list[float], order, printed: Printed,
               note: str) -> list[Row]:
    """Vertex-by-vertex rows (nominal last).  Without a known order, sorted values are compared."""
    vert, nominal = ours[:-1], ours[-1]
    pub_vert, pub_nom = published[:-1], published[-1]
    if order is not None:
        pairs = [(f"{label} vertex {j + 1}", pub_vert[j], vert[i]) for j, i in enumerate(order)]
    else:
        pairs = [(f"{label} sorted #{j + 1}", p, o) for j, (p, o) in enumerate(zip(sorted(pub_vert), sorted(vert)))]
        note += "; thesis vertex order not identified, sorted values compared"
    pairs.append((f"{label} nominal", pub_nom, nominal))
    note = f"{note}; {printed.describe(why=False)}" if note else printed.describe(why=False)
    return [compare(item, p, o, printed, note) for item, p, o in pairs]


def _norm_list(problem, K, kind: str) -> list[float]:
    return [getattr(norms_of(v, K), kind) for v in problem.vertices] + [getattr(norms_of(problem.nominal, K), kind)]


def _thesis_gain_row(label, K_ours, K_printed, scale: float = 1.0, unit: float = 1.0) -> Row:
    """A gain the thesis prints as -K (x ``scale``), in our convention ``u = K x``."""
    pub = -np.atleast_2d(np.array(K_printed, dtype=float))
    where = f" x {scale:g}" if scale != 1 else ""
    return compare_gain(label + where, pub, np.atleast_2d(K_ours) / scale, unit,
                        "u = K x; the thesis prints -K" + where)


def _design_rows(model: str, tag: str, label: str, norm: str, lqr, printed: Printed, lqr_table: bool = True):
    """A published guaranteed-cost design: its bound row, then its table of vertex norms (and LQR's).

    An H-infinity design's notes add the exact nominal optimum, below which no printed norm can be.
    Returns the rows and the artifact.
    """
    spec = _spec(f"thesis_{model}_{tag}")
    design = build_design(spec)
    art = run_design(spec)
    p = THESIS[model][tag]
    order = thesis_order(design.polytope, f"thesis-{model}")
    if norm == "hinf":
        gmin, note = _infimum_note(design.problem)
        bound_note, art_note, kind = "gamma, Thm 3.6.3; " + note, f"no gain gives a nominal norm below {gmin:.4f}", "Hinf"
    else:
        bound_note, art_note, kind = "sqrt(Tr Z), Thm 3.5.2", "", "H2"
    rows = [compare_bound(label, p["bound"], art.bound, BOUND, bound_note + "; " + BOUND.describe())]
    rows += table_rows(f"table {p['table']} {kind}", _norm_list(design.problem, art.gain, norm), p[norm], order,
                       printed, art_note)
    if lqr_table:
        rows += table_rows(f"table {p['table']} LQR{' Hinf' if norm == 'hinf' else ''}",
                           _norm_list(design.problem, lqr.gain, norm), p["lqr"], order, printed, "")
    return rows, art


def quarter_rows(progress=print) -> list[Row]:
    pub = THESIS["quarter"]
    lqr = run_design(_spec("thesis_quarter_lqr"))
    rows = [_thesis_gain_row("LQR gain (5.8)", lqr.gain, pub["K_lqr"])]
    for tag, unc, eq in (("h2gc_20", "±20%", "5.8"), ("h2gc_50", "±50%", "5.9")):
        progress(f"thesis quarter H2 guaranteed cost {unc}")
        design_rows, art = _design_rows("quarter", tag, f"H2 guaranteed-cost bound {unc}", "h2", lqr, H2_TABLE)
        rows += design_rows[:1] + [_thesis_gain_row(f"H2 gain {unc} ({eq})", art.gain, pub[tag]["K"])] + design_rows[1:]
    for tag, unc in (("hinfgc_20", "±20%"), ("hinfgc_50", "±50%")):
        progress(f"thesis quarter H-infinity guaranteed cost {unc}")
        rows += _design_rows("quarter", tag, f"H-infinity guaranteed-cost bound {unc}", "hinf", lqr, HINF_TABLE)[0]
    rows += _quarter_mixed_rows(progress)
    return rows


def quarter_rules(rows: list[Row]) -> list[str]:
    """How the quarter car's numbers were read, with the evidence counted on its own rows."""
    tables = [r for r in rows if r.item.startswith(("table 5.1 ", "table 5.2 ")) and isinstance(r.ours, float)]
    cut = sum(Printed("cut", 2).verdict(r.ours, r.published) == REPRODUCES for r in tables)
    rnd = sum(Printed("round", 2).verdict(r.ours, r.published) == REPRODUCES for r in tables)
    bounds = [r for r in rows if r.item.startswith("H2 guaranteed-cost bound")]
    b_cut = sum(Printed("cut", 4).verdict(r.ours, r.published) == REPRODUCES for r in bounds)
    b_rnd = sum(Printed("round", 4).verdict(r.ours, r.published) == REPRODUCES for r in bounds)
    return [f"vertex tables are cut to 2 decimals: on tables 5.1-5.2 cutting matches {cut}/{len(tables)} entries, "
            f"rounding {rnd}/{len(tables)}; bounds are rounded: rounding matches {b_rnd}/{len(bounds)} H2 bounds, "
            f"cutting {b_cut}/{len(bounds)}",
            f"H-infinity tables: {HINF_TABLE.describe()}",
            "H2 tables: no tolerance; the thesis's printings of one H2 norm agree (LQR nominal 0.55 in tables 5.1 and 5.2)",
            GAIN_RULE]


def _infimum_note(problem) -> tuple[float, str]:
    n = problem.nominal
    gmin = analysis.hinf_state_feedback_infimum(n.A, n.B1, n.B2, n.C, n.D)
    return gmin, f"exact nominal state-feedback H-infinity optimum (Riccati bisection) = {gmin:.4f}"


def _quarter_mixed_rows(progress) -> list[Row]:
    progress("thesis quarter mixed H2/H-infinity ±20%")
    p = THESIS["quarter"]["mixed_20"]
    spec = _spec("thesis_quarter_mixed_20")
    gc = run_design(_spec("thesis_quarter_hinfgc_20"))
    try:
        ours = run_design(spec).bound
    except InfeasibleDesign:
        ours = "infeasible"
    return [compare_bound(f"mixed H2/Hinf bound (gamma = {p['gamma']})", p["bound"], ours, BOUND,
                          f"Thm 3.6.1 at every vertex; the smallest gamma any quadratically-stabilizing gain "
                          f"certifies on this polytope is {gc.bound:.4f} (Thm 3.6.3)")]


def half_rows(progress=print) -> list[Row]:
    pub = THESIS["half"]
    lqr = run_design(_spec("thesis_half_lqr"))
    rows = [_thesis_gain_row("half-car LQR gain (5.18)", lqr.gain, pub["K_lqr"], scale=1e4, unit=0.01)]
    for tag, unc in (("h2gc_20", "±20%"), ("h2gc_50", "±50%")):
        progress(f"thesis half H2 guaranteed cost {unc}")
        rows += _design_rows("half", tag, f"half-car H2 guaranteed-cost bound {unc}", "h2", lqr, H2_TABLE)[0]
    for tag, unc in (("hinfgc_20", "±20%"), ("hinfgc_50", "±50%")):
        progress(f"thesis half H-infinity guaranteed cost {unc}")
        rows += _design_rows("half", tag, f"half-car H-infinity guaranteed-cost bound {unc}", "hinf", lqr,
                             HINF_TABLE, lqr_table=False)[0]
    return rows


def half_rules(rows: list[Row]) -> list[str]:
    h = THESIS["half"]
    return ["vertex order: the best fit of table 5.7's LQR row, not an exact match (published.VERTEX_ORDER)",
            f"H2 tables: {H2_TABLE.describe()}; no tolerance: the thesis prints the same LQR nominal H2 norm as "
            f"{h['h2gc_20']['lqr'][-1]} (table 5.7) and {h['h2gc_50']['lqr'][-1]} (table 5.8)",
            f"H-infinity tables: {HINF_TABLE.describe()}", GAIN_RULE]


def full_rows(progress=print) -> list[Row]:
    p = THESIS["full"]["h2gc_50"]
    progress("thesis full car H2 guaranteed cost ±50% (16 vertices)")
    spec = _spec("thesis_full_h2gc_50")
    art = run_design(spec)
    # The bound's LMI varies B1 per vertex; the printed table uses the nominal B1.
    design = build_design(dataclasses.replace(spec, uncertain_disturbance=False))
    lqr = run_design(_spec("thesis_full_lqr"))
    order = thesis_order(design.polytope, "thesis-full")
    rows = [compare_bound("full-car H2 guaranteed-cost bound ±50%", p["bound"], art.bound, BOUND,
                          f"sqrt(Tr Z), Thm 3.5.2; solver {art.solver['status']} in {art.solver['seconds']:.2f} s")]
    rows += table_rows("table 5.11 H2", _norm_list(design.problem, art.gain, "h2"), p["h2"], order, FULL_TABLE, "")
    rows += table_rows("table 5.11 LQR", _norm_list(design.problem, lqr.gain, "h2"), p["lqr"], order, FULL_TABLE, "")
    return rows


def full_rules(rows: list[Row]) -> list[str]:
    return ["vertex order: the best fit of table 5.11's rows (published.VERTEX_ORDER)",
            f"table 5.11: {FULL_TABLE.describe()} (entries printed with 2 keep 2)"]


# -- §5.4: actuator td failed ------------------------------------------------------------------------

def printed_full_gain(printed, scale: float, sign: int) -> np.ndarray:
    """Our ``K`` (4 x 14, ``u = K x``) from the thesis's 8 x 7 print of a full-car gain (see ``published``)."""
    P = np.array(printed, dtype=float) * scale
    return sign * np.hstack([P[:4], P[4:]])


def _modes(A: np.ndarray, omega: float):
    """``(pair, rest)``: the eigenvalues nearest ``±j omega`` and the largest real part of the others."""
    eig = np.linalg.eigvals(A)
    near = np.argsort(np.abs(np.abs(eig) - omega) + np.abs(eig.real))[:2]
    rest = np.delete(eig, near)
    return eig[near], float(rest.real.max())


def failure_rows(progress=print) -> list[Row]:
    """Thesis §5.4, figs. 5.39-5.42: the full car with actuator td failed, linear and closed loop."""
    progress("thesis full car, actuator td failed (§5.4)")
    pub = THESIS["full"]
    spec = _spec("thesis_full_h2_td_failed")
    try:
        ours = f"bound {run_design(spec).bound:.6g}"
    except InfeasibleDesign as exc:
        ours = "infeasible"
        reason = str(exc).split(": ", 1)[-1]
    rows = [Row("H2 design with td failed (Thm 3.5.2, no uncertainty)", "a gain (printed)", ours, None,
                DIFFERS if ours == "infeasible" else OURS_ONLY,
                f"spec thesis_full_h2_td_failed: {reason if ours == 'infeasible' else ''}; with td failed, no "
                "passive damper and K_bt = 0, wheel td hangs on its tyre alone: an undamped mode no gain reaches, "
                "so no strict LMI holds")]
    plant = build_plant("thesis-full", dict(spec.parameters))
    omega = float(np.sqrt(plant.parameters["K_p"] / plant.parameters["M_td"]))
    K_h2 = printed_full_gain(pub["h2_td_failed"]["K"], pub["h2_td_failed"]["scale"], pub["h2_td_failed"]["sign"])
    lqr_art = run_design(_spec("thesis_full_lqr"))
    K_lqr_printed = printed_full_gain(pub["lqr_td_failed"]["K"], pub["lqr_td_failed"]["scale"],
                                      pub["lqr_td_failed"]["sign"])
    gains = (("printed td-failed H2 gain", K_h2, "stable (\"continues to guarantee stability\")"),
             ("our LQR gain (thesis_full_lqr)", lqr_art.gain, "unstable (\"destabilizes\")"),
             ("printed LQR gain", K_lqr_printed, "unstable (\"destabilizes\")"))
    for label, K, claim in gains:
        pair, rest = _modes(plant.A + plant.B2 @ K, omega)
        w = float(np.abs(pair.imag).max())
        re = float(np.abs(pair.real).max())
        marginal = re < 1e-9 * w and rest < 0
        rows.append(Row(f"{label}, td failed: closed loop", claim,
                        f"{'marginal' if marginal else 'unstable' if rest >= 0 else 'other'}: ±{w:.2f}j, "
                        f"others Re <= {rest:.3g}", None, DIFFERS,
                        f"eigenvalues of A + B2 K with td's B2 column zero: the td wheel-hop pair at ±{w:.4f}j "
                        f"rad/s, |Re| = {re:.1e}; the other 12 modes have max Re = {rest:.4g} rad/s"))
    rows.append(ours_only("td wheel on its tyre alone, sqrt(K_p / M_td)", round(omega, 4),
                          "rad/s: the pair above, for every gain, since no actuator or spring reaches wheel td"))
    pair, rest = _modes(plant.A - plant.B2 @ K_h2, omega)
    rows.append(ours_only("printed td-failed H2 gain with the other sign", f"max Re = {max(rest, pair.real.max()):.4g}",
                          "rad/s, unstable: so the thesis prints this full-car H2 gain as u = K x (ours), "
                          "while it prints its LQR gains as -K"))
    return rows + mujoco_failure_rows(progress)


FAILURE_SCENARIO = "full_bump_td_failed.toml"
PRINTED_FAILURE_SCENARIO = "full_bump_td_failed_printed_h2.toml"


def mujoco_failure_rows(progress=print) -> list[Row]:
    """The MuJoCo runs of ``scenarios/full_bump_td_failed.toml`` (td failed from t = 0, asymmetric bump at
    70 km/h) with its H2 guaranteed-cost gain and with LQR, and of ``full_bump_td_failed_printed_h2.toml``
    (the thesis's printed td-failed H2 gain as an imported static LTI controller), through
    ``suspension-sim run`` (a subprocess: reproduce itself never imports MuJoCo)."""
    folder = resources.folder("scenarios")
    scenario = folder / FAILURE_SCENARIO
    text = scenario.read_text()
    lqr_text, n = re.subn(r'(?m)^path = ".*"$', f'path = "{CONTROLLERS / "thesis_full_lqr.json"}"', text)
    if n != 1:
        raise SuspensionSimError("expected one controller path", file=str(scenario), key="controller.path")
    rows = []
    stable = 'stable ("continues to guarantee stability")'
    with tempfile.TemporaryDirectory() as tmp:
        variants = (("printed td-failed H2 gain (imported LTI)", folder / PRINTED_FAILURE_SCENARIO, stable),
                    ("our H2 guaranteed cost ±50%", scenario, "(H2 design: stable)"),
                    ("our LQR", Path(tmp) / "td_failed_lqr.toml", 'unstable ("destabilizes")'))
        variants[2][1].write_text(lqr_text)
        for label, path, claim in variants:
            progress(f"MuJoCo: {path.name}, {label}")
            out = Path(tmp) / "metrics.json"
            out.unlink(missing_ok=True)
            proc = subprocess.run([sys.executable, "-m", "suspension_sim", "run", str(path), "-q",
                                   "-o", str(Path(tmp) / "run.mcap"), "--json", str(out)],
                                  capture_output=True, text=True)
            if proc.returncode != 0 and not out.exists():
                rows.append(ours_only(f"MuJoCo, td failed, {label}", "run failed", proc.stderr.strip()[-200:]))
                continue
            m = json.loads(out.read_text())["simulations"][0]
            bounded = m["status"] == "ok"
            verdict = DIFFERS if claim.startswith("unstable") and bounded else OURS_ONLY
            rows.append(Row(f"MuJoCo, td failed, {label}", claim,
                            "bounded over 3 s" if bounded else m["status"], None, verdict,
                            f"{path.name}, 3 s over the bump: peak body acceleration "
                            f"{m['peak_body_acceleration']:.3g} m/s^2, peak travel {1e3 * m['peak_travel']:.1f} mm "
                            f"(stops at {1e3 * m['travel_limit']:.0f}), tyre deflection "
                            f"{1e3 * m['peak_tyre_deflection']:.1f} mm, lift-off {m['lift_off_time']:.3f} s, "
                            f"peak dynamic force {m['peak_actuator_force']:.0f} N"
                            + ("; bounded, not proven stable: its linear loop is marginal (above)"
                               if bounded and claim == stable else "")))
    return rows


def failure_rules(rows: list[Row]) -> list[str]:
    return ["thesis §5.4, figs. 5.39-5.42 claim that the H2 design keeps the car stable with actuator td failed "
            "and LQR destabilizes it; here the printed gains' linear closed loops with td's B2 column zero",
            "gains: ours u = K x; the thesis prints this H2 gain as u = K x and the LQR gain as u = -K x "
            "(the row 'with the other sign' is the evidence)"]


SECTIONS = {"thesis-quarter": (quarter_rows, quarter_rules), "thesis-half": (half_rows, half_rules),
            "thesis-full": (full_rows, full_rules), "thesis-full-td-failed": (failure_rows, failure_rules)}


def paper_rules(rows: list[Row]) -> list[str]:
    return ["K: ours u = K y; the paper writes u = -K y, so its K = [2500.8, 87.57] is [-2500.8, -87.57] here",
            "beta: a bound, so ours below the paper's and certified (every vertex's true worst cost below it) beats it"]


def reproduce(which: str = "all", progress=print) -> dict[str, Section]:
    """Recompute the seeds' results: ``which`` is ``thesis``, ``paper`` or ``all``."""
    out: dict[str, Section] = {}
    if which in ("thesis", "all"):
        for name, (rows_of, rules_of) in SECTIONS.items():
            rows = rows_of(progress)
            out[name] = Section(rows, rules_of(rows))
    if which in ("paper", "all"):
        rows = paper_rows(progress)
        out["paper"] = Section(rows, paper_rules(rows))
    return out


# -- output ------------------------------------------------------------------------------------------

VERDICT_NOTES = {
    REPRODUCES: "our value, cut or rounded as the seed prints that kind of number, is the printed one",
    WITHIN: "within the tolerance the seed's own numbers show (each table's rules say which)",
    BEATS: "our certified bound is lower than the published one",
    DIFFERS: "none of the above (rel. err says by how much)",
    OURS_ONLY: "our evidence, nothing published to compare with (not counted)",
}


def counts(rows: list[Row]) -> str:
    n = {v: sum(r.verdict == v for r in rows) for v in (*VERDICTS, OURS_ONLY)}
    compared = sum(n[v] for v in VERDICTS)
    text = ", ".join(f"{n[v]} {v}" for v in VERDICTS)
    return f"{compared} compared: {text}" + (f"; {n[OURS_ONLY]} ours only" if n[OURS_ONLY] else "")


def _number(x) -> str:
    return x if isinstance(x, str) else f"{x:.6g}"


def _cells(r: Row) -> tuple[str, str, str, str]:
    return r.item, _number(r.published), _number(r.ours), "" if r.rel_error is None else f"{r.rel_error:.2e}"


def _legend() -> list[str]:
    return ["verdicts:"] + [f"  {v:33s} {VERDICT_NOTES[v]}" for v in (*VERDICTS, OURS_ONLY)]


def format_table(sections: dict[str, Section]) -> str:
    """Plain text: the legend, then per section its counts, its reading rules and aligned rows."""
    lines = _legend()
    for name, sec in sections.items():
        cells = [_cells(r) for r in sec.rows]
        wide = [max([len(h)] + [len(c[k]) for c in cells]) for k, h in enumerate(("item", "published", "ours", "rel.err"))]
        wide[1], wide[2] = min(wide[1], 16), min(wide[2], 16)
        lines += ["", f"== {name}: {counts(sec.rows)}"]
        lines += [f"   rule: {rule}" for rule in sec.rules]
        lines.append(f"{'item':{wide[0]}s}  {'published':>{wide[1]}s}  {'ours':>{wide[2]}s}  {'rel.err':>{wide[3]}s}  verdict")
        last_note = None
        for r, (item, pub, ours, err) in zip(sec.rows, cells):
            if len(pub) > wide[1] or len(ours) > wide[2]:
                lines.append(f"{item:{wide[0]}s}  {'':>{wide[1]}s}  {'':>{wide[2]}s}  {err:>{wide[3]}s}  {r.verdict}")
                lines += _matrix_lines(pub, ours)
            else:
                lines.append(f"{item:{wide[0]}s}  {pub:>{wide[1]}s}  {ours:>{wide[2]}s}  {err:>{wide[3]}s}  {r.verdict}")
            if r.note and r.note != last_note:
                lines.append(f"    ({r.note})")
            last_note = r.note
    return "\n".join(lines)


def _matrix_lines(pub: str, ours: str) -> list[str]:
    """Two gains (``compare_gain``'s ``[a b; c d]``) or long texts, one under the other, columns aligned."""
    if not (pub.startswith("[") and ours.startswith("[")):
        return [f"    published  {pub}", f"    ours       {ours}"]
    rows = {k: [row.split() for row in v.strip("[]").split("; ")] for k, v in (("published", pub), ("ours", ours))}
    width = max(len(x) for m in rows.values() for row in m for x in row)
    return [f"    {k if i == 0 else '':10s} " + " ".join(f"{x:>{width}s}" for x in row)
            for k in ("published", "ours") for i, row in enumerate(rows[k])]


def format_markdown(sections: dict[str, Section]) -> str:
    """The same as Markdown tables, to paste."""
    lines = ["| verdict | meaning |", "|---|---|"] + [f"| {v} | {VERDICT_NOTES[v]} |" for v in (*VERDICTS, OURS_ONLY)]
    for name, sec in sections.items():
        lines += ["", f"### {name}", "", f"{counts(sec.rows)}.", ""]
        lines += [f"- {rule}" for rule in sec.rules]
        lines += ["", "| item | published | ours | rel. err | verdict | note |", "|---|---:|---:|---:|---|---|"]
        for r in sec.rows:
            item, pub, ours, err = (c.replace("|", "\\|") for c in _cells(r))
            lines.append(f"| {item} | {pub} | {ours} | {err} | {r.verdict} | {r.note.replace('|', '/')} |")
    return "\n".join(lines) + "\n"
