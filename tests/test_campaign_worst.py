"""Worst-run MCAP logs of a campaign (issue #5): which runs, that each re-run reproduces its results row,
that the logs open with ``inspect`` and replay bit for bit, and that a rerun keeps finished logs.

Tiny: the quarter car, 0.2 s runs, an H2 guaranteed-cost gain and the passive suspension at nominal and
three points far outside the polytope (``M_s x0.01`` diverges under the gain).
"""
from __future__ import annotations

import contextlib
import io
import math
from pathlib import Path

import pytest

from campaign_files import quarter_campaign, read
from suspension_sim import campaign as cp
from suspension_sim.cli import main
from suspension_sim.errors import SuspensionSimError
from suspension_sim.log import read_log
from suspension_sim.replay import replay

REPO = Path(__file__).resolve().parents[1]
H2GC = str(REPO / "controllers" / "thesis_quarter_h2gc_20.json")
ART = "thesis_quarter_h2gc_20"
DIVERGES = "beyond M_s x0.01"

CAMPAIGN = quarter_campaign([H2GC, "passive"], 0.2, """
nominal = true
vertices = false
[points.beyond]
M_s = [0.01, 0.05]
K_p = [10.0]""")


@pytest.fixture(scope="module")
def worst(tmp_path_factory):
    """The campaign run once through the CLI with ``--worst 2``: (output directory, stderr)."""
    tmp = tmp_path_factory.mktemp("worst")
    path = tmp / "tiny.toml"
    path.write_text(CAMPAIGN)
    out = tmp / "out"
    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        code = main(["campaign", str(path), "-o", str(out), "--no-plots", "--workers", "1", "--worst", "2"])
    assert code == 0, err.getvalue()
    return out, err.getvalue(), path


def test_worst_runs_are_the_diverged_then_the_largest_peak_acceleration(worst):
    out, err, _ = worst
    rows = read(out / "results.csv")
    index = read(out / "worst" / "index.csv")
    assert [(e["controller"], e["rank"]) for e in index] == [(ART, "1"), (ART, "2"), ("passive", "1"),
                                                            ("passive", "2")]
    for ctl in (ART, "passive"):
        mine = [r for r in rows if r["controller"] == ctl]
        picked = [e for e in index if e["controller"] == ctl]
        stable = sorted((r for r in mine if r["stable"] == "True"),
                        key=lambda r: -float(r["peak_body_acceleration"]))
        diverged = [r for r in mine if r["stable"] != "True"]
        expect = (diverged + stable)[:2]
        assert [e["job"] for e in picked] == [r["job"] for r in expect]
        assert all(e["by"] == "peak_body_acceleration" for e in picked)
    # the gain diverges at M_s x0.01 (the passive does not): that run is its worst, whatever its peak
    first = index[0]
    assert first["point"].startswith(DIVERGES) and first["stable"] == "False"
    assert first["status"].startswith("diverged")
    assert all(r["stable"] == "True" for r in rows if r["controller"] == "passive")
    # progress, one line per log
    assert [ln for ln in err.splitlines() if ln.startswith("worst logs: ")][-1].startswith("worst logs: 4/4")


def test_worst_by_orders_diverged_first_then_the_metric(worst):
    out, _, path = worst
    c = cp.load_campaign(path)
    rows = list(cp.read_results(out / "results.csv", list(cp.COLUMNS) + [f"param_{p}" for p in c.parameters]
                              ).values())
    for by in ("lift_off_time", "rms_actuator_force", "measured_cost"):
        picked = cp.worst_rows(rows, c, 4, by)[ART]
        assert picked[0]["point"].startswith(DIVERGES)
        values = [r[by] for r in picked[1:]]
        assert values == sorted(values, reverse=True)
    # the passive has no measured cost: it falls back on the peak body acceleration
    passive = cp.worst_rows(rows, c, 4, "measured_cost")["passive"]
    peaks = [r["peak_body_acceleration"] for r in passive]
    assert peaks == sorted(peaks, reverse=True)


def test_each_log_reproduces_its_row_opens_and_replays(worst, capsys):
    out, _, _ = worst
    rows = {r["job"]: r for r in read(out / "results.csv")}
    for e in read(out / "worst" / "index.csv"):
        assert e["reproduced"] == "True" and e["difference"] == ""
        assert float(e["max_relative_difference"]) <= cp.REPRODUCE_RTOL
        path = out / "worst" / e["file"]
        row = rows[e["job"]]
        log = read_log(path)
        assert log.slugs == ["nominal"] and log.trajectories.nsim == 1
        m = log.metrics["nominal"]
        assert m["ok"] == (row["stable"] == "True") and m["status"] == row["status"]
        for f in cp.METRIC_FIELDS:
            if row[f] != "":
                assert m[f] == pytest.approx(float(row[f]), rel=cp.REPRODUCE_RTOL, abs=cp.REPRODUCE_ATOL), f
        # the logged point is the campaign's point, and the description names its job
        params = log.metadata["parameters/nominal"]
        for p in ("M_s", "K_p"):
            assert float(params[p]) == float(row[f"param_{p}"])
        assert e["job"] in log.metadata["scenario"]["description"]
        assert any(n.endswith(".json") for n in log.attachments) == (e["controller"] == ART)
        res = replay(path)
        assert res.ok and res.identical, res.summary()
        assert main(["inspect", str(path)]) == 0
    assert "/signals" in capsys.readouterr().out


def test_a_rerun_keeps_finished_logs_and_redoes_a_torn_one(worst, capsys):
    out, _, path = worst
    logs = sorted((out / "worst").glob("*.mcap"))
    assert len(logs) == 4
    torn = logs[0]
    torn.write_bytes(torn.read_bytes()[:1000])   # as if the machine died while writing it (old writer)
    before = {p: p.stat().st_mtime_ns for p in logs[1:]}
    assert main(["campaign", str(path), "-o", str(out), "-q", "--no-plots", "--workers", "1", "--worst", "2"]) == 0
    assert {p: p.stat().st_mtime_ns for p in logs[1:]} == before
    assert replay(torn).identical
    printed = capsys.readouterr().out
    assert any(ln.startswith("0 simulation(s) run, ") for ln in printed.splitlines())   # the campaign resumed
    assert "4 worst-run log(s)" in printed and "(3 kept from before)" in printed
    assert not list((out / "worst").glob("*.partial"))
    index = read(out / "worst" / "index.csv")
    assert len(index) == 4 and all(e["reproduced"] == "True" for e in index)


def test_row_difference_names_the_first_field_that_is_not_reproduced(worst):
    out, _, path = worst
    c = cp.load_campaign(path)
    header = list(cp.COLUMNS) + [f"param_{p}" for p in c.parameters]
    row = next(r for r in cp.read_results(out / "results.csv", header).values() if r["stable"] is True)
    assert cp.row_difference(row, dict(row)) == (None, 0.0)
    near = dict(row, peak_travel=row["peak_travel"] * (1 + 0.1 * cp.REPRODUCE_RTOL))
    assert cp.row_difference(row, near)[0] is None
    off = dict(row, peak_travel=row["peak_travel"] * (1 + 10 * cp.REPRODUCE_RTOL))
    field, rel = cp.row_difference(row, off)
    assert field == "peak_travel" and rel == pytest.approx(10 * cp.REPRODUCE_RTOL, rel=1e-3)
    assert cp.row_difference(row, dict(row, stable=False))[0] == "stable"
    assert cp.row_difference(row, dict(row, measured_cost=math.nan))[0] == "measured_cost"


@pytest.mark.parametrize("top, table, key", [
    ("worst_logs = -1", "", "worst_logs"),
    ("worst_logs = 1.5", "", "worst_logs"),
    ("worst_logs = true", "", "worst_logs"),
    ('worst_by = "colour"', "", "worst_by"),
    ("worst_logs = 1", "[controller]\nnoise = 1e-4", "worst_logs"),   # noise: a run alone is not its row
])
def test_bad_worst_keys_are_one_error_naming_the_key(tmp_path, capsys, top, table, key):
    path = tmp_path / "c.toml"
    path.write_text(top + "\n" + CAMPAIGN + table + "\n")
    with pytest.raises(SuspensionSimError) as err:
        cp.load_campaign(path)
    assert err.value.key == key and "\n" not in str(err.value)
    assert main(["campaign", str(path), "-o", str(tmp_path / "out"), "-q"]) == 2
    line = capsys.readouterr().err.strip()
    assert line.startswith("error: ") and f"{key}:" in line and "\n" not in line


def test_a_negative_worst_flag_is_one_line_error(tmp_path, capsys):
    path = tmp_path / "c.toml"
    path.write_text(CAMPAIGN)
    assert main(["campaign", str(path), "-o", str(tmp_path / "out"), "-q", "--worst", "-1"]) == 2
    assert capsys.readouterr().err.strip() == "error: --worst: must be >= 0, got -1"
    assert not (tmp_path / "out" / "results.csv").exists()
