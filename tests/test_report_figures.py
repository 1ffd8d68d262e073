"""Run-report figures and metrics, checked on the objects: the worst simulation highlighted and named
with its parameter values, the others faded; lift-off, bump-stop and force-limit lines at independently
computed values; one y-scale across corners; the open-loop phase and the fault onset marked; every
line of the frequency-response figure named; the dynamic force's peak and RMS, the static part alone;
corners and simulations named in full."""
from __future__ import annotations

import re
from pathlib import Path

import matplotlib
import numpy as np
import pytest

matplotlib.use("Agg")

from scenario_files import lift_off
from suspension_sim import metrics
from suspension_sim import report_figures as rf
from suspension_sim.log import write_run
from suspension_sim.metrics import corner_name, format_table
from suspension_sim.model import probes
from suspension_sim.parameters import parameter_set
from suspension_sim.report import build, write_report
from suspension_sim.scenario import load_scenario, run

REPO = Path(__file__).resolve().parents[1]
G = 9.81


def _log(d: Path, name: str, text: str) -> Path:
    path = d / f"{name}.toml"
    path.write_text(text)
    s = load_scenario(path)
    r, tr = run(s)
    return write_run(d / f"{name}.mcap", s, r, tr, metrics.compute(tr, [probes(m) for m in r.models]))


@pytest.fixture(scope="module")
def quarter(tmp_path_factory):
    """Quarter car, M_c +-20%, 10 cm step (lift-off), 1.5 kN limit, open loop to 0.05 s, fault at 0.3 s."""
    d = tmp_path_factory.mktemp("figs")
    text = lift_off("report figures", 0.3, 0.5).replace("\n[timing]", "\nstart = 0.05\n[timing]")
    rep = build(_log(d, "quarter_lift", text))
    return rep


@pytest.fixture(scope="module")
def bench(tmp_path_factory):
    d = tmp_path_factory.mktemp("bench")
    text = (REPO / "scenarios" / "bench_sof_15s.toml").read_text()
    text = text.replace('"../controllers/', f'"{REPO / "controllers"}/')
    text = re.sub(r"(?m)^start = .*$", "start = 0.2", text)
    text = re.sub(r"(?m)^time = .*$", "time = 0.4", text)
    text = re.sub(r"(?m)^duration = .*$", "duration = 0.6", text)
    rep = build(_log(d, "bench_short", text))
    return rep


def _worst_line(ax):
    lines = [ln for ln in ax.get_lines() if ln.get_label().startswith("worst")]
    assert len(lines) == 1, [ln.get_label() for ln in ax.get_lines()]
    return lines[0]


def _hlines(ax, word):
    return sorted(ln.get_ydata()[0] for ln in ax.get_lines() if word in ln.get_label()
                  and np.ptp(ln.get_ydata()) == 0 and len(ln.get_ydata()) == 2)


def _check_highlight(fig, names, worst: int):
    """In every panel: the worst drawn red, thick, on top and named; the others grey, thin, faded."""
    for ax in fig.axes:
        if not ax.get_lines():
            continue
        w = _worst_line(ax)
        assert w.get_color() == rf.HIGHLIGHT and names[worst] in w.get_label()
        others = [ln for ln in ax.get_lines() if ln.get_label() == "other vertices"]
        assert others and all(ln.get_color() == rf.FADED and ln.get_linewidth() < w.get_linewidth()
                              and ln.get_alpha() < 1 and ln.get_zorder() < w.get_zorder() for ln in others)


def test_metrics_peak_and_rms_of_the_dynamic_force_static_alone(quarter):
    tr = quarter.log.trajectories
    v = tr.parameters[0]
    for i, m in enumerate(quarter.table):
        static = tr.parameters[i]["M_c"] * G          # the active quarter car's strut carries the body
        assert m.static_actuator_force == pytest.approx(static, rel=1e-3)
        dyn = tr.strut_force[i, :, 0] - static
        assert m.peak_actuator_force == pytest.approx(np.abs(dyn).max(), rel=1e-3)
        assert m.rms_actuator_force == pytest.approx(np.sqrt(np.mean(dyn ** 2)), rel=1e-3)
        assert m.peak_actuator_force < 1500.0 + static   # the limit bounds the total force
    assert v["M_c"] == parameter_set("thesis-quarter")["M_c"].value


def test_table_has_units_in_every_header_and_no_slugs(quarter):
    text = format_table(quarter.table)
    head, rule = text.splitlines()[:2]
    assert set(rule) == {"-"} and text.splitlines()[-1].startswith("units: in each header")
    assert "F dyn pk (N)" in head and "F static (N)" in head and "F pk " not in head
    cols = re.findall(r"\(([^)]*)\)", head)
    assert cols == ["m/s^2", "m/s^2", "mm", "mm", "mm", "1", "s", "N", "N", "N", "s", "s"]
    assert "vertex_" not in text and quarter.table[1].label.startswith("vertex 1 (M_c=")


def test_body_acceleration_raw_and_wk_worst_highlighted(quarter):
    fig = quarter.figures["body_acceleration"]
    raw, wk = fig.axes
    assert "raw" in raw.get_title() and "Wk" in wk.get_title()
    assert raw.get_ylabel() == "acceleration (m/s²)" and raw.get_xlabel() == "time (s)"
    peak = [m.peak_body_acceleration for m in quarter.table]
    worst = int(np.argmax(peak))
    line = _worst_line(raw)
    assert f"{peak[worst]:.3g} m/s²" in line.get_label()
    assert np.nanmax(np.abs(line.get_ydata())) == pytest.approx(peak[worst])
    from suspension_sim import iso2631
    tr = quarter.log.trajectories
    acc = np.diff(tr.qvel[:, :, _heave_dof(quarter)], axis=1) / tr.control_step
    aw = iso2631.weighted_rms(acc, tr.control_step)
    assert quarter.weighted_rms == pytest.approx(aw, rel=1e-9)
    assert quarter.names.full[int(np.argmax(aw))] in _worst_line(wk).get_label()
    for ax, w in ((raw, worst), (wk, int(np.argmax(aw)))):
        assert quarter.names.full[w] in _worst_line(ax).get_label()
        assert _worst_line(ax).get_color() == rf.HIGHLIGHT


def _heave_dof(rep) -> int:
    from suspension_sim.model import compile_model
    s = rep.scenario
    return probes(compile_model(s.model, rep.log.trajectories.parameters[0], s.physics, scene=False)).heave_dof


def test_handling_lift_off_line_at_the_static_deflection(quarter):
    fig = quarter.figures["handling"]
    ax = fig.axes[0]
    tr = quarter.log.trajectories
    dlr = [m.dynamic_load_ratio for m in quarter.table]
    worst = int(np.argmax(dlr))
    _check_highlight(fig, quarter.names.full, worst)
    v = tr.parameters[worst]
    static_mm = (v["M_c"] + v["M_s"]) * G / v["K_p"] * 1e3    # independent: weight over tyre stiffness
    assert _hlines(ax, "of the worst run") == pytest.approx([-static_mm], rel=1e-3)
    n = tr.parameters[0]
    if worst != 0:
        assert _hlines(ax, "lift-off of the nominal") == pytest.approx([-(n["M_c"] + n["M_s"]) * G / n["K_p"] * 1e3],
                                                                       rel=1e-3)
    assert ax.get_ylabel() == "tyre deflection (mm)"
    assert any(m.lift_off_time > 0 for m in quarter.table)
    assert "lift-off: wheel" in fig._suptitle.get_text()


def test_workspace_bump_stops_and_force_limit_lines(quarter):
    ax = quarter.figures["suspension_workspace"].axes[0]
    assert _hlines(ax, "bump stop") == pytest.approx([-80.0, 80.0])
    assert ax.get_ylabel() == "travel (mm)"
    fig = quarter.figures["control_force"]
    ax = fig.axes[0]
    peak = [m.peak_actuator_force for m in quarter.table]
    worst = int(np.argmax(peak))
    _check_highlight(fig, quarter.names.full, worst)
    static = quarter.log.trajectories.parameters[worst]["M_c"] * G
    assert _hlines(ax, "force limit") == pytest.approx([-1500 - static, 1500 - static], rel=1e-3)
    assert ax.get_ylabel() == "force (N)"
    assert "static part" in fig._suptitle.get_text()


def test_phases_marked_open_loop_and_fault(quarter):
    for name in ("body_acceleration", "handling", "control_force", "body_displacement"):
        ax = quarter.figures[name].axes[0]
        spans = [p for p in ax.patches if "open loop" in p.get_label()]
        assert len(spans) == 1 and spans[0].get_x() == 0.0 and spans[0].get_width() == pytest.approx(0.05)
        faults = [ln for ln in ax.get_lines() if ln.get_label().startswith("fault:")]
        assert len(faults) == 1 and faults[0].get_xdata()[0] == pytest.approx(0.3)
        assert "50%" in faults[0].get_label()
        legend = [t.get_text() for t in quarter.figures[name].legends[0].get_texts()]
        assert any("open loop" in t for t in legend) and any(t.startswith("fault:") for t in legend)


def test_simulations_named_with_values_and_units(quarter):
    full = quarter.names.full
    assert full[1] == "vertex 1 (M_c = 231.1 kg)" and full[2] == "vertex 2 (M_c = 346.7 kg)"
    assert full[0] == "nominal (M_c = 288.9 kg)"


def test_bench_nominal_is_vertex_1_explained(bench):
    assert bench.names.full[0] == "nominal = vertex 1 (M_s = 1.455 kg)"
    assert bench.names.short == ["nominal", "vertex 2"]
    assert any(n.startswith("nominal = vertex 1: the nominal parameters") for n in bench.notes)


def test_singular_values_every_line_named(bench, quarter):
    for rep in (bench, quarter):
        fig = rep.figures["singular_values"]
        left, right = fig.axes
        legend = {t.get_text() for t in fig.legends[0].get_texts()}
        for ax in (left, right):
            for ln in ax.get_lines():
                assert not ln.get_label().startswith("_") and ln.get_label() in legend
            assert ax.get_xlabel() == "frequency (Hz)"
        assert left.get_ylabel() == "gain (dB)"
        assert all("all road inputs -> " in ln.get_label() for ln in right.get_lines())
    labels = [ln.get_label() for ln in bench.figures["singular_values"].axes[1].get_lines()]
    assert labels == ["worst run, all road inputs -> suspension deflection",
                      "worst run, all road inputs -> tyre deflection",
                      "worst run, all road inputs -> force of actuator F_c (weighted by sqrt(rho))"]


def test_corner_names():
    assert corner_name("de") == "front left (de)" and corner_name("td") == "rear right (td)"
    assert corner_name("") == "wheel" and corner_name("t") == "rear (t)"
    assert rf.output_name("handling_dd", ("de", "dd", "te", "td")) == "tyre deflection, front right (dd)"


def test_shared_y_scales_across_corners(tmp_path):
    text = (REPO / "scenarios" / "full_bump_dd_failed.toml").read_text()
    text = text.replace('"../controllers/', f'"{REPO / "controllers"}/')
    text = re.sub(r"(?m)^duration = .*$", "duration = 0.4", text)
    rep = build(_log(tmp_path, "full", text))
    for name in ("handling", "suspension_workspace", "control_force"):
        axes = rep.figures[name].axes
        assert [a.get_title() for a in axes] == ["front left (de)", "front right (dd)", "rear left (te)",
                                                 "rear right (td)"]
        assert len({a.get_ylim() for a in axes}) == 1
        assert all(axes[0].get_shared_y_axes().joined(axes[0], a) for a in axes)
    assert "actuator front right (dd) failed from the start" in rep.figures["handling"]._suptitle.get_text()
    assert any(n.startswith("corners: de = front left") for n in rep.notes)
    out = tmp_path / "r"
    write_report(tmp_path / "full.mcap", out)
    md = (out / "summary.md").read_text()
    assert "front left" in md and "vertex_" not in md
