"""#12's value checks on scenarios, the run's size, road heights, and early divergence on both engines.

Each bad value is one line naming the file, the key and the value (exit code 2 from the CLI); each
check is asserted with its exact message.  The divergence tests hold both engines to stopping a
simulation at the first control sample whose state or command is non-finite or absurd.
"""
from __future__ import annotations

import copy
import math
import os

import numpy as np
import pytest

from scenario_files import REPO
from suspension_sim import budget, compiled
from suspension_sim import model as mj
from suspension_sim.cli import main
from suspension_sim.controllers import StateFeedback
from suspension_sim.errors import SuspensionSimError
from suspension_sim.plants import nominal_values
from suspension_sim.runner import LoopSettings, run_batch
from suspension_sim.scenario import build_run, parse_scenario

COMPILED = pytest.param("compiled", marks=pytest.mark.skipif(bool(compiled.unavailable()),
                                                             reason=compiled.unavailable() or "built"))
LQR = REPO / "controllers" / "thesis_quarter_lqr.json"
FILE = "/scenarios/s.toml"


def quarter(**sections) -> dict:
    """A 0.1 s quarter-car road step under LQR; ``sections`` update (or add) its tables."""
    data = {"model": {"name": "thesis-quarter"}, "road": {"kind": "step", "amplitude": 0.02},
            "controller": {"kind": "artifact", "path": str(LQR)},
            "timing": {"control_step": 1e-3, "duration": 0.1}}
    for name, table in sections.items():
        if isinstance(table, dict) and isinstance(data.get(name), dict):
            data[name] = {k: v for k, v in {**data[name], **table}.items() if v is not None}
        else:
            data[name] = table
    return data


def error_of(fn) -> str:
    with pytest.raises(SuspensionSimError) as info:
        fn()
    text = str(info.value)
    assert "\n" not in text
    return text


def parse_error(data: dict) -> str:
    return error_of(lambda: parse_scenario(copy.deepcopy(data), "s", FILE))


def fault(**entry) -> list:
    return [{"actuator": "u", "time": 0.05, "efficiency": 0.5, **entry}]


INF, NAN = math.inf, math.nan
BAD_VALUES = {   # the issue's cases, and each time, step, noise and limit at inf, nan, negative and huge
    "duration inf": (quarter(timing={"duration": INF}), "timing.duration: must be finite, got inf"),
    "duration nan": (quarter(timing={"duration": NAN}), "timing.duration: must be finite, got nan"),
    "duration -1": (quarter(timing={"duration": -1.0}), "timing.duration: must be > 0, got -1"),
    "duration int64": (quarter(timing={"duration": 9223372036854775807}),
                       "timing.duration: must be <= 1e+06, got 9.22337e+18"),
    "control_step inf": (quarter(timing={"control_step": INF}), "timing.control_step: must be finite, got inf"),
    "control_step 0": (quarter(timing={"control_step": 0.0}), "timing.control_step: must be > 0, got 0"),
    "control_step huge": (quarter(timing={"control_step": 1e300}), "timing.control_step: must be <= 1e+06, got 1e+300"),
    "timestep 1e-9": (quarter(physics={"timestep": 1e-9}), "physics.timestep: must be >= 1e-06, got 1e-09"),
    "timestep nan": (quarter(physics={"timestep": NAN}), "physics.timestep: must be finite, got nan"),
    "timestep 0": (quarter(physics={"timestep": 0.0}), "physics.timestep: must be >= 1e-06, got 0"),
    "timestep 5": (quarter(physics={"timestep": 5.0}), "physics.timestep: must be <= 1, got 5"),
    "start nan": (quarter(controller={"start": NAN}), "controller.start: must be finite, got nan"),
    "start inf": (quarter(controller={"start": INF}), "controller.start: must be finite, got inf"),
    "start -1": (quarter(controller={"start": -1.0}), "controller.start: must be >= 0, got -1"),
    "noise nan": (quarter(controller={"noise": NAN}), "controller.noise: must be finite, got nan"),
    "noise -1": (quarter(controller={"noise": -1.0}), "controller.noise: must be >= 0, got -1"),
    "noise list nan": (quarter(controller={"noise": [0.0, NAN]}), "controller.noise: must be finite, got nan"),
    "noise string": (quarter(controller={"noise": "abc"}), "controller.noise: expected a number, got 'abc'"),
    "fault time inf": (quarter(fault=fault(time=INF)), "fault[0].time: must be finite, got inf"),
    "fault time 1e300": (quarter(fault=fault(time=1e300)), "fault[0].time: must be <= 1e+06, got 1e+300"),
    "fault time nan": (quarter(fault=fault(time=NAN)), "fault[0].time: must be finite, got nan"),
    "fault efficiency nan": (quarter(fault=fault(efficiency=NAN)), "fault[0].efficiency: must be finite, got nan"),
    "lag inf": (quarter(actuator={"lag": INF}), "actuator.lag: must be finite, got inf"),
    "lag 0": (quarter(actuator={"lag": 0.0}), "actuator.lag: must be > 0, got 0"),
    "force limit nan": (quarter(actuator={"force_limit": NAN}), "actuator.force_limit: must be finite, got nan"),
    "rate limit -1": (quarter(actuator={"rate_limit": -1.0}), "actuator.rate_limit: must be > 0, got -1"),
    "travel limit inf": (quarter(physics={"travel_limit": INF}), "physics.travel_limit: must be finite, got inf"),
    "travel limit huge": (quarter(physics={"travel_limit": 1e6}), "physics.travel_limit: must be <= 10, got 1e+06"),
    "step road at nan": (quarter(road={"time": NAN}), "road.time: must be finite, got nan"),
    "bump amplitude nan": (quarter(road={"kind": "bump", "amplitude": NAN}), "road.amplitude: must be finite, got nan"),
    "skyhook damping inf": (quarter(controller={"kind": "skyhook", "damping": INF, "path": None}),
                            "controller.damping: must be finite, got inf"),
    "seed -1": (quarter(timing={"seed": -1}), "timing.seed: must be >= 0, got -1"),
    "seed float": (quarter(timing={"seed": 1.5}), "timing.seed: expected an integer, got 1.5"),
}


@pytest.mark.parametrize("case", list(BAD_VALUES))
def test_a_bad_value_is_one_line_naming_file_key_and_value(case):
    data, message = BAD_VALUES[case]
    assert parse_error(data) == f"{FILE}: {message}"


def test_the_physics_step_floor_is_accepted_and_documented():
    s = parse_scenario(quarter(physics={"timestep": 1e-6}), "s", FILE)
    assert s.physics.timestep == 1e-6
    readme = (REPO / "README.md").read_text()
    assert "1e-6" in readme and "physics.timestep" in readme


# ---------------------------------------------------------------- bounded work, before anything is allocated

def test_an_hour_long_run_is_refused_with_the_estimate_and_the_option(monkeypatch):
    monkeypatch.delenv(budget.ENVIRONMENT, raising=False)
    s = parse_scenario(quarter(timing={"duration": 3600.0}, model={"uncertainty": {"M_s": 0.2}}), "s", FILE)
    assert error_of(lambda: build_run(s)) == (
        f"{FILE}: timing.duration: the run would hold 3.6e+06 samples x 24 signals x 3 simulation(s) = "
        "2.59e+08 values, past the limit of 2e+08; raise it with --max-values N (or SUSPENSION_SIM_MAX_VALUES)")


def test_physics_steps_are_budgeted_too(monkeypatch):
    monkeypatch.setenv(budget.ENVIRONMENT, "1000000")
    s = parse_scenario(quarter(physics={"timestep": 1e-6}, timing={"duration": 2.0}), "s", FILE)
    assert error_of(lambda: build_run(s)) == (
        f"{FILE}: timing.duration: the run would take 2e+06 physics steps x 1 simulation(s) = 2e+06 MuJoCo "
        "steps, past the limit of 1e+06; raise it with --max-values N (or SUSPENSION_SIM_MAX_VALUES)")


def test_max_values_holds_for_its_own_command_only(monkeypatch, tmp_path, capsys):
    monkeypatch.delenv(budget.ENVIRONMENT, raising=False)
    path = tmp_path / "q.toml"
    path.write_text('[model]\nname = "thesis-quarter"\n[road]\nkind = "step"\namplitude = 0.02\n'
                    f'[controller]\nkind = "artifact"\npath = "{LQR}"\n'
                    "[timing]\ncontrol_step = 1e-3\nduration = 0.1\n")
    out = str(tmp_path / "out.mcap")
    assert main(["--max-values", "10", "run", str(path), "-q", "-o", out]) == 2
    assert "past the limit of 10;" in capsys.readouterr().err
    assert budget.ENVIRONMENT not in os.environ   # an in-process call leaves no limit behind
    assert main(["run", str(path), "-q", "-o", out]) == 0
    monkeypatch.setenv(budget.ENVIRONMENT, "123456789")
    assert main(["--max-values", "10", "run", str(path), "-q", "-o", out]) == 2
    assert os.environ[budget.ENVIRONMENT] == "123456789"   # the caller's own setting comes back


@pytest.mark.parametrize("rolling", [False, True])
def test_a_ring_road_past_the_limits_is_refused_before_it_is_built(monkeypatch, rolling):
    """The ring's road grows with speed x duration (the fuzz's 1e9 m/s road gave MuJoCo's TypeError)."""
    monkeypatch.delenv(budget.ENVIRONMENT, raising=False)
    road = {"kind": "cleat", "height": 0.02, "length": 0.1, "speed": 1e9, "start": 0.05, "amplitude": None}
    s = parse_scenario(quarter(physics={"tyre": "ring", "rolling": rolling}, road=road), "s", FILE)
    assert error_of(lambda: build_run(s)) == (
        f"{FILE}: physics.road_grid: the ring tyre's road would be 5e+09 heightfield columns x 1 corner(s) "
        "(1e+09 m/s for 0.1 s at a 0.02 m grid), past the limit of 2e+08 values; raise it with --max-values N "
        "(or SUSPENSION_SIM_MAX_VALUES)")
    monkeypatch.setenv(budget.ENVIRONMENT, "1e12")   # a raised limit still meets MuJoCo's int sizes
    assert error_of(lambda: build_run(s)).endswith("past MuJoCo's limit of 2147483647 columns")


def test_an_iso_8608_road_of_1e9_s_is_refused_before_it_is_generated(monkeypatch):
    monkeypatch.delenv(budget.ENVIRONMENT, raising=False)
    data = quarter(road={"kind": "iso8608", "class": "C", "duration": 1e9, "speed": 20.0, "amplitude": None})
    assert parse_error(data).startswith(f"{FILE}: road.duration: the ISO 8608 road profile would hold 1.811e+12 "
                                        "samples x 1 signals x 1 simulation(s) = 1.81e+12 values, past the limit")


def test_a_road_of_a_million_metres_is_refused_before_the_run():
    s = parse_scenario(quarter(road={"amplitude": 1e6, "time": 0.05}), "s", FILE)
    assert error_of(lambda: build_run(s)) == f"{FILE}: road: reaches 1e+06 m at t = 0.05 s, past the limit of +-10 m"
    ten = parse_scenario(quarter(road={"amplitude": 10.0}), "s", FILE)
    assert build_run(ten).heights.max() == 10.0   # the limit itself is allowed


CLI_CASES = {   # the CLI's view of some of the above: one line, exit 2
    "timestep": ("[physics]\ntimestep = 1e-9\n", "physics.timestep: must be >= 1e-06, got 1e-09"),
    "duration": ("[timing]\ncontrol_step = 1e-3\nduration = 9223372036854775807\n",
                 "timing.duration: must be <= 1e+06, got 9.22337e+18"),
    "fault": ('[[fault]]\nactuator = "u"\ntime = inf\n', "fault[0].time: must be finite, got inf"),
    "road": ("[road]\nkind = \"step\"\namplitude = 1e6\n", "road: reaches 1e+06 m at t = 0 s, past the limit of +-10 m"),
}


@pytest.mark.parametrize("case", list(CLI_CASES))
def test_the_cli_says_it_in_one_line_with_exit_2(case, tmp_path, capsys):
    table, message = CLI_CASES[case]
    tables = {"[model]": '[model]\nname = "thesis-quarter"\n',
              "[road]": '[road]\nkind = "step"\namplitude = 0.02\n',
              "[controller]": f'[controller]\nkind = "artifact"\npath = "{LQR}"\n',
              "[timing]": "[timing]\ncontrol_step = 1e-3\nduration = 0.1\n"}
    head = table.split("\n", 1)[0]
    if head in tables:
        tables[head] = table
    text = "".join(tables.values()) + ("" if head in tables else table)
    path = tmp_path / "bad.toml"
    path.write_text(text)
    assert main(["run", str(path), "-q", "-o", str(tmp_path / "out.mcap")]) == 2
    err = capsys.readouterr().err
    assert err == f"error: {path}: {message}\n"
    assert not (tmp_path / "out.mcap").exists()


# ---------------------------------------------------------------- early divergence, on both engines

def _quarter_models(*damping):
    opts = mj.PhysicsOptions(unilateral_tyre=False, travel_limits=False, passive=True)
    return [mj.compile_model("thesis-quarter", nominal_values("thesis-quarter", {"C_s": c}), opts) for c in damping]


def _runs(models, K, N, **loop):
    heights = np.full((N + 1, 1), 0.01)
    settings = LoopSettings(duration=N * 1e-3, control_step=1e-3, **loop)
    engines = ["compiled", "batch"] if not compiled.unavailable() else ["batch"]
    return [run_batch(models, heights, StateFeedback(np.array(K, float), None), settings, engine=e)
            for e in engines]


def _first(mask) -> int:
    return int(np.flatnonzero(mask)[0])


def test_a_runaway_state_stops_at_the_first_sample_past_the_limit_on_both_engines():
    runs = _runs(_quarter_models(6000.0, 500.0), [[0.0, 0.0, 0.0, 3000.0]], 5000)
    k_stop = []
    for tr in runs:
        assert tr.status[0].ok and "beyond 100" in tr.status[1].reason
        k = round(tr.status[1].stopped_at / 1e-3)
        assert _first(np.abs(tr.x[1]).max(axis=1) > 100.0) == k   # no sample before it was past the limit
        k_stop.append(k)
    assert len(set(k_stop)) == 1
    if len(runs) == 2:
        np.testing.assert_array_equal(runs[0].x[1][:k_stop[0] + 1], runs[1].x[1][:k_stop[0] + 1])


def test_a_nan_gain_stops_at_the_first_command_which_is_never_applied():
    for tr in _runs(_quarter_models(6000.0), [[NAN, 0.0, 0.0, 0.0]], 100):
        assert tr.status[0].stopped_at == 0.0 and tr.status[0].reason == "diverged: non-finite command", tr.engine
        assert np.isfinite(tr.x[0]).all() and np.abs(tr.x[0]).max() == 0.0   # it never moved


def test_an_absurd_command_stops_before_it_is_applied_on_both_engines():
    runs = _runs(_quarter_models(6000.0, 6000.0), [[0.0, 0.0, 0.0, 1e12]], 100)
    for tr in runs:
        st = tr.status[0]
        assert st.reason == "diverged: a command beyond 1e+08", tr.engine
        k = round(st.stopped_at / 1e-3)
        assert _first(np.abs(tr.command[0][:, 0]) > 1e8) == k > 0
        assert np.array_equal(tr.x[0][k], tr.x[0][-1])   # frozen from the stop on: the command was not applied
    assert len({tr.status[0] for tr in runs}) == 1 and len({tr.status[1] for tr in runs}) == 1


# ---------------------------------------------------------------- artifacts: validated on load

def _artifact(name: str) -> dict:
    import json
    return json.loads((REPO / "controllers" / f"{name}.json").read_text())


ARTIFACT_ODDITIES = {   # (artifact, its change, the one-line message at load)
    "K a string": ("thesis_quarter_h2gc_20", {"K": "abc"}, "K: expected a list, got 'abc'"),
    "bound a string": ("thesis_quarter_h2gc_20", {"bound": "abc"}, "bound: expected a number, got 'abc'"),
    "unknown measured name": ("paper_bench_sof", {"measured": ["zz"]},
                              "measured: unknown state 'zz'; the artifact's states: x1, x2, x3, x4"),
    "change of variables 1x2": ("thesis_quarter_h2gc_20", {"change_of_variables": [[1.0, 2.0]]},
                                "change_of_variables: must be 4xn, got shape 1x2"),
    "change of variables nan": ("thesis_quarter_h2gc_20", {"change_of_variables": [[NAN]] * 4},
                                "change_of_variables: must be finite, got nan"),
    "gain 1e300": ("thesis_quarter_h2gc_20", {"K": [[1e300, 0.0, 0.0, 0.0]]}, "K: must be <= 1e+12, got 1e+300"),
    "gain nan": ("thesis_quarter_h2gc_20", {"K": [[NAN, 0.0, 0.0, 0.0]]}, "K: must be finite, got nan"),
    "verified with a nan bound": ("thesis_quarter_h2gc_20", {"bound": "nan"},
                                  "bound: a verified design has a finite bound, got nan"),
    "verification vertex a number": ("thesis_quarter_h2gc_20", {"verification.vertex": [1.0]},
                                     "verification: malformed verification record (vertex must be a list of "
                                     "tables, got [1.0])"),
}


@pytest.mark.parametrize("case", list(ARTIFACT_ODDITIES))
def test_an_odd_artifact_is_one_line_at_load(case):
    from suspension_sim.artifact import from_json
    name, change, message = ARTIFACT_ODDITIES[case]
    data = _artifact(name)
    for key, value in change.items():
        *head, last = key.split(".")
        target = data
        for k in head:
            target = target[k]
        target[last] = value
    assert error_of(lambda: from_json(data, "a.json")) == f"a.json: {message}"


def test_a_change_of_variables_for_other_road_inputs_is_one_line_when_the_run_is_built(tmp_path):
    import json
    data = _artifact("thesis_quarter_h2gc_20")
    data["change_of_variables"] = [[1.0, 2.0]] * 4
    path = tmp_path / "a.json"
    path.write_text(json.dumps(data))
    s = parse_scenario(quarter(controller={"path": str(path)}), "s", FILE)
    assert error_of(lambda: build_run(s)) == (f"{path}: change_of_variables: has shape (4, 2), expected (4, 1) "
                                              "(states x road inputs w)")


def test_counts_the_c_loop_cannot_hold_are_one_line_whatever_the_budget():
    from suspension_sim.runner import substeps
    assert error_of(lambda: substeps(1.0, 1e-10)) == (
        "timing.control_step: control step 1 s is 1e+10 physics steps of 1e-10 s, past 2147483647")
    cm = _quarter_models(6000.0)
    settings = LoopSettings(duration=1e7, control_step=1e-3)
    assert error_of(lambda: run_batch(cm, np.zeros((2, 1)), StateFeedback(np.zeros((1, 4)), None), settings)) == (
        "timing.duration: 1e+10 control samples, past 2147483646")
