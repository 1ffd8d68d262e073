"""Scenarios end to end: bad input, determinism, every shipped scenario, ``suspension-sim run``,
the baseline controllers, and committed artifacts that are not stale.

Fast: scenarios are built from dicts or tiny TOML files with short durations.
"""
from __future__ import annotations

import copy
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from scenario_files import artifact, quarter_step
from suspension_sim.cli import main
from suspension_sim.config import load_toml
from suspension_sim.model import probes
from suspension_sim.controllers import CONTROLLER_KINDS, ArtifactConfig, PassiveConfig, SkyhookConfig
from suspension_sim.road import StepRoad
from suspension_sim.scenario import build_run, load_scenario, parse_scenario, run

REPO = Path(__file__).resolve().parents[1]
SCENARIOS = REPO / "scenarios"
CONTROLLERS = REPO / "controllers"
QUARTER_LQR = CONTROLLERS / "thesis_quarter_lqr.json"
HALF_H2GC = CONTROLLERS / "thesis_half_h2gc_20.json"


def quarter(**sections) -> dict:
    """A short quarter-car scenario under the LQR artifact; ``sections`` update its tables
    (a value of None removes that key)."""
    data = {
        "model": {"name": "thesis-quarter"},
        "road": {"kind": "step", "amplitude": 0.02},
        "controller": {"kind": "artifact", "path": str(QUARTER_LQR)},
        "timing": {"control_step": 1e-3, "duration": 0.2},
    }
    for name, table in sections.items():
        if isinstance(table, dict) and isinstance(data.get(name), dict):
            data[name].update(table)
        else:
            data[name] = table
        if isinstance(data[name], dict):
            data[name] = {k: v for k, v in data[name].items() if v is not None}
    return data


def simulate(data: dict, tmp_path: Path):
    return run(parse_scenario(copy.deepcopy(data), file=str(tmp_path / "x.toml")))


# ---------------------------------------------------------------- the parsed scenario and its run

def test_parsing_gives_typed_configurations_and_compiles_nothing(tmp_path, monkeypatch):
    from suspension_sim import model as mj

    def no_mujoco(*args, **kwargs):
        raise AssertionError("parsing a scenario must not build or compile a MuJoCo model")
    monkeypatch.setattr(mj, "compile_model", no_mujoco)
    monkeypatch.setattr(mj, "build_spec", no_mujoco)
    s = parse_scenario(quarter(model={"uncertainty": {"M_s": 0.2}}, road={"amplitude": [0.03]},
                               controller={"start": 0.1, "noise": 0.01}), file=str(tmp_path / "x.toml"))
    assert s.controller == ArtifactConfig(QUARTER_LQR.resolve())
    assert s.road == StepRoad((0.03,), (0.0,), None)
    M_s = s.nominal["M_s"]
    assert dict(s.uncertainty.bounds) == {"M_s": (M_s * 0.8, M_s * 1.2)}
    assert (s.loop.controller_start, s.loop.noise, s.loop.samples) == (0.1, 0.01, 200)
    sky = parse_scenario(quarter(controller={"kind": "skyhook", "damping": 2000.0, "path": None}))
    assert sky.controller == SkyhookConfig(2000.0)
    assert parse_scenario(quarter(controller={"kind": "passive", "path": None})).controller == PassiveConfig()
    assert set(CONTROLLER_KINDS) == {"passive", "artifact", "spec", "skyhook", "lti", "callable"}


def test_the_half_cars_road_is_on_its_wheels_without_a_compiled_model():
    half = parse_scenario(quarter(model={"name": "thesis-half"}, controller={"kind": "passive", "path": None},
                                  road={"kind": "step", "amplitude": 0.01, "delay_rear": True, "speed": 10.0}))
    v = half.nominal
    assert half.road == StepRoad((0.01, 0.01), (0.0, (v["l_d"] + v["l_t"]) / 10.0), 10.0)


def test_build_run_makes_one_model_per_point_and_the_run_equals_run(tmp_path):
    data = quarter(model={"uncertainty": {"M_s": 0.2}})
    s = parse_scenario(copy.deepcopy(data), file=str(tmp_path / "x.toml"))
    r = build_run(s)
    assert r.labels == ["nominal", "vertex 1 (M_s=22.86)", "vertex 2 (M_s=34.3)"]
    assert [m.values["M_s"] for m in r.models] == [s.nominal["M_s"], *(b for b in s.uncertainty.bounds["M_s"])]
    assert r.heights.shape == (s.loop.samples + 1, 1) and r.controller.name == "thesis_quarter_lqr"
    assert r.artifact is not None and r.artifact.name == "thesis_quarter_lqr"
    mine = build_run(s, [("heavy", {**s.nominal, "M_c": 400.0})])
    assert mine.labels == ["heavy"] and mine.models[0].values["M_c"] == 400.0
    _, tr = simulate(data, tmp_path)
    assert _same(r.simulate(), tr)


# ---------------------------------------------------------------- bad input

BASE = quarter_step(artifact("thesis_quarter_lqr"), 0.1)


def _sub(old: str, new: str, text: str = BASE) -> str:
    assert old in text
    return text.replace(old, new, 1)


def run_cli(tmp_path: Path, text: str, capsys, name: str = "bad.toml") -> tuple[int, str, Path]:
    path = tmp_path / name
    path.write_text(text)
    code = main(["run", str(path), "-q"])
    out = capsys.readouterr()
    assert "Traceback" not in out.err
    return code, out.err, path


def assert_one_line_error(err: str, *needles: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    line = lines[0]
    assert line.startswith("error: "), line
    for needle in needles:
        assert needle in line, f"{needle!r} not in {line!r}"
    return line


BAD = {
    "malformed TOML": ("[model\nname = ", ["malformed TOML"]),
    "unknown top-level key": ("colour = 1\n" + BASE, ["colour: unknown key"]),
    "unknown [controller] key": (_sub('kind = "artifact"', 'kind = "artifact"\ngain = 2.0'),
                                 ["controller.gain: unknown key"]),
    "unknown [road] key": (_sub("amplitude = 0.02", "amplitude = 0.02\ncolour = 1"), ["road.colour: unknown key"]),
    "unknown [physics] key": (BASE + "[physics]\nsubsteps = 4\n", ["physics.substeps: unknown key"]),
    "unknown [timing] key": (BASE + "steps = 3\n", ["timing.steps: unknown key"]),
    "unknown [[fault]] key": (BASE + '[[fault]]\nactuator = "u"\nwhen = 1.0\n', ["fault[0].when: unknown key"]),
    "unknown [actuator] key": (BASE + "[actuator]\nstiffness = 1.0\n", ["actuator.stiffness: unknown key"]),
    "unknown [model] key": (_sub('name = "thesis-quarter"', 'name = "thesis-quarter"\ncolour = "red"'),
                            ["model.colour: unknown key"]),
    "control step not a multiple": (
        _sub("control_step = 1e-3", "control_step = 1.5e-4") + "[physics]\ntimestep = 1e-4\n",
        ["timing.control_step", "not a whole multiple"]),
    # a physics step the scenario sets (an automatic one follows the control step: tests/test_timestep.py)
    "control step below physics step": (_sub("control_step = 1e-3", "control_step = 1e-5")
                                        + "[physics]\ntimestep = 2e-4\n", ["timing.control_step"]),
    "unknown model": (_sub("thesis-quarter", "thesis-moon"), ["model.name", "'thesis-moon'"]),
    # The key is reported as plant.parameters.*: see test_parameter_errors_name_the_scenario_key.
    "unknown parameter": (_sub("[road]", "[model.parameters]\nM_x = 1.0\n\n[road]"),
                          ["unknown parameter 'M_x'", "parameters.M_x"]),
    "negative mass": (_sub("[road]", "[model.parameters]\nM_c = -3.0\n\n[road]"),
                      ["parameters.M_c", "must be > 0", "-3"]),
    "non-numeric parameter": (_sub("[road]", '[model.parameters]\nM_c = "heavy"\n\n[road]'),
                              ["parameters.M_c", "'heavy'"]),
    "unknown uncertain parameter": (_sub("[road]", "[model.uncertainty]\nM_x = 0.2\n\n[road]"),
                                    ["model.uncertainty.M_x"]),
    "unknown fault actuator": (BASE + '[[fault]]\nactuator = "zz"\ntime = 1.0\n', ["fault[0].actuator", "'zz'"]),
    # The key is reported as faults[0].*: see test_fault_errors_name_the_scenario_key.
    "efficiency above 1": (BASE + '[[fault]]\nactuator = "u"\nefficiency = 1.5\n', ["efficiency", "[0, 1]", "1.5"]),
    "efficiency below 0": (BASE + '[[fault]]\nactuator = "u"\nefficiency = -0.5\n', ["efficiency", "[0, 1]", "-0.5"]),
    "fault not an array": (BASE + '[fault]\nactuator = "u"\n', ["fault", "[[fault]]"]),
    "unknown controller kind": (_sub('kind = "artifact"', 'kind = "magic"'), ["controller.kind", "'magic'"]),
    "unknown road kind": (_sub('kind = "step"', 'kind = "wavy"'), ["road.kind", "'wavy'"]),
    "unknown integrator": (BASE + '[physics]\nintegrator = "leapfrog"\n', ["physics.integrator", "'leapfrog'"]),
    "negative travel limit": (BASE + "[physics]\ntravel_limit = -0.05\n", ["physics.travel_limit", "must be > 0"]),
    "wrong type": (_sub("duration = 0.1", 'duration = "long"'), ["timing.duration", "'long'"]),
    "negative duration": (_sub("duration = 0.1", "duration = -1.0"), ["timing.duration", "must be > 0"]),
    "negative noise": (_sub('kind = "artifact"', 'kind = "artifact"\nnoise = -0.1'), ["controller.noise"]),
    "skyhook without damping": (_sub('kind = "artifact"', 'kind = "skyhook"'), ["controller.damping"]),
    "missing model name": (_sub('name = "thesis-quarter"', ""), ["model.name", "missing required key"]),
}


@pytest.mark.parametrize("case", list(BAD))
def test_bad_scenario_is_one_line_exit_2(tmp_path, capsys, case):
    text, needles = BAD[case]
    code, err, path = run_cli(tmp_path, text, capsys)
    assert code == 2
    assert_one_line_error(err, str(path), *needles)


def test_missing_scenario_file(tmp_path, capsys):
    path = tmp_path / "nope.toml"
    assert main(["run", str(path), "-q"]) == 2
    assert_one_line_error(capsys.readouterr().err, str(path), "file not found")


def test_missing_artifact_file_is_resolved_against_the_scenario(tmp_path, capsys):
    code, err, _ = run_cli(tmp_path, _sub(str(QUARTER_LQR), "missing.json"), capsys)
    assert code == 2
    assert_one_line_error(err, str(tmp_path / "missing.json"), "controller.path", "file not found")


def test_artifact_that_is_not_json(tmp_path, capsys):
    (tmp_path / "junk.json").write_text("not json at all")
    code, err, _ = run_cli(tmp_path, _sub(str(QUARTER_LQR), "junk.json"), capsys)
    assert code == 2
    assert_one_line_error(err, str(tmp_path / "junk.json"))


def test_artifact_for_another_plant(tmp_path, capsys):
    text = _sub("thesis-quarter", "thesis-half", _sub("amplitude = 0.02", "amplitude = [0.02, 0.03]"))
    code, err, _ = run_cli(tmp_path, text, capsys)
    assert code == 2
    assert_one_line_error(err, str(QUARTER_LQR), "'thesis-quarter'", "'thesis-half'")


def test_bad_scenario_through_a_subprocess(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text(BASE + "colour = 1\n")
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(REPO), os.environ.get("PYTHONPATH", "")]))
    res = subprocess.run([sys.executable, "-m", "suspension_sim.cli", "run", str(path)],
                         capture_output=True, text=True, cwd=REPO, env=env, timeout=120)
    assert res.returncode == 2, res.stderr
    assert "Traceback" not in res.stderr
    assert_one_line_error(res.stderr, str(path), "timing.colour")
    assert res.stdout == ""


# Bugs found by these tests: each one is a test of the behaviour the issue asks for.

@pytest.mark.parametrize("table", ["M_x = 1.0", "M_c = -3.0"])
def test_parameter_errors_name_the_scenario_key(tmp_path, capsys, table):
    code, err, _ = run_cli(tmp_path, _sub("[road]", f"[model.parameters]\n{table}\n\n[road]"), capsys)
    assert code == 2
    assert_one_line_error(err, "model.parameters." + table.split()[0])


@pytest.mark.parametrize("entry", ["efficiency = 1.5", "time = -1.0"])
def test_fault_errors_name_the_scenario_key(tmp_path, capsys, entry):
    code, err, _ = run_cli(tmp_path, BASE + f'[[fault]]\nactuator = "u"\n{entry}\n', capsys)
    assert code == 2
    assert_one_line_error(err, "fault[0]." + entry.split()[0])


def test_negative_seed_is_one_line_error(tmp_path, capsys):
    text = _sub('kind = "artifact"', 'kind = "artifact"\nnoise = 0.01') + "seed = -1\n"
    code, err, path = run_cli(tmp_path, text, capsys)   # an uncaught exception fails the test
    assert code == 2
    assert_one_line_error(err, str(path), "timing.seed")


def test_duration_shorter_than_a_control_step(tmp_path, capsys):
    code, err, path = run_cli(tmp_path, _sub("duration = 0.1", "duration = 1e-4"), capsys)
    if code == 2:
        assert_one_line_error(err, str(path), "timing.duration")
    else:
        assert code == 0


def test_noise_of_the_wrong_length_names_the_file(tmp_path, capsys):
    code, err, path = run_cli(tmp_path, _sub('kind = "artifact"', 'kind = "artifact"\nnoise = [0.1, 0.2]'), capsys)
    assert code == 2
    assert_one_line_error(err, "controller.noise", str(path))


# ---------------------------------------------------------------- determinism

def _same(a, b) -> bool:
    return all(np.array_equal(getattr(a, k), getattr(b, k))
               for k in ("x", "qpos", "qvel", "command", "ctrl", "strut_force", "tyre_force"))


@pytest.mark.parametrize("noise", [0.0, 0.01, [0.001, 0.002, 0.01, 0.02]])
def test_same_scenario_and_seed_is_bit_identical(tmp_path, noise):
    data = quarter(model={"name": "thesis-quarter", "uncertainty": {"M_s": 0.2, "M_c": 0.2}},
                   controller={"noise": noise}, timing={"duration": 0.3, "seed": 7})
    _, a = simulate(data, tmp_path)
    _, b = simulate(data, tmp_path)
    assert a.nsim == b.nsim == 5
    assert all(s.ok for s in a.status + b.status)
    assert _same(a, b)


def test_seed_matters_with_noise_and_noise_matters(tmp_path):
    data = quarter(controller={"noise": 0.01}, timing={"duration": 0.3, "seed": 0})
    _, a = simulate(data, tmp_path)
    _, b = simulate(quarter(controller={"noise": 0.01}, timing={"duration": 0.3, "seed": 1}), tmp_path)
    _, quiet = simulate(quarter(timing={"duration": 0.3, "seed": 0}), tmp_path)
    assert not np.array_equal(a.x, b.x)
    assert not np.array_equal(a.command, b.command)
    assert not np.array_equal(a.x, quiet.x)
    # Without noise the seed changes nothing.
    _, quiet1 = simulate(quarter(timing={"duration": 0.3, "seed": 1}), tmp_path)
    assert _same(quiet, quiet1)


# ---------------------------------------------------------------- shipped scenarios

SHIPPED = sorted(p.name for p in SCENARIOS.glob("*.toml"))
SHORT = 0.3


# the word a shipped scenario's file name starts with, and the model it must run
MODEL_OF = {"bench": "quanser-bench", "quarter": "thesis-quarter", "half": "thesis-half", "full": "thesis-full"}


def test_shipped_scenarios_are_these_and_their_names_say_their_model():
    assert SHIPPED == ["bench_sof_15s.toml", "full_bump_50.toml", "full_bump_dd_failed.toml",
                       "full_bump_td_failed.toml", "full_bump_td_failed_printed_h2.toml", "full_cleat_h2gc_50.toml",
                       "half_step_h2gc_20.toml", "quarter_cleat_ring_rolling.toml", "quarter_step_h2gc_20.toml",
                       "quarter_step_h2gc_50.toml", "quarter_step_lqr_20.toml", "quarter_step_lqr_50.toml"]
    for name in SHIPPED:
        assert load_scenario(SCENARIOS / name).model == MODEL_OF[name.split("_")[0]], name


def _check_run(r, tr, duration):
    assert tr.nsim == len(r.models) == len(tr.labels) == len(tr.status)
    assert tr.labels[0] == "nominal"
    for label, st in zip(tr.labels, tr.status):
        assert st.ok, f"{label}: {st.reason} at t = {st.stopped_at}"
    assert tr.t[-1] == pytest.approx(duration, rel=1e-12)
    for key in ("x", "qpos", "qvel", "command", "ctrl", "strut_force", "tyre_force", "tyre_length"):
        assert np.isfinite(getattr(tr, key)).all(), key


def _expected_nsim(data) -> int:
    unc = data.get("model", {}).get("uncertainty", {})
    return 1 + 2 ** len(unc) if unc else 1


@pytest.mark.parametrize("name", [n for n in SHIPPED if "bench" not in n])
def test_shipped_scenario_runs(name):
    path = SCENARIOS / name
    assert load_scenario(path).name == path.stem      # parses as shipped
    data = load_toml(path)
    failed = "failed" in name
    # The failed-actuator scenarios are single runs with the bump at 1 s: keep them whole.
    duration = data["timing"]["duration"] if failed else SHORT
    data["timing"]["duration"] = duration
    r, tr = run(parse_scenario(data, name=path.stem, file=str(path)))
    _check_run(r, tr, duration)
    assert tr.nsim == _expected_nsim(data)
    assert np.abs(tr.command).max() > 0
    if failed:
        (fault,) = data["fault"]
        i = r.models[0].actuators.index(fault["actuator"])
        assert fault["efficiency"] == 0.0 and fault["time"] == 0.0
        # The failed strut only ever holds its static force; the controller still commands it (but for the
        # thesis's printed td-failed gain, designed without td: its td row is zero).
        assert np.array_equal(tr.ctrl[:, :, i], np.broadcast_to(tr.ctrl[:, :1, i], tr.ctrl[:, :, i].shape))
        if "printed" in name:
            assert not tr.command[:, :, i].any()
        else:
            assert np.abs(tr.command[:, :, i]).max() > 0
        healthy = [j for j in range(len(r.models[0].actuators)) if j != i]
        assert np.ptp(tr.ctrl[:, :, healthy], axis=1).min() > 0


def test_bench_scenario_phases_at_full_length():
    path = SCENARIOS / "bench_sof_15s.toml"
    r, tr = run(load_scenario(path))
    _check_run(r, tr, 15.0)
    assert tr.nsim == 2
    assert sorted(p["M_s"] for p in tr.parameters) == [1.455, 2.45]
    t = tr.t[:-1]
    open_loop, closed, derated = t < 5.0, (t >= 5.0) & (t < 10.0), t >= 10.0
    assert np.count_nonzero(open_loop) == 5000
    # Open loop 0-5 s: no command at all.
    assert np.all(tr.command[:, open_loop] == 0.0)
    assert np.all(tr.ctrl[:, open_loop] == 0.0)
    # Closed loop from 5 s, the actuator at full efficiency ...
    assert np.all(np.abs(tr.command[:, closed]).max(axis=(1, 2)) > 0)
    # the fast loop applies a folded law and recovers the command afterwards: equal to round-off
    np.testing.assert_allclose(tr.ctrl[:, closed], tr.command[:, closed], rtol=1e-9, atol=1e-12)
    # ... and at half from 10 s.
    assert np.all(np.abs(tr.command[:, derated]).max(axis=(1, 2)) > 0)
    np.testing.assert_allclose(tr.ctrl[:, derated], 0.5 * tr.command[:, derated], rtol=1e-9, atol=1e-12)
    # The road is the square wave the whole time.
    assert np.abs(tr.road).max() > 0.01


# ---------------------------------------------------------------- suspension-sim run

SMALL = """
description = "a tiny scenario"
[model]
name = "thesis-quarter"
[model.uncertainty]
M_s = 0.2
M_c = 0.2
[road]
kind = "step"
amplitude = 0.02
[controller]
kind = "artifact"
path = "ctrl/lqr.json"
[timing]
control_step = 1e-3
duration = 0.2
"""


def test_cli_run_prints_one_row_per_simulation_and_writes_json(tmp_path, capsys):
    (tmp_path / "ctrl").mkdir()
    shutil.copy(QUARTER_LQR, tmp_path / "ctrl" / "lqr.json")   # paths are relative to the scenario file
    path = tmp_path / "tiny.toml"
    path.write_text(SMALL)
    out_json = tmp_path / "out" / "metrics.json"
    assert main(["run", str(path), "--json", str(out_json), "-o", str(tmp_path / "run.mcap"), "-q"]) == 0
    out = capsys.readouterr()
    assert out.err == ""
    lines = out.out.splitlines()
    assert lines[0].startswith("tiny: 5 simulation(s), controller thesis_quarter_lqr")
    head = next(i for i, line in enumerate(lines) if line.startswith("simulation"))
    assert set(lines[head + 1]) == {"-"}
    end = next(i for i, line in enumerate(lines) if line.startswith("units:"))
    rows = lines[head + 2:end]
    assert len(rows) == 5
    assert rows[0].startswith("nominal") and all(row.startswith("vertex ") for row in rows[1:])
    assert all(row.endswith(" ok") for row in rows)
    assert lines[-1] == f"wrote {out_json}"
    body = json.loads(out_json.read_text())
    assert body["scenario"] == "tiny"
    sims = body["simulations"]
    assert len(sims) == 5
    assert [s["label"] for s in sims] == [row.split("  ")[0].strip() for row in rows]
    assert all(s["ok"] and s["status"] == "ok" for s in sims)
    assert all(np.isfinite(s["peak_body_acceleration"]) and s["peak_body_acceleration"] > 0 for s in sims)


def test_cli_run_without_quiet_reports_on_stderr(tmp_path, capsys):
    shutil.copy(QUARTER_LQR, tmp_path / "lqr.json")
    path = tmp_path / "tiny.toml"
    path.write_text(SMALL.replace("ctrl/lqr.json", "lqr.json").replace("[model.uncertainty]\nM_s = 0.2\nM_c = 0.2\n", ""))
    assert main(["run", str(path), "-o", str(tmp_path / "run.mcap")]) == 0
    out = capsys.readouterr()
    assert out.err.startswith("scenario tiny: thesis-quarter, 0.2 s")
    assert "1 simulation(s)" in out.out


# ---------------------------------------------------------------- skyhook and passive

# The passive variants: on the active ones (no spring) a road step never reaches the body.

def test_skyhook_quarter_car_is_minus_damping_times_body_velocity(tmp_path):
    c = 2500.0
    r, tr = simulate(quarter(model={"name": "thesis-quarter", "variant": "passive"},
                             controller={"kind": "skyhook", "damping": c, "path": None}), tmp_path)
    _check_run(r, tr, 0.2)
    assert r.controller.name == "skyhook"
    heave = probes(r.models[0]).heave_dof
    v = tr.qvel[:, :-1, heave]
    assert np.abs(v).max() > 1e-3
    np.testing.assert_allclose(tr.command[:, :, 0], -c * v, rtol=1e-9, atol=1e-9 * c * np.abs(v).max())


def test_skyhook_half_car_uses_the_velocity_above_each_corner(tmp_path):
    c = 3000.0
    data = quarter(model={"name": "thesis-half", "variant": "passive"}, road={"kind": "step", "amplitude": [0.02, 0.03]},
                   controller={"kind": "skyhook", "damping": c, "path": None})
    r, tr = simulate(data, tmp_path)
    _check_run(r, tr, 0.2)
    V = probes(r.models[0]).body_velocity          # (corners, nv)
    v = tr.qvel[:, :-1] @ V.T
    assert np.abs(v[..., 0] - v[..., 1]).max() > 1e-4   # the body pitches: corners differ
    np.testing.assert_allclose(tr.command, -c * v, rtol=1e-9, atol=1e-9 * c * np.abs(v).max())


@pytest.mark.parametrize("variant", ["active", "passive"])
def test_passive_controller_commands_exactly_zero(tmp_path, variant):
    data = quarter(model={"name": "thesis-quarter", "variant": variant},
                   controller={"kind": "passive", "path": None})
    r, tr = simulate(data, tmp_path)
    _check_run(r, tr, 0.2)
    assert r.controller.name == "passive" and r.artifact is None
    assert np.all(tr.command == 0.0)
    # The strut ctrl is the static feedforward only, constant in time.
    assert np.array_equal(tr.ctrl, np.broadcast_to(tr.ctrl[:, :1], tr.ctrl.shape))
    assert np.abs(tr.x).max() > 1e-3   # the road moved it


# ---------------------------------------------------------------- committed artifacts

ARTIFACTS = sorted(p.name for p in CONTROLLERS.glob("*.json"))


def test_the_committed_artifacts_are_these():
    assert ARTIFACTS == ["paper_bench_sof.json", "quanser_bench_lqr.json", "thesis_full_h2gc_50.json",
                         "thesis_full_lqr.json", "thesis_half_h2gc_20.json", "thesis_half_lqr.json",
                         "thesis_quarter_h2gc_20.json", "thesis_quarter_h2gc_50.json", "thesis_quarter_lqr.json",
                         "thesis_quarter_youla.json"]


@pytest.mark.parametrize("name", ARTIFACTS)
def test_committed_artifact_is_not_stale(name):
    artifact = CONTROLLERS / name
    spec = artifact.with_suffix(".toml")
    hint = f"re-run `suspension-sim synth controllers/{spec.name} -o controllers/{artifact.name}`"
    assert spec.is_file(), f"controllers/{name} has no spec controllers/{spec.name} next to it"
    stored = json.loads(artifact.read_text()).get("spec")
    assert stored == load_toml(spec), (
        f"controllers/{artifact.name} was synthesized from a different spec than controllers/{spec.name}: {hint}")
