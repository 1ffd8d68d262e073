"""Controllers designed elsewhere (suspension_sim.imported), checked against python-control.

The reference for the loop is python-control's own simulation of the same
sampled-data loop: the plant discretized by ZOH at the control step, the
controller discretized as the loop does it, closed with ``interconnect``
and simulated with ``forced_response``; independent of MuJoCo and of the
project's runner.
"""
from __future__ import annotations

import numpy as np
import pytest
import scipy.io

control = pytest.importorskip("control")

from suspension_sim import imported
from suspension_sim.artifact import load_artifact
from suspension_sim.controllers import OutputFeedback
from suspension_sim.errors import SuspensionSimError
from suspension_sim.lti import zoh
from suspension_sim.model import PhysicsOptions, compile_model
from suspension_sim.plants import build_plant
from suspension_sim.resources import folder
from suspension_sim.runner import LoopSettings, run_batch

TAU = 0.01          # s: first-order actuator lag of the design plant and of the physics
DT = 1e-3           # s: control step


def _lagged_quarter():
    """The thesis quarter car with its passive spring and damper, the actuator behind a first-order lag.

    States ``[x; f]``, inputs ``[w; u]``; ``f`` the strut force.
    """
    plant = build_plant("thesis-quarter", passive=True)
    n = plant.n_states
    A = np.block([[plant.A, plant.B2], [np.zeros((1, n)), -np.eye(1) / TAU]])
    B = np.block([[plant.B1, np.zeros((n, 1))], [np.zeros((1, 1)), np.eye(1) / TAU]])
    return plant, A, B


def _rows(plant, names):
    sig = plant.signals()
    return np.array([np.concatenate([sig[s].C, sig[s].Du]) for s in names])


@pytest.fixture(scope="module")
def hinf_design():
    pytest.importorskip("slycot")
    return _hinf_design()


def _hinf_design():
    """python-control's ``hinfsyn`` on the lagged quarter car, weights on travel, body acceleration, force."""
    plant, A, B = _lagged_quarter()
    C = _rows(plant, ["travel", "body_acc", "body_vel"])
    G = control.ss(A, B, C, np.zeros((3, 2)), inputs=["w", "u"], outputs=["travel", "body_acc", "body_vel"])
    wa = 2 * np.pi * 8       # comfort band: body acceleration weighted below 8 Hz
    Wa = control.ss(control.tf([wa], [1, wa]), inputs="body_acc", outputs="za")
    Wt = control.ss([], [], [], [[40.0]], inputs="travel", outputs="zt")
    Wu = control.ss([], [], [], [[1e-3]], inputs="u", outputs="zu")
    noise = control.ss([], [], [], 1e-3 * np.eye(2), inputs=["e1", "e2"], outputs=["n1", "n2"])
    y1 = control.summing_junction(["travel", "n1"], "y1")
    y2 = control.summing_junction(["body_vel", "n2"], "y2")
    P = control.interconnect([G, Wa, Wt, Wu, noise, y1, y2], inplist=["w", "e1", "e2", "u"],
                             outlist=["za", "zt", "zu", "y1", "y2"])
    K, _, gamma, _ = control.hinfsyn(P, 2, 1)
    assert np.isfinite(gamma) and K.nstates > 0
    return plant, A, B, K


def _mujoco_step(ctrl, plant, dt=DT, duration=1.5, height=0.005, physics_step=2e-4):
    m = compile_model("thesis-quarter", options=PhysicsOptions(passive=True, actuator_lag=TAU,
                                                                timestep=physics_step))
    t = np.arange(int(round(duration / dt)) + 1) * dt
    heights = np.where(t >= 0.1 - 1e-12, height, 0.0)[:, None]
    tr = run_batch([m], heights, imported.ImportedLaw(ctrl, plant), LoopSettings(duration=duration, control_step=dt))
    assert tr.status[0].ok
    return t, heights, tr


def test_hinfsyn_controller_equals_python_controls_sampled_data_loop(hinf_design):
    plant, A, B, K = hinf_design
    ctrl = imported.from_control(K, inputs=["travel", "body_vel"], outputs=["u"], unit="N", sign=1)
    t, heights, tr = _mujoco_step(ctrl, plant)
    names = ["travel", "body_vel"]
    Gd = control.c2d(control.ss(A, B, _rows(plant, names), np.zeros((2, 2)), inputs=["w", "u"], outputs=names),
                     DT, "zoh")
    Kd = control.c2d(control.ss(K.A, K.B, K.C, K.D, inputs=names, outputs=["u"]), DT, "zoh")
    loop = control.interconnect([Gd, Kd], inplist=["w"], outlist=[*names, "u"])
    ref = control.forced_response(loop, T=t, U=heights[:, 0]).outputs
    sig = plant.signals()
    ours = {"travel": tr.x[0] @ sig["travel"].C, "body_vel": tr.x[0] @ sig["body_vel"].C}
    for i, name in enumerate(names):
        scale = np.abs(ref[i]).max()
        assert scale > 0
        assert np.abs(ours[name] - ref[i]).max() <= 1e-6 * scale, name
    np.testing.assert_allclose(tr.command[0, :, 0], ref[2][:-1], rtol=0, atol=1e-6 * np.abs(ref[2]).max())
    # the pre-run check computes the same loop's spectral radius
    radius = imported.closed_loop_radius(ctrl, plant, DT, lag=TAU)
    assert radius == pytest.approx(np.abs(np.linalg.eigvals(loop.A)).max(), abs=1e-9)
    assert radius < 1


def test_hinfsyn_controller_holds_the_continuous_loop_to_first_order_sampling_error(hinf_design):
    """Against the continuous-time closed loop, the sampled loop's error is first order in the control step.

    The central H-infinity controller has poles near 6000 rad/s, so the
    error is asymptotic only for ``dt * 6000 << 1``: there it halves with
    ``dt`` (measured ratio 1.98).  At the shipped 1 ms it is about 3% of the
    peak travel (measured 2.7%).
    """
    plant, A, B, K = hinf_design
    ctrl = imported.from_control(K, inputs=["travel", "body_vel"], outputs=["u"], unit="N", sign=1)
    names = ["travel", "body_vel"]
    G = control.ss(A, B, _rows(plant, names), np.zeros((2, 2)), inputs=["w", "u"], outputs=names)
    Kc = control.ss(K.A, K.B, K.C, K.D, inputs=names, outputs=["u"])
    cl = control.interconnect([G, Kc], inplist=["w"], outlist=names)
    errors = {}
    for dt in (1e-3, 2e-5, 1e-5):
        t, heights, tr = _mujoco_step(ctrl, plant, dt=dt, duration=0.6, physics_step=min(dt, 1e-4))
        k0 = int(round(0.1 / dt))     # the road steps at 0.1 s: the exact continuous step response after it
        ref = np.concatenate([np.zeros(k0), 0.005 * control.step_response(cl, T=t[:len(t) - k0]).outputs[0, 0]])
        travel = tr.x[0] @ plant.signals()["travel"].C
        errors[dt] = np.abs(travel - ref).max() / np.abs(ref).max()
    assert errors[2e-5] / errors[1e-5] == pytest.approx(2.0, abs=0.05)
    assert errors[1e-3] < 0.05


def test_acceleration_feedback_samples_the_held_command():
    """``body_acc`` measured through the held command: the loop equals python-control's
    discrete loop with the plant's feedthrough delayed one sample."""
    plant = build_plant("thesis-quarter", passive=True)
    sig = plant.signals()
    # a static "skyhook on acceleration" gain plus travel feedback, in kN and pulling (sign -1)
    D = np.array([[0.05, -20.0]])       # kN per (m/s^2), kN per m
    ctrl = imported.LTIController(np.zeros((0, 0)), np.zeros((0, 2)), np.zeros((1, 0)), D, None,
                                  ("body_acc", "travel"), ("u",), unit="kN", sign=-1)
    m = compile_model("thesis-quarter", options=PhysicsOptions(passive=True, timestep=2e-4))
    duration = 0.8
    t = np.arange(int(round(duration / DT)) + 1) * DT
    heights = np.where(t >= 0.05, 0.004, 0.0)[:, None]
    tr = run_batch([m], heights, imported.ImportedLaw(ctrl, plant), LoopSettings(duration=duration, control_step=DT))
    # reference: x+ = Ad x + Bw w + Bu u; y = C x + Du u_prev; u = -1000 D y
    Ad, Bd = zoh(plant.A, np.hstack([plant.B1, plant.B2]), DT)
    C = np.array([sig["body_acc"].C, sig["travel"].C])
    Du = np.array([sig["body_acc"].Du, sig["travel"].Du])
    x, u_prev, us = np.zeros(4), np.zeros(1), []
    for k in range(len(t) - 1):
        u = -1000.0 * D @ (C @ x + Du @ u_prev)
        us.append(u[0])
        x = Ad @ x + Bd @ np.concatenate([heights[k], u])
        u_prev = u
    np.testing.assert_allclose(tr.command[0, :, 0], us, rtol=0, atol=1e-7 * np.abs(us).max())


def test_static_gain_from_mat_runs_bit_for_bit_like_the_artifact(tmp_path):
    art = load_artifact(folder("controllers") / "paper_bench_sof.json")
    scipy.io.savemat(tmp_path / "sof.mat", {"D": art.gain, "inputs": np.array(art.measured, dtype=object),
                                            "outputs": np.array(["F_c"], dtype=object), "unit": "N", "sign": 1.0})
    ctrl = imported.load(tmp_path / "sof.mat")
    assert ctrl.source["kind"] == "mat" and len(ctrl.source["sha256"]) == 64
    plant = build_plant("quanser-bench")
    m = compile_model("quanser-bench", options=PhysicsOptions(timestep=2e-4))
    t = np.arange(1001) * DT
    heights = np.where(t >= 0.1, 0.01, 0.0)[:, None]
    settings = LoopSettings(duration=1.0, control_step=DT)
    ours = run_batch([m], heights, imported.ImportedLaw(ctrl, plant), settings)
    ref = run_batch([m], heights, OutputFeedback(art.gain, tuple(plant.states.index(s) for s in art.measured)),
                    settings)
    assert ours.engine == ref.engine
    for name in ("x", "qpos", "qvel", "command", "strut_force", "tyre_force"):
        assert np.array_equal(getattr(ours, name), getattr(ref, name)), name


@pytest.mark.parametrize("suffix", [".npz", ".mat", ".json"])
def test_round_trip_through_each_file_type(tmp_path, suffix, hinf_design):
    plant, _, _, K = hinf_design
    ctrl = imported.from_control(K, inputs=["travel", "body_vel"], outputs=["u"], unit="kN", sign=-1, name="k")
    fields = {"A": ctrl.A, "B": ctrl.B, "C": ctrl.C, "D": ctrl.D, "inputs": list(ctrl.inputs),
              "outputs": list(ctrl.outputs), "unit": ctrl.unit, "sign": ctrl.sign}
    path = tmp_path / f"k{suffix}"
    if suffix == ".npz":
        np.savez(path, **{k: np.asarray(v) for k, v in fields.items()})
    elif suffix == ".mat":
        scipy.io.savemat(path, {k: (np.array(v, dtype=object) if isinstance(v, list) else v)
                                for k, v in fields.items()})
    else:
        imported.save(ctrl, path)
    back = imported.load(path)
    for key in "ABCD":
        np.testing.assert_array_equal(getattr(back, key), getattr(ctrl, key))
    assert (back.inputs, back.outputs, back.unit, back.sign, back.dt) == (ctrl.inputs, ctrl.outputs, "kN", -1, None)
    if suffix != ".json":    # the JSON artifact records the original file and its hash
        saved = imported.load(imported.save(back, tmp_path / "k_artifact.json"))
        assert saved.source["kind"] == suffix[1:] and saved.source["sha256"] == back.source["sha256"]


def test_transfer_function_and_discrete_sample_time():
    tf = control.tf([-500.0, -1000.0], [1.0, 50.0], inputs="travel", outputs="u")
    c = imported.from_control(tf, unit="N", sign=1)
    assert c.inputs == ("travel",) and c.outputs == ("u",) and c.dt is None and c.n_states == 1
    d = imported.from_control(control.c2d(tf, 2e-3), unit="N", sign=1)
    assert d.dt == pytest.approx(2e-3)
    plant = build_plant("thesis-quarter")
    with pytest.raises(SuspensionSimError, match="sample time 0.002 s differs from the control step 0.001"):
        imported.ImportedLaw(d, plant).law(4, 1e-3)
    assert imported.ImportedLaw(d, plant).law(4, 2e-3).A.shape == (1, 1)


def _static(inputs=("travel",), D=((1.0,),), **kw):
    args = dict(unit="N", sign=1)
    args.update(kw)
    return imported.LTIController(np.zeros((0, 0)), np.zeros((0, len(inputs))), np.zeros((1, 0)),
                                  np.array(D, float), None, tuple(inputs), ("u",), **args)


@pytest.mark.parametrize("make, message", [
    (lambda: _static(D=((1.0, 2.0),)), r"D: has shape \(1, 2\), expected \(1, 1\)"),
    (lambda: _static(D=((np.nan,),)), "D: has a non-finite entry"),
    (lambda: _static(unit="lbf"), "unit: must be one of 'N', 'kN'"),
    (lambda: _static(sign=2), "sign: must be 1"),
])
def test_bad_controllers_are_one_line_errors(make, message):
    with pytest.raises(SuspensionSimError, match=message) as exc:
        make()
    assert "\n" not in str(exc.value)


def test_unknown_signal_and_wrong_outputs_are_errors():
    plant = build_plant("thesis-quarter")
    with pytest.raises(SuspensionSimError, match="unknown signal 'travel_de' for thesis-quarter"):
        imported.ImportedLaw(_static(inputs=("travel_de",)), plant).law(4, DT)
    wrong = imported.LTIController(np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), np.ones((1, 1)), None,
                                   ("travel",), ("de",), unit="N", sign=1)
    with pytest.raises(SuspensionSimError, match=r"outputs \['de'\] must be thesis-quarter's actuators"):
        imported.ImportedLaw(wrong, plant).law(4, DT)


def test_files_missing_unit_or_sign_or_malformed_are_errors(tmp_path):
    np.savez(tmp_path / "nounit.npz", D=np.ones((1, 1)), inputs=np.array(["travel"]), outputs=np.array(["u"]),
             sign=1)
    with pytest.raises(SuspensionSimError, match="unit: missing"):
        imported.load(tmp_path / "nounit.npz")
    np.savez(tmp_path / "nosign.npz", D=np.ones((1, 1)), inputs=np.array(["travel"]), outputs=np.array(["u"]),
             unit="N")
    with pytest.raises(SuspensionSimError, match="sign: missing"):
        imported.load(tmp_path / "nosign.npz")
    (tmp_path / "junk.mat").write_bytes(b"\x00garbage" * 10)
    with pytest.raises(SuspensionSimError, match="not a readable MATLAB .mat file"):
        imported.load(tmp_path / "junk.mat")
    (tmp_path / "k.json").write_text('{"format": "suspension_sim.lti_controller", "format_version": 1, '
                                     '"D": "abc", "inputs": ["travel"], "outputs": ["u"], "unit": "N", "sign": 1}')
    with pytest.raises(SuspensionSimError, match="D: must be a numeric matrix"):
        imported.load(tmp_path / "k.json")


def _cli(argv, capsys):
    from suspension_sim.cli import main
    code = main(argv)
    return code, capsys.readouterr()


@pytest.mark.parametrize("fields, message", [
    (dict(D=np.ones((1, 3))), r"D: has shape \(1, 3\), expected \(1, 2\)"),
    (dict(D=np.array([[np.nan, 1.0]])), "D: has a non-finite entry"),
    (dict(inputs=np.array(["travel", "yaw_rate"])), "unknown signal 'yaw_rate' for quanser-bench"),
    (dict(unit="lbf"), "unit: must be one of 'N', 'kN'"),
])
def test_import_command_rejects_bad_controllers_in_one_line(tmp_path, capsys, fields, message):
    body = dict(D=np.array([[-2000.0, -80.0]]), inputs=np.array(["travel", "body_vel"]), outputs=np.array(["F_c"]),
                unit="N", sign=1)
    body.update(fields)
    np.savez(tmp_path / "k.npz", **body)
    code, out = _cli(["import", str(tmp_path / "k.npz"), "--model", "quanser-bench", "-o", str(tmp_path / "k.json")],
                     capsys)
    assert code == 2 and not (tmp_path / "k.json").exists()
    lines = out.err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and __import__("re").search(message, lines[0])


def test_import_command_writes_a_checked_artifact_and_flags_an_unstable_loop(tmp_path, capsys):
    np.savez(tmp_path / "k.npz", D=np.array([[-2000.0, -80.0]]), inputs=np.array(["travel", "body_vel"]),
             outputs=np.array(["F_c"]), unit="N", sign=1)
    code, out = _cli(["import", str(tmp_path / "k.npz"), "--model", "quanser-bench", "-o", str(tmp_path / "k.json")],
                     capsys)
    assert code == 0 and "(stable)" in out.out
    art = imported.load(tmp_path / "k.json")
    assert art.source["kind"] == "npz" and art.source["file"].endswith("k.npz")
    np.savez(tmp_path / "bad.npz", D=np.array([[2e5, 0.0]]), inputs=np.array(["travel", "body_vel"]),
             outputs=np.array(["F_c"]), unit="N", sign=1)          # positive travel feedback: unstable
    code, out = _cli(["import", str(tmp_path / "bad.npz"), "--model", "quanser-bench", "-o", str(tmp_path / "b.json")],
                     capsys)
    assert code == 0 and "UNSTABLE" in out.out and out.err.startswith("warning: the closed loop is unstable")
    code, out = _cli(["import", str(tmp_path / "bad.npz"), "--model", "quanser-bench", "--strict",
                      "-o", str(tmp_path / "b2.json")], capsys)
    assert code == 2 and not (tmp_path / "b2.json").exists()
