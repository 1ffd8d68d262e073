"""Campaign plots and summaries, checked on the figure objects and the files: every axis named with
its unit, controller a colour and fault level a marker (both in the legend), the passive drawn on top,
metric-against-efficiency curves of the worst case for a derating campaign, the worst case and the
case that sets it per controller, the note on worst cases shared at 0% efficiency, and report.html
rendered in headless Chromium."""
from __future__ import annotations

import json
import re
from pathlib import Path

import matplotlib
import numpy as np
import pytest

matplotlib.use("Agg")

import suspension_sim.campaign as cp
from suspension_sim.campaign import plots, summary
from test_report_html import CHROMIUM, rendered

REPO = Path(__file__).resolve().parents[1]

DERATING = f"""
description = "bench derating, small"
scenario = "{REPO / 'scenarios' / 'bench_sof_15s.toml'}"
controllers = ["{REPO / 'controllers' / 'paper_bench_sof.json'}"]
baselines = true
seed = 0
[timing]
duration = 0.8
control_step = 1e-3
[controller]
start = 0.0
[points]
uncertainty = {{M_s = [1.455, 2.45]}}
vertices = true
[faults]
actuator = ["F_c"]
efficiency = [1.0, 0.5, 0.0]
time = [0.0]
"""


@pytest.fixture(scope="module")
def derating(tmp_path_factory):
    d = tmp_path_factory.mktemp("derating")
    path = d / "derating.toml"
    path.write_text(DERATING)
    c = cp.load_campaign(path)
    out = cp.run_campaign(c, d / "out", workers=1, html=True)
    return c, out, d / "out"


def test_summary_worst_case_and_the_shared_zero_note(derating):
    c, out, d = derating
    s = json.loads((d / "summary.json").read_text())
    sof = s["paper_bench_sof"]
    assert sof["iso_wk_rms"]["worst_case"].startswith(sof["iso_wk_rms"]["worst_point"])
    assert "actuator F_c" in sof["iso_wk_rms"]["worst_case"]
    text = (d / "summary.txt").read_text()
    assert "worst/p95 (m/s^2)" in text and "worst/p95 (mm)" in text
    # at 0% both controllers are the passive bench: if that is where their worst is, the note says so
    zero = [m for m in summary.SUMMARY_METRICS if sof.get(m) and sof[m]["worst_efficiency"] == 0.0
            and s["quanser_bench_lqr"].get(m, {}).get("worst_efficiency") == 0.0]
    assert zero, "the small campaign should have a worst case at 0%"
    for m in zero:
        head = summary.SUMMARY_UNITS[m][0]
        assert any(n.startswith(f"{head}: the worst case of paper_bench_sof, quanser_bench_lqr is the same run "
                                "condition at 0% efficiency") for n in sof["notes"])
        assert f"note: {head}: the worst case" in text


def test_plots_axes_units_encodings_and_passive_on_top(derating):
    c, out, d = derating
    rows = out.rows
    figs = plots.figures(rows, c)
    assert {"metric_vs_M_s", "metric_vs_efficiency"} <= set(figs)
    fig = figs["metric_vs_M_s"]
    for ax in (a for a in fig.axes if a.axison):
        assert ax.get_xlabel() == "M_s (kg)"
        assert re.search(r"\((m/s²|mm|1|N|s)\)$", ax.get_ylabel()), ax.get_ylabel()
        assert ax.get_title() in {w for w, _, _ in plots.METRIC_AXES.values()}   # words, not field names
        coll = ax.collections
        passive = [k for k in coll if np.all(k.get_facecolors()[:, 3] == 0)]   # hollow
        others = [k for k in coll if k not in passive]
        assert passive and others and min(k.get_zorder() for k in passive) > max(k.get_zorder() for k in others)
    legend = [t.get_text() for t in fig.legends[0].get_texts()]
    assert "paper_bench_sof" in legend and "quanser_bench_lqr" in legend
    assert {"actuator at 100%", "actuator at 50%", "actuator at 0% (controller inactive)"} <= set(legend)
    eff = figs["metric_vs_efficiency"]
    ax = eff.axes[0]
    assert ax.get_xlabel() == "actuator efficiency (%)"
    solid = [ln for ln in ax.get_lines() if ln.get_linestyle() == "-" and len(ln.get_xdata()) == 3]
    assert len(solid) == 2 and all(list(ln.get_xdata()) == [0.0, 50.0, 100.0] for ln in solid)
    metric = ax.get_ylabel()
    # the solid curve is the worst over points at each level: check it against the rows
    field = next(f for f in plots.PLOT_METRICS if plots.axis_label(f) == metric)
    scale = plots.METRIC_AXES[field][2]
    for ln, name in zip(solid, ["paper_bench_sof", "quanser_bench_lqr"]):
        want = [max(float(r[field]) * scale for r in rows if r["controller"] == name
                    and float(r["fault_efficiency"]) == e) for e in (0.0, 0.5, 1.0)]
        assert list(ln.get_ydata()) == pytest.approx(want)
    legend = [t.get_text() for t in eff.legends[0].get_texts()]
    assert "0%: every controller inactive (the bench is passive)" in legend


@pytest.mark.skipif(CHROMIUM is None, reason="headless Chromium not installed "
                    "(Debian: apt-get update && apt-get install -y chromium)")
def test_campaign_html_renders(derating):
    c, out, d = derating
    html = d / "plots" / "report.html"
    got = rendered(html)
    pngs = sorted((d / "plots").glob("*.png"))
    assert len(got["images"]) == len(pngs) >= 2
    assert all(complete and w > 0 for _, complete, w, _ in got["images"])
    assert {name for name, _, _ in got["tables"]} == {"worst", "bound", "controllers"}
    assert not re.search(r'(src|href)="(?!data:)', html.read_text())


def test_campaign_html_only_when_asked(tmp_path, capsys):
    """``campaign --html`` writes plots/report.html (self-contained: every figure inline as data); without
    it the plots come alone; ``--html --no-plots`` is a one-line error."""
    from campaign_files import quarter_campaign
    from suspension_sim.cli import main
    path = tmp_path / "c.toml"
    path.write_text(quarter_campaign([str(REPO / "controllers" / "thesis_quarter_h2gc_20.json")], 0.05,
                                     "uncertainty = {M_s = 0.2}"))
    base = ["campaign", str(path), "-q", "--workers", "1"]
    assert main(base + ["-o", str(tmp_path / "plain")]) == 0
    assert (tmp_path / "plain" / "plots").is_dir() and not (tmp_path / "plain" / "plots" / "report.html").exists()
    assert main(base + ["-o", str(tmp_path / "html"), "--html"]) == 0
    assert "report.html" in capsys.readouterr().out
    html = (tmp_path / "html" / "plots" / "report.html").read_text()
    pngs = sorted((tmp_path / "html" / "plots").glob("*.png"))
    assert pngs and html.count('src="data:image/png;base64,') == len(pngs)
    assert not re.search(r'(src|href)="(?!data:)', html)
    for name in ("worst", "bound", "controllers"):
        assert f'data-name="{name}"' in html
    capsys.readouterr()
    assert main(base + ["-o", str(tmp_path / "bad"), "--html", "--no-plots"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error:") and "--html" in err[0] and "--no-plots" in err[0]
