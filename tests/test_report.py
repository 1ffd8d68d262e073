"""Report: from the MCAP alone, metrics (CSV, JSON) equal to the runner's, figures per quantity
(roll and pitch on the full car, singular values for a static gain), a one-page summary; bad input
(truncated, foreign, corrupt, older format, a failed run's log) is a one-line error.

The figures' properties are checked on the figure objects (labels, units, the highlighted worst,
threshold lines, phases, shared scales) and the HTML file in headless Chromium (tests/test_report_html.py)."""
from __future__ import annotations

import csv
import json
import re
from pathlib import Path

import pytest
from mcap.writer import Writer

import suspension_sim.log as logmod
from scenario_files import artifact, quarter_step
from suspension_sim import metrics
from suspension_sim.cli import main
from suspension_sim.log import read_log, write_failure, write_run
from suspension_sim.model import probes
from suspension_sim.report import load
from suspension_sim.scenario import load_scenario, run

REPO = Path(__file__).resolve().parents[1]


def _short(name: str, d: Path, duration: float = 0.3) -> Path:
    text = (REPO / "scenarios" / f"{name}.toml").read_text().replace('"../controllers/', f'"{REPO / "controllers"}/')
    out = d / f"{name}.toml"
    out.write_text(re.sub(r"(?m)^duration = .*$", f"duration = {duration}", text))
    return out


@pytest.fixture(scope="module")
def logs(tmp_path_factory):
    d = tmp_path_factory.mktemp("report")
    out = {}
    for name in ("quarter_step_h2gc_20", "full_bump_dd_failed"):
        s = load_scenario(_short(name, d))
        r, tr = run(s)
        table = metrics.compute(tr, [probes(m) for m in r.models])
        out[name] = (write_run(d / f"{name}.mcap", s, r, tr, table), table)
    return out


def test_metrics_round_trip_equal_the_runners(logs):
    for path, table in logs.values():
        log, s, models, pr, recomputed = load(path)
        assert [m.to_json() for m in recomputed] == [m.to_json() for m in table]   # exact
        assert log.metrics == {sl: m.to_json() for sl, m in zip(log.slugs, table)}


def test_report_writes_the_files(logs, tmp_path, capsys):
    path, table = logs["quarter_step_h2gc_20"]
    out = tmp_path / "rq"
    assert main(["report", str(path), "-o", str(out)]) == 0
    names = {p.name for p in out.iterdir()}
    assert {"metrics.csv", "metrics.json", "body_acceleration.png", "handling.png", "suspension_workspace.png", "control_force.png",
            "body_displacement.png", "singular_values.png", "summary.pdf", "summary.png", "summary.md"} <= names
    assert "roll.png" not in names and "pitch.png" not in names   # the quarter car has neither
    body = json.loads((out / "metrics.json").read_text())
    assert body["matches_runner_metrics"] is True
    assert [r["label"] for r in body["simulations"]] == [m.label for m in table]
    assert body["units"]["peak_actuator_force"] == "N" and body["units"]["peak_travel"] == "m"
    rows = list(csv.DictReader(open(out / "metrics.csv")))
    assert len(rows) == len(table) == 9
    assert [float(r["peak_travel"]) for r in rows] == [m.peak_travel for m in table]
    assert rows[1]["simulation"] == "vertex 1 (K_p = 1.247e+05 N/m, M_c = 231.1 kg, M_s = 22.86 kg)"
    assert not any("vertex_" in r["simulation"] for r in rows)
    assert "equal the runner's" in (out / "summary.md").read_text()
    assert (out / "summary.pdf").read_bytes()[:4] == b"%PDF"


def test_full_car_has_roll_and_pitch(logs, tmp_path, capsys):
    path, _ = logs["full_bump_dd_failed"]
    out = tmp_path / "rf"
    assert main(["report", str(path), "-o", str(out)]) == 0
    names = {p.name for p in out.iterdir()}
    assert {"roll.png", "pitch.png", "singular_values.png", "handling.png"} <= names


def _foreign(path: Path) -> None:
    with open(path, "wb") as f:
        w = Writer(f)
        w.start()
        sid = w.register_schema("x", "jsonschema", b"{}")
        w.add_message(w.register_channel("/x", "json", sid), log_time=0, publish_time=0, data=b"{}")
        w.finish()


def _one_line_error(argv, capsys) -> str:
    assert main(argv) == 2
    cap = capsys.readouterr()
    lines = cap.err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and "Traceback" not in cap.err
    return lines[0]


@pytest.mark.parametrize("kind", ["truncated", "foreign", "corrupt", "text", "older", "failed"])
def test_bad_input_is_one_line(kind, logs, tmp_path, monkeypatch, capsys):
    good, _ = logs["quarter_step_h2gc_20"]
    bad = tmp_path / f"{kind}.mcap"
    data = good.read_bytes()
    if kind == "truncated":
        bad.write_bytes(data[: len(data) * 2 // 3])
    elif kind == "foreign":
        _foreign(bad)
    elif kind == "corrupt":
        mid = len(data) // 2
        bad.write_bytes(data[:mid] + bytes(b ^ 0xFF for b in data[mid:mid + 64]) + data[mid + 64:])
    elif kind == "text":
        bad.write_text("t,w\n0,0\n")
    elif kind == "older":
        s = load_scenario(_short("quarter_step_lqr_20", tmp_path, 0.02))
        r, tr = run(s)
        monkeypatch.setattr(logmod, "FORMAT_VERSION", 0)
        write_run(bad, s, r, tr)
        monkeypatch.undo()
    elif kind == "failed":
        write_failure(bad, load_scenario(_short("quarter_step_lqr_20", tmp_path)), "RuntimeError: x")
    for cmd in ("report", "replay"):
        line = _one_line_error([cmd, str(bad), *(["-o", str(tmp_path / "o")] if cmd == "report" else [])], capsys)
        if kind == "older":
            assert "format version 0" in line
        if kind == "failed":
            assert "nothing to" in line


def test_dynamic_controller_gets_singular_values(tmp_path, capsys):
    sc = tmp_path / "youla.toml"
    sc.write_text(quarter_step(artifact("thesis_quarter_youla"), 0.2))
    assert main(["run", str(sc), "-o", str(tmp_path / "y.mcap"), "-q"]) in (0, 1)
    assert main(["report", str(tmp_path / "y.mcap"), "-o", str(tmp_path / "r")]) == 0
    assert (tmp_path / "r" / "singular_values.png").is_file()
    assert json.loads((tmp_path / "r" / "metrics.json").read_text())["matches_runner_metrics"] is True
