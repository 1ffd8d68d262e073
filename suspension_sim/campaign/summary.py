"""A campaign's summaries: per controller, the worst case and percentiles of each metric, where the
bound held, and the smallest parameter deviation at which a run diverged."""
from __future__ import annotations

import math
from typing import Any

import numpy as np

from .parse import Campaign

SUMMARY_METRICS = ("peak_body_acceleration", "rms_body_acceleration", "iso_wk_rms", "peak_travel",
                   "dynamic_load_ratio", "lift_off_time", "peak_actuator_force", "saturation_time",
                   "measured_cost")


def number(v) -> float:
    """A results cell as a float; NaN where it is empty or not a number."""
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
            vals = np.array([number(r[mname]) for r in stable])
            vals = vals[np.isfinite(vals)]
            if vals.size:
                worst = max(stable, key=lambda r: number(r[mname]) if math.isfinite(number(r[mname])) else -np.inf)
                s[mname] = {"worst": float(vals.max()), "p50": float(np.percentile(vals, 50)),
                            "p95": float(np.percentile(vals, 95)), "worst_point": worst["point"]}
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


