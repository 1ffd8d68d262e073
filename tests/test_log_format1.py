"""Logs of format 1 (suspension-sim 0.3.0: JSON foxglove.* messages) still inspect, replay and report.

The fixture ``tests/fixtures/format1_quarter.mcap`` was written by the format-1 writer (see
``tests/fixtures/README.md``) and is never rewritten.
"""
from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np

from suspension_sim import metrics
from suspension_sim.cli import main
from suspension_sim.log import read_log

FIXTURE = Path(__file__).resolve().parent / "fixtures" / "format1_quarter.mcap"


def test_format1_log_reads():
    log = read_log(FIXTURE)
    assert log.metadata["suspension_sim"]["format_version"] == "1"
    assert log.slugs == ["nominal", "vertex_01", "vertex_02"]
    tr = log.trajectories
    assert tr.x.shape == (3, 201, 4) and tr.command.shape == (3, 200, 1) and np.isfinite(tr.x).all()
    # the events were JSON foxglove.Log messages: time, level (WARNING = 3), text
    assert (0.05, 3, "fault: actuator u derated to 50%") in [(round(t, 9), lv, m) for t, lv, m in log.events["nominal"]]
    # the metrics the format-1 run logged are what its signals give today
    recomputed = metrics.compute(tr, _probes(log))
    # #14 redefined peak_actuator_force (now the dynamic part, like the RMS) and added static_actuator_force:
    # every other field the format-1 log holds is recomputed exactly
    same = [k for k in log.metrics[log.slugs[0]] if k != "peak_actuator_force"]
    assert [{k: log.metrics[sl][k] for k in same} for sl in log.slugs] == \
        [{k: m.to_json()[k] for k in same} for m in recomputed]


def _probes(log):
    from suspension_sim.replay import materialize
    from suspension_sim.model import probes
    from suspension_sim.scenario import build_run
    with tempfile.TemporaryDirectory() as d:
        return [probes(c) for c in build_run(materialize(log, Path(d))).models]


def test_format1_log_inspects(capsys):
    assert main(["inspect", str(FIXTURE)]) == 0
    text = capsys.readouterr().out
    assert "format version 1" in text.splitlines()[0]
    assert "/sim/nominal/signals" in text and "    201 messages" in text
    assert "fault: actuator u derated to 50%" in text


def test_format1_log_replays(capsys):
    assert main(["replay", str(FIXTURE)]) == 0
    assert "3 simulation(s), 200 control samples" in capsys.readouterr().out


def test_format1_log_reports(tmp_path, capsys):
    assert main(["report", str(FIXTURE), "-o", str(tmp_path)]) == 0
    assert (tmp_path / "summary.md").is_file()
