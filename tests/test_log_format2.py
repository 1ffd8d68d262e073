"""Logs of format 2 (a signals topic per simulation, ``/sim/<slug>/signals``) still inspect, replay and
report now that format 3 puts every simulation's signals of a tick in one ``/signals`` message.

The fixture ``tests/fixtures/format2_quarter.mcap`` was written by the format-2 writer (see
``tests/fixtures/README.md``) and is never rewritten.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from suspension_sim.cli import main
from suspension_sim.log import read_log

FIXTURE = Path(__file__).resolve().parent / "fixtures" / "format2_quarter.mcap"


def test_format2_log_reads():
    log = read_log(FIXTURE)
    assert log.metadata["suspension_sim"]["format_version"] == "2"
    assert log.slugs == ["nominal", "vertex_01", "vertex_02"]
    assert log.topics["/sim/vertex_02/signals"] == 201 and "/signals" not in log.topics
    tr = log.trajectories
    assert tr.x.shape == (3, 201, 4) and tr.command.shape == (3, 200, 1) and np.isfinite(tr.x).all()
    assert (0.05, 3, "fault: actuator u derated to 50%") in [(round(t, 9), lv, m) for t, lv, m in log.events["nominal"]]


def test_format2_log_inspects(capsys):
    assert main(["inspect", str(FIXTURE)]) == 0
    text = capsys.readouterr().out
    assert "format version 2" in text.splitlines()[0]
    assert "/sim/nominal/signals" in text and "    201 messages" in text


def test_format2_log_replays_identically(capsys):
    assert main(["replay", str(FIXTURE)]) == 0
    assert "3 simulation(s), 200 control samples" in capsys.readouterr().out


def test_format2_log_reports(tmp_path, capsys):
    assert main(["report", str(FIXTURE), "-o", str(tmp_path)]) == 0
    assert (tmp_path / "summary.md").is_file()
