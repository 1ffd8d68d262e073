"""The Python API (suspension_sim.api), and controllers designed elsewhere through the whole path:
scenario files, the loop, the log and replay."""
from __future__ import annotations

import numpy as np
import pytest
import scipy.io

from suspension_sim import api, imported
from suspension_sim.errors import SuspensionSimError
from suspension_sim.replay import replay
from suspension_sim.resources import folder

BENCH = """
[model]
name = "quanser-bench"
[model.uncertainty]
M_s = [1.455, 2.45]
[road]
kind = "step"
amplitude = 0.01
time = 0.05
[controller]
{controller}
[timing]
control_step = 1e-3
duration = 0.5
"""


def _sof_mat(tmp_path):
    art = api.load_scenario  # noqa: F841  (the API module imports nothing heavy until called)
    from suspension_sim.artifact import load_artifact
    a = load_artifact(folder("controllers") / "paper_bench_sof.json")
    scipy.io.savemat(tmp_path / "sof.mat", {"D": a.gain, "inputs": np.array(a.measured, dtype=object),
                                            "outputs": np.array(["F_c"], dtype=object), "unit": "N", "sign": 1.0})
    return a


def test_lti_kind_in_a_scenario_runs_logs_and_replays_bit_for_bit(tmp_path):
    _sof_mat(tmp_path)
    path = tmp_path / "s.toml"
    path.write_text(BENCH.format(controller='kind = "lti"\npath = "sof.mat"'))
    ours = api.run(path, log=tmp_path / "s.mcap")
    art_path = tmp_path / "a.toml"
    art_path.write_text(BENCH.format(controller=f'kind = "artifact"\npath = "{folder("controllers") / "paper_bench_sof.json"}"'))
    ref = api.run(art_path)
    assert np.array_equal(ours.trajectories.x, ref.trajectories.x)
    assert np.array_equal(ours.trajectories.command, ref.trajectories.command)
    result = replay(tmp_path / "s.mcap")
    assert result.identical, result.describe()


def test_python_control_system_through_the_api_replays_from_its_log(tmp_path):
    control = pytest.importorskip("control")
    K = control.ss([[-50.0]], [[1.0, 0.0]], [[-30.0]], [[-2000.0, -80.0]], inputs=["travel", "body_vel"],
                   outputs=["F_c"])
    result = api.run(folder("scenarios") / "bench_sof_15s.toml", controller=api.lti(K, unit="N", sign=1),
                     log=tmp_path / "k.mcap")
    assert result.run.controller.name == "lti" and result.trajectories.status[0].ok
    assert replay(tmp_path / "k.mcap").identical


def test_python_callable_equals_the_linear_law_and_replays(tmp_path):
    path = tmp_path / "c.toml"
    path.write_text(BENCH.format(controller='kind = "callable"\ntarget = "python_controllers:bench_sof"\n'
                                            'inputs = ["x1", "x2"]\nunit = "N"\nsign = 1'))
    ours = api.run(path, log=tmp_path / "c.mcap")
    _sof_mat(tmp_path)
    lin = tmp_path / "l.toml"
    lin.write_text(BENCH.format(controller='kind = "lti"\npath = "sof.mat"'))
    ref = api.run(lin, engine="batch")
    np.testing.assert_allclose(ours.trajectories.command, ref.trajectories.command, rtol=0, atol=1e-9)
    assert replay(tmp_path / "c.mcap").identical


def test_a_stateful_saturating_callable_saturates():
    import python_controllers as pc
    c = api.python_controller(pc.saturated, inputs=["x1", "x2"], outputs=["F_c"], unit="N", sign=1,
                              target="python_controllers:saturated")
    result = api.run(folder("scenarios") / "bench_sof_15s.toml", controller=c)
    assert np.abs(result.trajectories.command).max() == pytest.approx(5.0)


def test_a_callable_without_target_is_not_replayable(tmp_path):
    c = api.python_controller(lambda: (lambda t, y: np.zeros(1)), inputs=["x1"], outputs=["F_c"])
    api.run(folder("scenarios") / "bench_sof_15s.toml", controller=c, log=tmp_path / "n.mcap")
    with pytest.raises(SuspensionSimError, match="Python callable with no target"):
        replay(tmp_path / "n.mcap")


def test_python_control_system_needs_its_unit_and_sign():
    control = pytest.importorskip("control")
    with pytest.raises(SuspensionSimError, match="needs its command's unit and sign"):
        api.build("bench_sof_15s", controller=control.ss([], [], [], [[1.0]], inputs=["x1"], outputs=["F_c"]))


def test_strict_run_refuses_an_unstable_imported_controller(tmp_path, capsys):
    from suspension_sim.cli import main
    np.savez(tmp_path / "bad.npz", D=np.array([[2e5, 0.0]]), inputs=np.array(["travel", "body_vel"]),
             outputs=np.array(["F_c"]), unit="N", sign=1)
    path = tmp_path / "s.toml"
    path.write_text(BENCH.format(controller='kind = "lti"\npath = "bad.npz"'))
    assert main(["run", str(path), "--strict", "-q", "-o", str(tmp_path / "s.mcap")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "unstable at 2 of 2 point(s)" in err[0]   # nominal = the light vertex, and the heavy one


def test_discrete_sample_time_not_a_multiple_of_the_physics_step_is_one_line(tmp_path, capsys):
    from suspension_sim.cli import main
    np.savez(tmp_path / "d.npz", D=np.array([[-2000.0, -80.0]]), inputs=np.array(["travel", "body_vel"]),
             outputs=np.array(["F_c"]), unit="N", sign=1, dt=1.5e-3)
    path = tmp_path / "s.toml"
    path.write_text(BENCH.format(controller='kind = "lti"\npath = "d.npz"'))
    assert main(["run", str(path), "-q", "-o", str(tmp_path / "s.mcap")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "sample time 0.0015 s differs from the control step 0.001 s" in err[0]


def test_log_frame_and_arrays(tmp_path):
    pd = pytest.importorskip("pandas")
    result = api.run("quarter_step_lqr_20", log=tmp_path / "q.mcap")
    frame = api.log_frame(result.log)
    assert isinstance(frame, pd.DataFrame)
    n = result.trajectories.command.shape[1]
    assert len(frame) == result.trajectories.nsim * n
    nominal = frame[frame.simulation == "nominal"]
    np.testing.assert_array_equal(nominal["y_c"].to_numpy(), result.trajectories.x[0, :n, 1])
    np.testing.assert_array_equal(nominal["command_u"].to_numpy(), result.trajectories.command[0, :, 0])
