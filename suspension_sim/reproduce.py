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
from typing import Callable, Iterable

import numpy as np

from . import analysis
from .comparison import CONTROLLERS, Row, compare, truncated
from .design import build_design, run_design
from .errors import InfeasibleDesign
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


def table_rows(label: str, ours: list[float], published: list[float], order, check: Callable[[float, float], bool],
               how: str) -> list[Row]:
    """Vertex-by-vertex rows (nominal last).  Without a known order, sorted values are compared."""
    vert, nominal = ours[:-1], ours[-1]
    pub_vert, pub_nom = published[:-1], published[-1]
    if order is not None:
        pairs = [(f"{label} vertex {j + 1}", pub_vert[j], vert[i]) for j, i in enumerate(order)]
        note = how
    else:
        pairs = [(f"{label} sorted #{j + 1}", p, o) for j, (p, o) in enumerate(zip(sorted(pub_vert), sorted(vert)))]
        note = how + "; thesis vertex order not identified, sorted values compared"
    pairs.append((f"{label} nominal", pub_nom, nominal))
    return [compare(item, p, o, check(o, p), note) for item, p, o in pairs]


def _norm_list(problem, K, kind: str) -> list[float]:
    return [getattr(norms_of(v, K), kind) for v in problem.vertices] + [getattr(norms_of(problem.nominal, K), kind)]


def _gain_rows(label, K_ours, K_published, scale=1.0, rtol=1e-3) -> list[Row]:
    """Gains printed as -K, rounded: compare entrywise against the largest entry."""
    ours = -np.atleast_2d(K_ours) / scale
    pub = np.atleast_2d(np.array(K_published, dtype=float))
    err = np.abs(ours - pub).max() / np.abs(pub).max()
    return [Row(label, str(pub.round(6).tolist()), str(ours.round(2 if scale != 1 else 0).tolist()), float(err),
                "reproduces" if err <= rtol else "does not reproduce",
                f"printed -K{' x %g' % scale if scale != 1 else ''}, max entry error relative to the largest entry")]


def _design_rows(model: str, tag: str, label: str, norm: str, lqr, bound_ok, match, match_note: str,
                 lqr_table: bool = True):
    """A published guaranteed-cost design: its bound row, then its table of vertex norms (and LQR's).

    ``bound_ok(ours, published)`` and ``match(ours, published)`` decide each verdict; an H-infinity
    design's notes add the exact nominal optimum, below which no printed norm can be.  Returns the rows
    and the artifact.
    """
    spec = _spec(f"thesis_{model}_{tag}")
    design = build_design(spec)
    art = run_design(spec)
    p = THESIS[model][tag]
    order = thesis_order(design.polytope, f"thesis-{model}")
    if norm == "hinf":
        gmin, note = _infimum_note(design.problem)
        bound_note, art_note, kind = "gamma, Thm 3.6.3; " + note, \
            f"{match_note}; no gain gives a nominal norm below {gmin:.4f}", "Hinf"
    else:
        bound_note, art_note, kind = "sqrt(Tr Z), Thm 3.5.2", match_note, "H2"
    rows = [compare(label, p["bound"], round(art.bound, 4), bound_ok(art.bound, p["bound"]), bound_note)]
    rows += table_rows(f"table {p['table']} {kind}", _norm_list(design.problem, art.gain, norm), p[norm], order,
                       match, art_note)
    if lqr_table:
        rows += table_rows(f"table {p['table']} LQR{' Hinf' if norm == 'hinf' else ''}",
                           _norm_list(design.problem, lqr.gain, norm), p["lqr"], order, match, match_note)
    return rows, art


def _truncated_match(o, q) -> bool:
    return truncated(o, 2) == q


def _within(tol: float):
    return lambda o, q: abs(o - q) / q <= tol


def quarter_rows(progress=print) -> list[Row]:
    pub = THESIS["quarter"]
    lqr = run_design(_spec("thesis_quarter_lqr"))
    rows = _gain_rows("LQR gain (5.8)", lqr.gain, pub["K_lqr"])
    for tag, unc, eq in (("h2gc_20", "±20%", "5.8"), ("h2gc_50", "±50%", "5.9")):
        progress(f"thesis quarter H2 guaranteed cost {unc}")
        design_rows, art = _design_rows("quarter", tag, f"H2 guaranteed-cost bound {unc}", "h2", lqr,
                                        lambda o, q: round(o, 4) == q, _truncated_match, "truncated to 2 decimals")
        rows += design_rows[:1] + _gain_rows(f"H2 gain {unc} ({eq})", art.gain, pub[tag]["K"]) + design_rows[1:]
    for tag, unc in (("hinfgc_20", "±20%"), ("hinfgc_50", "±50%")):
        progress(f"thesis quarter H-infinity guaranteed cost {unc}")
        rows += _design_rows("quarter", tag, f"H-infinity guaranteed-cost bound {unc}", "hinf", lqr,
                             lambda o, q: abs(o - q) <= 0.005, _truncated_match, "truncated to 2 decimals")[0]
    rows += _quarter_mixed_rows(progress)
    return rows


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
        art = run_design(spec)
        ours = round(art.bound, 2)
    except InfeasibleDesign:
        ours = "infeasible"
    return [compare(f"mixed H2/Hinf bound (gamma = {p['gamma']})", p["bound"], ours,
                    not isinstance(ours, str) and abs(ours - p["bound"]) / p["bound"] < 0.01,
                    f"Thm 3.6.1 at every vertex; the smallest gamma any quadratically-stabilizing gain "
                    f"certifies on this polytope is {gc.bound:.4f} (Thm 3.6.3)")]


def half_rows(progress=print) -> list[Row]:
    pub = THESIS["half"]
    lqr = run_design(_spec("thesis_half_lqr"))
    rows = _gain_rows("half-car LQR gain (5.18)", lqr.gain, pub["K_lqr"], scale=1e4, rtol=0.02)
    within_1 = lambda o, q: abs(o - q) / q < 0.01
    for tag, unc in (("h2gc_20", "±20%"), ("h2gc_50", "±50%")):
        progress(f"thesis half H2 guaranteed cost {unc}")
        rows += _design_rows("half", tag, f"half-car H2 guaranteed-cost bound {unc}", "h2", lqr, within_1,
                             _within(0.05), "within 5%")[0]
    for tag, unc in (("hinfgc_20", "±20%"), ("hinfgc_50", "±50%")):
        progress(f"thesis half H-infinity guaranteed cost {unc}")
        rows += _design_rows("half", tag, f"half-car H-infinity guaranteed-cost bound {unc}", "hinf", lqr,
                             within_1, _within(0.05), "within 5%", lqr_table=False)[0]
    return rows


def full_rows(progress=print) -> list[Row]:
    p = THESIS["full"]["h2gc_50"]
    progress("thesis full car H2 guaranteed cost ±50% (16 vertices)")
    spec = _spec("thesis_full_h2gc_50")
    art = run_design(spec)
    # The bound's LMI varies B1 per vertex; the printed table uses the nominal B1.
    design = build_design(dataclasses.replace(spec, uncertain_disturbance=False))
    lqr = run_design(_spec("thesis_full_lqr"))
    order = thesis_order(design.polytope, "thesis-full")
    rows = [compare("full-car H2 guaranteed-cost bound ±50%", p["bound"], round(art.bound, 2),
                    abs(art.bound - p["bound"]) / p["bound"] < 0.01,
                    f"sqrt(Tr Z), Thm 3.5.2; solver {art.solver['status']} in {art.solver['seconds']:.2f} s")]
    within = lambda o, q: abs(o - q) / q <= 0.01
    rows += table_rows("table 5.11 H2", _norm_list(design.problem, art.gain, "h2"), p["h2"], order, within, "within 1%")
    rows += table_rows("table 5.11 LQR", _norm_list(design.problem, lqr.gain, "h2"), p["lqr"], order, within, "within 1%")
    return rows


SECTIONS = {"thesis-quarter": quarter_rows, "thesis-half": half_rows, "thesis-full": full_rows}


def reproduce(which: str = "all", progress=print) -> dict[str, list[Row]]:
    """Recompute the seeds' results: ``which`` is ``thesis``, ``paper`` or ``all``."""
    out: dict[str, list[Row]] = {}
    if which in ("thesis", "all"):
        for name, fn in SECTIONS.items():
            out[name] = fn(progress)
    if which in ("paper", "all"):
        out["paper"] = paper_rows(progress)
    return out


def format_table(sections: dict[str, Iterable[Row]]) -> str:
    lines = []
    for name, rows in sections.items():
        rows = list(rows)
        ok = sum(r.verdict == "reproduces" for r in rows)
        lines.append(f"\n== {name}: {ok}/{len(rows)} reproduce")
        lines.append(f"{'item':44s} {'published':>14s} {'ours':>14s} {'rel.err':>9s}  verdict")
        for r in rows:
            pub = r.published if isinstance(r.published, str) else f"{r.published:.6g}"
            ours = r.ours if isinstance(r.ours, str) else f"{r.ours:.6g}"
            err = "" if r.rel_error is None else f"{r.rel_error:.2e}"
            if len(pub) > 14 or len(ours) > 14:
                lines.append(f"{r.item:44s} {err:>9s}  {r.verdict}\n    published {pub}\n    ours      {ours}")
            else:
                lines.append(f"{r.item:44s} {pub:>14s} {ours:>14s} {err:>9s}  {r.verdict}")
            if r.note and (r.verdict != "reproduces" or "vertex 1" in r.item or "sorted #1" in r.item or "bound" in r.item):
                lines.append(f"    ({r.note})")
    return "\n".join(lines)
