"""A campaign's plots: each metric against each swept parameter and, where the campaign derates an
actuator, against its efficiency; the LMI bound against the measured cost; pass/fail over the first
two parameters; and ``report.html``, all of it in one self-contained file.

Every axis has a name and a unit.  A controller is a colour and the fault level (the actuator's
efficiency) a marker shape, each with its legend; the passive baseline is drawn last, as hollow
black markers, so that it is never hidden.  A derating campaign gets one curve per controller of the
worst case (over points, roads and other cases) against efficiency, the median dashed.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .. import canvas
from .parse import Campaign
from .summary import number, summarize

PLOT_METRICS = ("iso_wk_rms", "peak_body_acceleration", "peak_travel", "dynamic_load_ratio",
                "peak_actuator_force", "measured_cost")
# field: (what, unit, scale from the CSV's SI value to the unit)
METRIC_AXES = {
    "peak_body_acceleration": ("peak body acceleration", "m/s²", 1.0),
    "rms_body_acceleration": ("RMS body acceleration", "m/s²", 1.0),
    "iso_wk_rms": ("ISO 2631-1 Wk-weighted RMS body acceleration a_w", "m/s²", 1.0),
    "peak_travel": ("peak suspension travel", "mm", 1e3),
    "peak_tyre_deflection": ("peak tyre deflection", "mm", 1e3),
    "dynamic_load_ratio": ("dynamic tyre load ratio max|F - F_static|/F_static", "1", 1.0),
    "lift_off_time": ("time with a wheel off the road", "s", 1.0),
    "peak_actuator_force": ("peak dynamic actuator force |F - F_static|", "N", 1.0),
    "rms_actuator_force": ("RMS dynamic actuator force", "N", 1.0),
    "saturation_time": ("time at the force limit", "s", 1.0),
    "measured_cost": ("measured cost sqrt(∫z'z dt)/a", "1", 1.0),
}
MARKERS = ("o", "s", "^", "v", "D", "P", "X", "<", ">", "h")


def axis_label(metric: str) -> str:
    what, unit, _ = METRIC_AXES[metric]
    return f"{what} ({unit})"


def _parameter_label(model: str, p: str) -> str:
    from ..parameters import parameter_set
    unit = parameter_set(model)[p].unit if p in parameter_set(model) else "1"
    return f"{p} ({unit})"


def _value(r: dict, metric: str) -> float:
    return number(r[metric]) * METRIC_AXES[metric][2]


def _efficiency(r: dict) -> float | None:
    """The derated actuator's efficiency of a row; None where the row has no fault (the passive)."""
    return number(r["fault_efficiency"]) if r.get("fault_actuator") else None


class _Style:
    """A controller's colour, a fault level's marker; the passive is hollow black and drawn last."""

    def __init__(self, rows: list[dict], names: list[str], passive: set[str]):
        active = [n for n in names if n not in passive]
        tab10 = canvas.colours("tab10")
        self.colour = {n: tab10[i % 10] + (1.0,) for i, n in enumerate(active)} | {n: "k" for n in passive}
        self.passive = passive
        levels = sorted({e for r in rows if (e := _efficiency(r)) is not None}, reverse=True)
        self.levels = levels if len(levels) > 1 or (levels and levels[0] != 1.0) else []
        self.marker = {e: MARKERS[i % len(MARKERS)] for i, e in enumerate(self.levels)}
        self.order = active + [n for n in names if n in passive]

    def scatter(self, ax, n: str, rs: list[dict], x, y) -> None:
        groups = {}
        for r, xi, yi in zip(rs, x, y):
            groups.setdefault(self.marker.get(_efficiency(r), "o"), []).append((xi, yi))
        for marker, pts in groups.items():
            xs, ys = zip(*pts)
            if n in self.passive:
                ax.scatter(xs, ys, s=34, marker=marker, facecolors="none", edgecolors="k", linewidths=1.0,
                           zorder=5)
            else:
                ax.scatter(xs, ys, s=14, marker=marker, color=self.colour[n], alpha=0.8, zorder=3)

    def legend(self, fig, extra: list | None = None) -> None:
        from matplotlib.lines import Line2D
        hs = [Line2D([], [], ls="", marker="o", markersize=5, color=self.colour[n],
                     markerfacecolor="none" if n in self.passive else self.colour[n],
                     label=f"{n} (passive baseline, no command to derate)" if n in self.passive else n)
              for n in self.order]
        hs += [Line2D([], [], ls="", marker=self.marker[e], markersize=5, color="0.35",
                      label=f"actuator at {e:.0%}" + (" (controller inactive)" if e == 0 else ""))
               for e in self.levels]
        hs += extra or []
        fig.legend(handles=hs, loc="lower center", ncol=min(4, len(hs)), frameon=False, fontsize=7)


def _layout(fig) -> None:
    fig.canvas.draw()
    h = sum(leg.get_window_extent().height for leg in fig.legends) / fig.dpi / fig.get_figheight()
    fig.tight_layout(rect=(0, min(0.5, h + 0.01), 1, 1))


def _grid(n: int, title: str):
    cols = min(3, n)
    rows = int(math.ceil(n / cols))
    fig, axes = canvas.subplots(rows, cols, figsize=(4.0 * cols, 3.1 * rows + 1.1), squeeze=False)
    for k in range(n, rows * cols):
        axes[k // cols][k % cols].axis("off")
    fig.suptitle(title, fontsize=10)
    return fig, [axes[k // cols][k % cols] for k in range(n)]


def make_plots(rows: list[dict], c: Campaign, directory: Path, html: bool = False) -> list[Path]:
    """Write the plots (and with ``html``, ``report.html``: them inline, the tables) into ``directory``;
    return the files written."""
    directory.mkdir(parents=True, exist_ok=True)
    from ..html_report import png_bytes, write_file
    written, pngs = [], {}
    for name, fig in figures(rows, c).items():
        pngs[name] = png_bytes(fig, dpi=90, house=False)
        written.append(write_file(directory / f"{name}.png", pngs[name]))
    if html:
        written.append(write_file(directory / "report.html", campaign_html(rows, c, pngs)))
    return written


def figures(rows: list[dict], c: Campaign) -> dict:
    """The campaign's figures by file name, in matplotlib's default style (pyplot never holds them; save
    them with ``html_report.png_bytes(fig, house=False)``)."""
    with canvas.style(house=False):
        return _figures(rows, c)


def _figures(rows: list[dict], c: Campaign) -> dict:
    names = [ctl.name for ctl in c.controllers]
    style = _Style(rows, names, {ctl.name for ctl in c.controllers if ctl.kind == "passive"})
    metrics_ = [m for m in PLOT_METRICS if any(math.isfinite(number(r[m])) for r in rows)]
    figures: dict = {}
    for p in c.parameters:
        figures[f"metric_vs_{p}"] = _metric_vs_parameter(rows, c, p, metrics_, style)
    if style.levels:
        figures["metric_vs_efficiency"] = _metric_vs_efficiency(rows, c, metrics_, style)
    measured = [r for r in rows if math.isfinite(number(r["measured_cost"])) and math.isfinite(number(r["bound"]))]
    if measured:
        figures["bound_vs_measured"] = _bound_vs_measured(measured, style)
    if len(c.parameters) >= 2:
        p, q = c.parameters[:2]
        figures[f"passfail_{p}_{q}"] = _passfail(rows, c, p, q, names)
    return figures


def _metric_vs_parameter(rows, c, p, metrics_, style):
    fig, axes = _grid(len(metrics_), f"Campaign {c.name}: each run's metrics against {p} "
                      "(controllers side by side at each value)")
    xs = [number(r[f"param_{p}"]) for r in rows]
    span = (max(xs) - min(xs)) or abs(max(xs)) or 1.0
    dodge = {n: (k - (len(style.order) - 1) / 2) * 0.012 * span for k, n in enumerate(style.order)}
    for ax, m in zip(axes, metrics_):
        for n in style.order:
            rs = [r for r in rows if r["controller"] == n and r["stable"] is True]
            style.scatter(ax, n, rs, [number(r[f"param_{p}"]) + dodge[n] for r in rs], [_value(r, m) for r in rs])
            bad = [r for r in rows if r["controller"] == n and r["stable"] is not True]
            if bad:
                ax.scatter([number(r[f"param_{p}"]) for r in bad], [0.0] * len(bad), marker="x", color="red",
                           zorder=6)
        ax.set_xlabel(_parameter_label(c.model, p))
        ax.set_ylabel(axis_label(m), fontsize=7)
        ax.set_title(METRIC_AXES[m][0], fontsize=8)
    from matplotlib.lines import Line2D
    extra = [Line2D([], [], ls="", marker="x", color="red", label="diverged (drawn at 0)")] if any(
        r["stable"] is not True for r in rows) else []
    style.legend(fig, extra)
    _layout(fig)
    return fig


def _metric_vs_efficiency(rows, c, metrics_, style):
    """Per controller, the worst case (solid) and the median (dashed) of each metric against efficiency."""
    fig, axes = _grid(len(metrics_), f"Campaign {c.name}: metrics against the derated actuator's efficiency "
                      "(worst over points and roads, solid; median, dashed)")
    for ax, m in zip(axes, metrics_):
        for n in style.order:
            rs = [r for r in rows if r["controller"] == n and r["stable"] is True and math.isfinite(number(r[m]))]
            if n in style.passive:
                if rs:
                    ax.axhline(max(_value(r, m) for r in rs), color="k", ls=":", lw=1.2, zorder=5)
                continue
            levels = sorted({_efficiency(r) for r in rs if _efficiency(r) is not None})
            if not levels:
                continue
            worst = [max(_value(r, m) for r in rs if _efficiency(r) == e) for e in levels]
            median = [float(np.median([_value(r, m) for r in rs if _efficiency(r) == e])) for e in levels]
            x = [100 * e for e in levels]
            ax.plot(x, worst, color=style.colour[n], lw=1.4, zorder=3)
            ax.plot(x, median, color=style.colour[n], lw=0.9, ls="--", zorder=3)
            for xi, yi, e in zip(x, worst, levels):
                ax.scatter([xi], [yi], marker=style.marker.get(e, "o"), color=style.colour[n], s=22, zorder=4)
        if 0.0 in style.levels:
            ax.axvspan(-3, 3, color="0.9", zorder=0)
        ax.set_xlabel("actuator efficiency (%)")
        ax.set_ylabel(axis_label(m), fontsize=7)
        ax.set_title(METRIC_AXES[m][0], fontsize=8)
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch
    extra = [Line2D([], [], color="0.3", lw=1.4, label="worst case"),
             Line2D([], [], color="0.3", lw=0.9, ls="--", label="median"),
             Line2D([], [], color="k", ls=":", lw=1.2, label="passive baseline, worst")]
    if 0.0 in style.levels:
        extra.append(Patch(color="0.9", label="0%: every controller inactive (the bench is passive)"))
    style.legend(fig, extra)
    _layout(fig)
    return fig


def _bound_vs_measured(measured, style):
    fig, ax = canvas.subplots(1, 1, figsize=(6.0, 5.2))
    for n in style.order:
        rs = [r for r in measured if r["controller"] == n]
        if rs:
            style.scatter(ax, n, rs, [number(r["bound"]) for r in rs], [number(r["measured_cost"]) for r in rs])
    top = max(max(number(r["bound"]), number(r["measured_cost"])) for r in measured)
    from matplotlib.lines import Line2D
    ax.plot([0, top], [0, top], "k--", lw=0.8)
    ax.set_xlabel("LMI guaranteed-cost bound (1)")
    ax.set_ylabel(axis_label("measured_cost"))
    ax.set_title("measured cost against the bound: below the dashed line, the bound holds", fontsize=9)
    style.legend(fig, [Line2D([], [], color="k", ls="--", lw=0.8, label="measured = bound")])
    _layout(fig)
    return fig


def _passfail(rows, c, p, q, names):
    from matplotlib.lines import Line2D
    fig, axes = canvas.subplots(1, len(names), figsize=(3.6 * len(names), 3.6), squeeze=False)
    styles = {"pass": dict(marker="o", color="tab:green"), "bound exceeded": dict(marker="s", color="tab:orange"),
              "diverged": dict(marker="x", color="tab:red")}
    for ax, n in zip(axes[0], names):
        for r in (r for r in rows if r["controller"] == n):
            kind = "diverged" if r["stable"] is not True else "bound exceeded" if r["bound_held"] is False else "pass"
            ax.scatter(number(r[f"param_{p}"]), number(r[f"param_{q}"]), s=16, **styles[kind])
        ax.set_xlabel(_parameter_label(c.model, p))
        ax.set_ylabel(_parameter_label(c.model, q))
        ax.set_title(n, fontsize=9)
    fig.suptitle(f"Campaign {c.name}: where each controller passes", fontsize=10)
    fig.legend(handles=[Line2D([], [], ls="", label=k, **v) for k, v in styles.items()], loc="lower center",
               ncol=3, frameon=False, fontsize=7)
    _layout(fig)
    return fig


# ---------------------------------------------------------------- HTML

def campaign_html(rows: list[dict], c: Campaign, pngs: dict) -> str:
    """The campaign in one self-contained page: description, notes, summaries, plots, controllers."""
    from ..html_report import Document
    from .summary import SUMMARY_METRICS
    summaries = summarize(rows, c)
    doc = Document(f"suspension-sim campaign: {c.name}")
    if c.description:
        doc.paragraph(c.description)
    doc.items([f"model {c.model}; {len(c.controllers)} controller(s) x {len(c.variants)} case(s) x "
               f"{len(c.points)} point(s) = {c.n_simulations} simulations; {len(rows)} rows in results.csv",
               *c.notes, *next(iter(summaries.values()), {}).get("notes", [])])
    doc.heading("Worst cases per controller")
    head = ["controller", "metric", "worst", "p95", "the case that sets it", "worst where the bound held",
            "its case"]
    body = []
    for n, s in summaries.items():
        for m in SUMMARY_METRICS:
            v = s.get(m)
            if not v:
                continue
            scale, held = METRIC_AXES[m][2], s.get("where_bound_held", {}).get(m)
            case = "every run (0 in all)" if v["worst"] == 0 and v["p95"] == 0 else v["worst_case"]
            body.append([n, axis_label(m), f"{v['worst'] * scale:.4g}", f"{v['p95'] * scale:.4g}", case,
                         "-" if not held else f"{held['worst'] * scale:.4g}", "-" if not held else held["worst_case"]])
    doc.table(head, body, caption="over the stable runs; p95 = 95th percentile", name="worst")
    doc.heading("Bound and stability per controller")
    doc.table(["controller", "runs", "diverged", "bound", "bound held", "first bound violation at deviation",
               "first divergence at deviation"],
              [[n, s["runs"], s["diverged"], "-" if s["bound"] is None else f"{s['bound']:.5g}",
                "-" if s["bound_held_fraction"] is None else f"{s['bound_held_fraction']:.0%} of {s['bound_checked_runs']}",
                _pct(s["first_bound_violation_distance"]), _pct(s["first_unstable_distance"])]
               for n, s in summaries.items()],
              caption="deviation = max |v/nominal - 1| over the swept parameters", name="bound")
    doc.heading("Plots")
    for name, png in pngs.items():
        doc.figure(png, name.replace("_", " "), name=name)
    doc.heading("Controllers")
    doc.table(["controller", "kind", "source"], [[ctl.name, ctl.kind, ctl.source or "-"] for ctl in c.controllers],
              name="controllers")
    doc.heading("Scenario (the campaign's base, before its sweeps)")
    import json
    doc.pre(json.dumps(c.base, indent=1, default=str))
    return doc.html()


def _pct(v) -> str:
    return "never" if v is None else f"{v * 100:.0f}%"
