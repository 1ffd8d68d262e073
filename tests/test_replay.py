"""Replay: every shipped scenario replays bit-identically from a copy of its MCAP in another folder
(short copies, 0.3 s, but one shipped scenario in full); a CSV road and a spec controller come from the
log's attachments; an interrupted log replays its prefix; a tampered log fails and names the first
divergence."""
from __future__ import annotations

import dataclasses
import re
import shutil
from pathlib import Path

import numpy as np
import pytest

from scenario_files import quarter_step
from suspension_sim.cli import main
from suspension_sim.log import read_log, write_run
from suspension_sim.replay import replay
from suspension_sim.runner import Status
from suspension_sim.scenario import load_scenario, run

REPO = Path(__file__).resolve().parents[1]
SCENARIOS = sorted((REPO / "scenarios").glob("*.toml"))
FULL = "quarter_step_lqr_20"   # replayed at its shipped length


def _short_copy(src: Path, d: Path, duration: float = 0.3) -> Path:
    text = src.read_text().replace('"../controllers/', f'"{REPO / "controllers"}/')
    text = re.sub(r"(?m)^duration = .*$", f"duration = {duration}", text)
    out = d / src.name
    out.write_text(text)
    return out


def _run_and_move(scenario: Path, d: Path, capsys) -> Path:
    log = d / "run" / f"{scenario.stem}.mcap"
    assert main(["run", str(scenario), "-o", str(log), "-q"]) in (0, 1)   # 1: a vertex failed its checks
    elsewhere = d / "elsewhere" / log.name
    elsewhere.parent.mkdir(parents=True, exist_ok=True)
    shutil.copy(log, elsewhere)
    log.unlink()
    capsys.readouterr()
    return elsewhere


@pytest.mark.parametrize("path", SCENARIOS, ids=[p.stem for p in SCENARIOS])
def test_every_shipped_scenario_replays_identically(path, tmp_path, capsys):
    scenario = path if path.stem == FULL else _short_copy(path, tmp_path)
    log = _run_and_move(scenario, tmp_path, capsys)
    assert main(["replay", str(log)]) == 0
    out = capsys.readouterr().out
    assert "identical" in out and "bit for bit" in out, out


def test_csv_road_and_spec_controller_come_from_the_log(tmp_path, capsys):
    road = tmp_path / "roads" / "bump.csv"
    road.parent.mkdir()
    t = np.arange(0, 0.31, 0.01)
    road.write_text("t,w\n" + "".join(f"{a:.2f},{0.02 * np.sin(20 * a) ** 2:.6f}\n" for a in t))
    sc = tmp_path / "sc" / "csv_spec.toml"
    sc.parent.mkdir()
    sc.write_text(f"""
[model]
name = "thesis-quarter"
[road]
kind = "csv"
path = "../roads/bump.csv"
[controller]
kind = "spec"
path = "{REPO / 'controllers' / 'thesis_quarter_lqr.toml'}"
[timing]
duration = 0.3
""")
    log = _run_and_move(sc, tmp_path, capsys)
    assert "road/bump.csv" in read_log(log, signals=False).attachments
    road.unlink()   # the log alone
    assert main(["replay", str(log)]) == 0
    assert "identical" in capsys.readouterr().out


@pytest.fixture(scope="module")
def quarter(tmp_path_factory):
    d = tmp_path_factory.mktemp("tamper")
    s = load_scenario(_short_copy(REPO / "scenarios" / "quarter_step_h2gc_20.toml", d))
    r, tr = run(s)
    return d, s, r, tr


def test_tampered_log_names_the_first_divergence(quarter, tmp_path, capsys):
    d, s, r, tr = quarter
    tr = dataclasses.replace(tr, qpos=tr.qpos.copy(), tyre_force=tr.tyre_force.copy())
    tr.qpos[2, 120, 1] += 1e-9          # the first change ...
    tr.tyre_force[1, 200, 0] += 1.0     # ... and a later one
    log = write_run(tmp_path / "tampered.mcap", s, r, tr)
    res = replay(log)
    assert not res.ok and not res.identical
    dv = res.divergence
    assert (dv.simulation, dv.field) == (read_log(log, signals=False).slugs[2], "qpos_1")
    assert dv.time == pytest.approx(0.12) and dv.replayed == tr.qpos[2, 120, 1] - 1e-9
    assert main(["replay", str(log)]) == 1
    out = capsys.readouterr().out
    assert "DIFFERENT" in out and "qpos_1" in out and "t = 0.12 s" in out


def test_interrupted_log_replays_its_prefix(quarter, tmp_path, capsys):
    d, s, r, tr = quarter
    k = 137
    cut = {n: getattr(tr, n)[:, :k + 1] for n in ("x", "qpos", "qvel", "act")}
    cut.update({n: getattr(tr, n)[:, :k] for n in ("command", "ctrl", "strut_force", "tyre_force",
                                                    "tyre_length", "rate_limited")})
    tr = dataclasses.replace(tr, **cut, road=tr.road[:k], t=tr.t[:k + 1], interrupted=True,
                             status=[Status(False, k * tr.control_step, "interrupted")] * tr.nsim)
    log = write_run(tmp_path / "interrupted.mcap", s, r, tr)
    assert main(["replay", str(log)]) == 0
    out = capsys.readouterr().out
    assert "identical" in out and "137 of 300" in out


def test_failed_run_log_is_not_replayable(tmp_path, capsys):
    from suspension_sim.log import write_failure
    s = load_scenario(_short_copy(REPO / "scenarios" / "quarter_step_lqr_20.toml", tmp_path))
    log = write_failure(tmp_path / "failed.mcap", s, "RuntimeError: boom")
    assert read_log(log).failure == "RuntimeError: boom"
    assert main(["replay", str(log)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "nothing to replay" in err


def test_a_run_that_raises_still_leaves_a_log(tmp_path, monkeypatch, capsys):
    import suspension_sim.scenario as scenario_module

    def boom(*a, **k):
        raise RuntimeError("solver exploded")
    monkeypatch.setattr(scenario_module, "run_batch", boom)   # what Run.simulate calls
    sc = _short_copy(REPO / "scenarios" / "quarter_step_lqr_20.toml", tmp_path)
    with pytest.raises(RuntimeError, match="solver exploded"):
        main(["run", str(sc), "-o", str(tmp_path / "f.mcap"), "-q"])
    log = read_log(tmp_path / "f.mcap")
    assert log.failure == "RuntimeError: solver exploded" and log.slugs == []
    assert log.events["run"] == [(0.0, 4, "run failed: RuntimeError: solver exploded")]
    assert {"quarter_step_lqr_20.toml", "thesis_quarter_lqr.json"} <= set(log.attachments)
    capsys.readouterr()
    assert main(["inspect", str(tmp_path / "f.mcap")]) == 0
    assert "run failed: RuntimeError: solver exploded" in capsys.readouterr().out


def test_other_versions_compare_within_the_tolerance(quarter, tmp_path, monkeypatch, capsys):
    import suspension_sim.replay as rp
    d, s, r, tr = quarter
    real = rp._versions()
    monkeypatch.setattr(rp, "_versions", lambda: {**real, "mujoco": "0.0.0-other"})
    log = write_run(tmp_path / "v.mcap", s, r, tr)
    assert main(["replay", str(log)]) == 0
    out = capsys.readouterr().out
    assert "package versions differ" in out and "mujoco" in out   # identical anyway here, and said so
    tr = dataclasses.replace(tr, qvel=tr.qvel.copy())
    tr.qvel[0, 50, 1] *= 1 + 1e-9                                  # within RTOL = 1e-6
    res = replay(write_run(tmp_path / "v2.mcap", s, r, tr))
    assert res.ok and not res.identical and not res.same_versions
    assert "equal within tolerance" in res.summary()
    tr.qvel[0, 60, 1] += 1.0                                       # far outside it
    res = replay(write_run(tmp_path / "v3.mcap", s, r, tr))
    assert not res.ok and (res.divergence.field, res.divergence.time) == ("qvel_1", pytest.approx(0.06))


@pytest.mark.parametrize("controller", [
    'kind = "passive"',
    'kind = "skyhook"\ndamping = 2000.0',
    f'kind = "artifact"\npath = "{REPO / "controllers" / "thesis_quarter_lqr.json"}"\ndelay = true\nnoise = 1e-4\nstart = 0.05',
], ids=["passive", "skyhook", "delay_noise_rate_limit"])
def test_other_controllers_and_the_general_loop_replay(controller, tmp_path, capsys):
    sc = tmp_path / "c.toml"
    sc.write_text(quarter_step(controller, 0.2, "[model.uncertainty]\nM_s = 0.2\n[actuator]\nrate_limit = 2e5",
                               seed=3))
    log = _run_and_move(sc, tmp_path, capsys)
    assert main(["replay", str(log)]) == 0
    assert "identical" in capsys.readouterr().out


def test_the_log_names_its_engine_and_replay_runs_the_same_one(quarter, tmp_path, monkeypatch):
    from suspension_sim import compiled
    from suspension_sim.runner import run_batch
    if compiled.unavailable():
        pytest.skip(compiled.unavailable())
    d, s, r, tr = quarter
    assert tr.engine == "compiled"
    on_batch = run_batch(r.models, r.heights, r.controller, s.loop, s.actuator, labels=r.labels, engine="batch")
    assert on_batch.engine == "batch"
    for t in (tr, on_batch):
        log = write_run(tmp_path / f"{t.engine}.mcap", s, r, t)
        assert read_log(log, signals=False).metadata["suspension_sim"]["engine"] == t.engine
        res = replay(log)
        assert res.ok and res.identical and res.same_versions
    # where the C loop is not built, a compiled log replays on Batch, within the tolerance, and says so
    monkeypatch.setattr(compiled, "unavailable", lambda: "not built here")
    res = replay(tmp_path / "compiled.mcap")
    assert res.ok and not res.same_versions and res.version_changes["engine"] == ("compiled", "batch")
    assert res.max_abs_difference <= 1e-9 * 3e3   # 1e-9 of the 2.8 kN feedforward
