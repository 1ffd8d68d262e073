"""A campaign's summaries: per controller, the worst case of each metric and the case that sets it
(also over the runs where the bound held), percentiles, where the bound held, and the smallest
parameter deviation at which a run diverged.

A worst case that several controllers share because none of them acts there (their actuator at 0%:
every controller is the passive plant) is named in a note, so that equal "worst" values are not
read as equal controllers.
"""
from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..metrics import CORNERS, corner_name
from .parse import Campaign

SUMMARY_METRICS = ("peak_body_acceleration", "rms_body_acceleration", "iso_wk_rms", "peak_travel",
                   "dynamic_load_ratio", "lift_off_time", "peak_actuator_force", "saturation_time",
                   "measured_cost")
# field: (short header, unit, scale from the CSV's SI value to the unit)
SUMMARY_UNITS = {"peak_body_acceleration": ("acc pk", "m/s^2", 1.0), "rms_body_acceleration": ("acc rms", "m/s^2", 1.0),
                 "iso_wk_rms": ("a_w Wk rms", "m/s^2", 1.0), "peak_travel": ("travel pk", "mm", 1e3),
                 "dynamic_load_ratio": ("DLR", "1", 1.0), "lift_off_time": ("lift-off", "s", 1.0),
                 "peak_actuator_force": ("F dyn pk", "N", 1.0), "saturation_time": ("sat", "s", 1.0),
                 "measured_cost": ("cost", "1", 1.0)}


def number(v) -> float:
    """A results cell as a float; NaN where it is empty or not a number."""
    try:
        return float(v)
    except (TypeError, ValueError):
        return float("nan")


def case_name(r: dict) -> str:
    """A results row's case in words: point, fault, road and physics switches that differ from the default."""
    parts = [str(r["point"])]
    if r.get("fault_actuator"):
        e = number(r["fault_efficiency"])
        t = number(r["fault_time"])
        at = "" if not t else f" from {t:g} s"
        who = corner_name(r["fault_actuator"]) if r["fault_actuator"] in CORNERS else r["fault_actuator"]
        parts.append(f"actuator {who} {'failed' if e == 0 else f'at {e:.0%}'}{at}")
    parts += [f"road {k[5:]} = {r[k]}" for k in r if k.startswith("road_") and r[k] not in ("", None)]
    parts += [f"{k} off" for k in ("unilateral_tyre", "travel_limits") if r.get(k) is False]
    if r.get("tyre") not in (None, "", "point"):
        parts.append(f"{r['tyre']} tyre{', rolling' if r.get('rolling') is True else ''}")
    return ", ".join(parts)


def _worst(rs: list[dict], mname: str) -> dict | None:
    vals = np.array([number(r[mname]) for r in rs])
    ok = np.isfinite(vals)
    if not ok.any():
        return None
    i = int(np.argmax(np.where(ok, vals, -np.inf)))
    v = vals[ok]
    return {"worst": float(vals[i]), "p50": float(np.percentile(v, 50)), "p95": float(np.percentile(v, 95)),
            "worst_point": rs[i]["point"], "worst_case": case_name(rs[i]),
            "worst_efficiency": number(rs[i]["fault_efficiency"]) if rs[i].get("fault_actuator") else None}


def summarize(rows: list[dict], c: Campaign) -> dict:
    """Per controller: worst case and percentiles of each metric, the bound, stability margin."""
    out = {}
    for ctl in c.controllers:
        rs = [r for r in rows if r["controller"] == ctl.name]
        stable = [r for r in rs if r["stable"] is True]
        held_rows = [r for r in stable if r["bound_held"] is True]
        s: dict[str, Any] = {"kind": ctl.kind, "source": ctl.source, "runs": len(rs), "diverged": len(rs) - len(stable)}
        s["where_bound_held"] = {}
        for mname in SUMMARY_METRICS:
            w = _worst(stable, mname)
            if w:
                s[mname] = w
            h = _worst(held_rows, mname)
            if h:
                s["where_bound_held"][mname] = h
        held = [r["bound_held"] for r in rs if isinstance(r["bound_held"], bool)]
        s["bound"] = next((number(r["bound"]) for r in rs if math.isfinite(number(r["bound"]))), None)
        s["bound_checked_runs"] = len(held)
        s["bound_held_fraction"] = (sum(held) / len(held)) if held else None
        violated = [number(r["distance"]) for r in rs if r["bound_held"] is False]
        s["first_bound_violation_distance"] = min(violated) if violated else None
        bad = [number(r["distance"]) for r in rs if r["stable"] is not True]
        s["first_unstable_distance"] = min(bad) if bad else None
        good = [number(r["distance"]) for r in stable if not bad or number(r["distance"]) < min(bad)]
        s["max_stable_distance_before"] = max(good) if good else None
        tiers = by_tyre(rs)
        if len(tiers) > 1:
            s["by_tyre"] = tiers
        out[ctl.name] = s
    notes = shared_worst_notes(rows, out)
    for s in out.values():
        s["notes"] = notes
    return out


def by_tyre(rs: list[dict]) -> dict:
    """Per tyre tier (where a campaign sweeps it): bound held, the largest cost over the bound and where, and
    the cost against the point tyre's on the same point and road (the other tiers' enveloping)."""
    tier = lambda r: (r.get("tyre") or "point") + (" rolling" if r.get("rolling") is True else "")
    case = lambda r: (r["point"], r.get("fault_actuator"), r.get("fault_efficiency"),
                      *(r[k] for k in sorted(r) if k.startswith("road_")))
    point_cost = {case(r): number(r["measured_cost"]) for r in rs if tier(r) == "point"}
    out = {}
    for t in sorted({tier(r) for r in rs}, key=lambda t: (t != "point", t)):
        mine = [r for r in rs if tier(r) == t]
        held = [r["bound_held"] for r in mine if isinstance(r["bound_held"], bool)]
        ratio = [(number(r["measured_cost"]) / number(r["bound"]), r) for r in mine
                 if math.isfinite(number(r["measured_cost"]) / number(r["bound"]))]
        entry = {"runs": len(mine), "bound_held_fraction": sum(held) / len(held) if held else None}
        if ratio:
            worst, r = max(ratio, key=lambda p: p[0])
            entry.update(max_cost_over_bound=worst, at=case_name(r))
        against = [(number(r["measured_cost"]) / point_cost[case(r)], r) for r in mine
                   if t != "point" and case(r) in point_cost and point_cost[case(r)] > 0]
        against = [p for p in against if math.isfinite(p[0])]
        if against:
            (lo, r_lo), (hi, r_hi) = min(against, key=lambda p: p[0]), max(against, key=lambda p: p[0])
            entry.update(cost_vs_point_min=lo, cost_vs_point_min_at=case_name(r_lo), cost_vs_point_max=hi,
                         cost_vs_point_max_at=case_name(r_hi))
        out[t] = entry
    return out


def shared_worst_notes(rows: list[dict], summaries: dict) -> list[str]:
    """Notes on the worst cases that controllers share because their actuator is at 0% there."""
    notes = []
    for m in SUMMARY_METRICS:
        idle = [n for n, s in summaries.items() if s.get(m) and s[m]["worst_efficiency"] == 0.0]
        if not idle:
            continue
        values = {round(summaries[n][m]["worst"], 12) for n in idle}
        what = SUMMARY_UNITS[m][0]
        _, unit, scale = SUMMARY_UNITS[m]
        alone = [n for n in idle if _best_active(rows, n, m) is not None]
        tail = "; with the actuator working (above 0%) their worst is " + ", ".join(
            f"{n} {_best_active(rows, n, m) * scale:.4g} {unit}" for n in alone) if alone else ""
        passive = [n for n, s in summaries.items() if n not in idle and s.get(m) and s[m]["worst_efficiency"] is None
                   and round(s[m]["worst"], 12) in values]
        also = f" (and equal to the passive baseline's, {', '.join(passive)})" if passive else ""
        if len(idle) > 1 and len(values) == 1:
            notes.append(f"{what}: the worst case of {', '.join(idle)} is the same run condition at 0% efficiency, "
                         f"where no controller acts (each is the passive plant), so their worst values are equal"
                         f"{also}{tail}")
        else:
            notes.append(f"{what}: the worst case of {', '.join(idle)} is at 0% efficiency, where the controller "
                         f"does not act{tail}")
    return notes


def _best_active(rows: list[dict], controller: str, m: str) -> float | None:
    """The worst of ``m`` over the controller's stable runs with its actuator above 0%."""
    vals = [number(r[m]) for r in rows if r["controller"] == controller and r["stable"] is True
            and r.get("fault_actuator") and number(r["fault_efficiency"]) > 0]
    vals = [v for v in vals if math.isfinite(v)]
    return max(vals) if vals else None


def format_summary(summaries: dict, c: Campaign) -> str:
    folded = ("" if c.passive_variants is None or len(c.passive_variants) == len(c.variants) else
              f" (the passive: {len(c.passive_variants)} case(s), see the note)")
    lines = [f"campaign {c.name}: {c.model}, {len(c.controllers)} controller(s) x {len(c.variants)} case(s) "
             f"x {len(c.points)} point(s) = {c.n_simulations} simulations{folded}"]
    lines += [f"note: {n}" for n in c.notes]
    lines.append("controllers: " + "; ".join(f"{ctl.name} ({ctl.kind}{': ' + ctl.source if ctl.source else ''})"
                                             for ctl in c.controllers))
    w = max(10, *(len(n) for n in summaries))
    heads = [SUMMARY_UNITS[m] for m in SUMMARY_METRICS]
    lines.append(f"{'controller':<{w}} {'runs':>5} {'div':>4} " + " ".join(f"{h:>17}" for h, _, _ in heads)
                 + "   bound held                 unstable at")
    lines.append(f"{'':<{w}} {'':>5} {'':>4} " + " ".join(f"{f'worst/p95 ({u})':>17}" for _, u, _ in heads))
    for name, s in summaries.items():
        cells = []
        for m in SUMMARY_METRICS:
            v, scale = s.get(m), SUMMARY_UNITS[m][2]
            cells.append(f"{v['worst'] * scale:8.4g}/{v['p95'] * scale:<8.4g}" if v else f"{'-':>17}")
        held = "-" if s["bound_held_fraction"] is None else f"{s['bound_held_fraction'] * 100:.0f}% of {s['bound_checked_runs']}"
        if s["first_bound_violation_distance"] is not None:
            held += f" (fails at {s['first_bound_violation_distance'] * 100:.0f}%)"
        unstable = "never" if s["first_unstable_distance"] is None else f"{s['first_unstable_distance'] * 100:.0f}%"
        lines.append(f"{name:<{w}} {s['runs']:>5} {s['diverged']:>4} " + " ".join(cells) + f"   {held:<26} {unstable:>11}")
    lines.append("cost = sqrt(int z'z)/a (step designs); F dyn = strut force minus its static part; fails at / "
                 "unstable at = smallest relative parameter deviation max|v/nominal - 1| of a run over the bound / "
                 "diverged")
    lines.append("worst cases (the case that sets each controller's worst; and where the bound held):")
    for name, s in summaries.items():
        for m in SUMMARY_METRICS:
            v = s.get(m)
            if not v:
                continue
            h, u, scale = SUMMARY_UNITS[m]
            held = s["where_bound_held"].get(m)
            extra = "" if not held else f"; where the bound held {held['worst'] * scale:.4g} at {held['worst_case']}"
            where = "in every run" if v["worst"] == 0 and v["p95"] == 0 else f"at {v['worst_case']}"
            lines.append(f"  {name:<{w}} {f'{h} ({u})':<18} {v['worst'] * scale:9.4g} {where}{extra}")
    tiers = [(name, s["by_tyre"]) for name, s in summaries.items() if s.get("by_tyre")]
    if tiers:
        lines.append("by tyre tier (cost/bound: the largest measured cost over the bound; cost vs point: the cost "
                     "over the point tyre's on the same point and road):")
    for name, by in tiers:
        for t, e in by.items():
            held = "-" if e["bound_held_fraction"] is None else f"{e['bound_held_fraction'] * 100:.0f}%"
            line = f"  {name:<{w}} {t:<8} {e['runs']:>4} runs, bound held {held}"
            if "max_cost_over_bound" in e:
                line += f", cost/bound <= {e['max_cost_over_bound']:.3g} ({e['at']})"
            if "cost_vs_point_max" in e:
                line += (f"; cost vs point {e['cost_vs_point_min']:.3g} ({e['cost_vs_point_min_at']}) to "
                         f"{e['cost_vs_point_max']:.3g} ({e['cost_vs_point_max_at']})")
            lines.append(line)
    lines += [f"note: {n}" for n in next(iter(summaries.values()), {}).get("notes", [])]
    return "\n".join(lines)
