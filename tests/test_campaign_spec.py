"""A design spec (controllers/*.toml) among a campaign's controllers, end to end (issue #5): synthesized once
into DIR/controllers/, its rows carry the synthesized bound and a computed ``bound_held``, a rerun
neither re-synthesizes nor re-simulates, and its worst run's log replays from the attached artifact.

Small: the quarter car's H2 guaranteed-cost spec (+-20%), 0.5 s on a 2 cm step, nominal, the two M_s
vertices, and M_s x3 and K_p x10 outside the design polytope (the bound fails at the stiff tyre).
"""
from __future__ import annotations

import json
from pathlib import Path

import pytest

from campaign_files import quarter_campaign, read
from suspension_sim.artifact import load_artifact
from suspension_sim.cli import main
from suspension_sim.config import load_toml
from suspension_sim.replay import replay

REPO = Path(__file__).resolve().parents[1]
SPEC = REPO / "controllers" / "thesis_quarter_h2gc_20.toml"
COMMITTED = REPO / "controllers" / "thesis_quarter_h2gc_20.json"
NAME = "thesis_quarter_h2gc_20"


def test_a_spec_is_synthesized_once_and_its_rows_carry_its_bound(tmp_path, capsys):
    path = tmp_path / "spec_campaign.toml"
    path.write_text(quarter_campaign([SPEC], 0.5, """
uncertainty = {M_s = 0.2}
vertices = true
[points.beyond]
M_s = [3.0]
K_p = [10.0]"""))
    out = tmp_path / "out"
    argv = ["campaign", str(path), "-o", str(out), "-q", "--no-plots", "--workers", "1", "--worst", "1"]
    assert main(argv) == 0
    assert "5 simulation(s) run" in capsys.readouterr().out

    # the artifact the campaign synthesized, next to its results, from this spec
    synthesized = out / "controllers" / f"{NAME}.json"
    art = load_artifact(synthesized)
    assert json.loads(synthesized.read_text())["spec"] == load_toml(SPEC)
    assert art.disturbance == "step" and art.guaranteed_over_polytope
    assert art.bound == pytest.approx(json.loads(COMMITTED.read_text())["bound"], rel=1e-6)

    rows = read(out / "results.csv")
    assert [r["point_kind"] for r in rows] == ["nominal", "vertex", "vertex", "beyond", "beyond"]
    for r in rows:
        assert r["controller"] == NAME and r["stable"] == "True"
        assert float(r["bound"]) == art.bound and r["guaranteed"] == "True"
        cost = float(r["measured_cost"])
        assert cost > 0 and float(r["cost_energy"]) > 0
        assert r["bound_held"] == str(cost <= art.bound)
    # inside the design polytope the certificate must hold; ten times the tyre stiffness breaks it
    assert all(r["bound_held"] == "True" for r in rows if r["point_kind"] != "beyond")
    assert [r["bound_held"] for r in rows if r["point"].startswith("beyond K_p")] == ["False"]

    # a rerun: nothing re-synthesized, nothing re-simulated, the worst log kept
    stamp = synthesized.stat().st_mtime_ns
    assert main(argv) == 0
    printed = capsys.readouterr().out
    assert "0 simulation(s) run, 5 resumed" in printed and "(1 kept from before)" in printed
    assert synthesized.stat().st_mtime_ns == stamp
    assert read(out / "results.csv") == rows

    # the worst run's log holds the synthesized artifact: replay needs no synthesis
    entry, = read(out / "worst" / "index.csv")
    assert entry["controller"] == NAME and entry["reproduced"] == "True"
    res = replay(out / "worst" / entry["file"])
    assert res.ok and res.identical, res.summary()
