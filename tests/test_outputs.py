"""The plant's named signals (plants/outputs.py) are what MuJoCo measures.

Independent of the linear maps that built the loop: travel is read from
MuJoCo's travel joints, body velocity from its dof velocities at each
corner, wheel velocity as the body's plus the travel joint's rate.
"""
from __future__ import annotations

import numpy as np
import pytest

from suspension_sim.controllers import Passive
from suspension_sim.model import PhysicsOptions, compile_model, probes
from suspension_sim.plants import build_plant
from suspension_sim.runner import LoopSettings, run_batch

MODELS = ("thesis-quarter", "thesis-half", "thesis-full", "quanser-bench")


@pytest.mark.parametrize("name", MODELS)
def test_kinematic_signals_equal_mujocos_joints(name):
    passive = name != "quanser-bench"       # springs hold the body; the bench always has its own
    m = compile_model(name, options=PhysicsOptions(passive=passive, timestep=2e-4))
    plant = build_plant(name, passive=passive)
    p = probes(m)
    ns = m.model.nq + m.model.nv + m.model.na
    s0 = np.zeros(ns)
    s0[m.model.nq:m.model.nq + m.model.nv] = 1e-3 * np.random.default_rng(0).standard_normal(m.model.nv)
    tr = run_batch([m], np.zeros((301, len(m.disturbances))), Passive(len(m.actuators)),
                   LoopSettings(duration=0.3, control_step=1e-3), initial_state=s0)
    sig = plant.signals()
    x = tr.x[0]
    scale = np.abs(tr.qvel[0]).max()
    for i, corner in enumerate(p.names):
        sfx = f"_{corner}" if corner else ""
        travel_joint = tr.qpos[0][:, p.travel_qpos[i]] - m.qpos_eq[p.travel_qpos[i]]   # wheel relative to body
        np.testing.assert_allclose(x @ sig["travel" + sfx].C, -travel_joint, atol=1e-6 * scale, rtol=0)
        body_vel = tr.qvel[0] @ p.body_velocity[i]
        np.testing.assert_allclose(x @ sig["body_vel" + sfx].C, body_vel, atol=1e-6 * scale, rtol=0)
        dof = m.model.jnt_dofadr[list(m.model.jnt_qposadr).index(p.travel_qpos[i])]
        np.testing.assert_allclose(x @ sig["wheel_vel" + sfx].C, body_vel + tr.qvel[0][:, dof],
                                   atol=1e-6 * scale, rtol=0)


def test_signal_names_are_those_to_statespace_exports():
    plant = build_plant("thesis-full")
    names = [n for n in plant.signals() if n not in plant.states]
    ss = plant.to_statespace(names)
    assert list(ss.output_labels) == names and len(names) == 4 * 6
    assert {"travel_de", "body_acc_td", "tyre_deflection_dd", "road_te"} <= set(names)


def test_body_acceleration_is_the_plants_derivative():
    plant = build_plant("thesis-quarter", passive=True)
    acc = plant.signals()["body_acc"]
    x, w, u = np.array([0.01, -0.02, 0.3, -0.1]), np.array([0.005]), np.array([120.0])
    xdot = plant.A @ x + plant.B1 @ w + plant.B2 @ u
    assert acc.C @ x + acc.Dw @ w + acc.Du @ u == pytest.approx(xdot[plant.states.index("dy_c")], rel=1e-12)


# ---------------------------------------------------------------- measured in the loop (#13)

def _recording(inputs, gain):
    """A Python controller ``u = gain . y`` that keeps every ``y`` it is given (one list per simulation)."""
    from suspension_sim.imported import CallableController

    seen = []

    def factory():
        mine = []
        seen.append(mine)

        def law(t, y):
            mine.append(np.array(y))
            return np.array([np.dot(gain, y)])
        return law
    return CallableController(factory, tuple(inputs), ("u",), "N", 1), seen


def _quarter(road: dict, duration: float, **tables) -> dict:
    data = {"model": {"name": "thesis-quarter", "variant": "passive"}, "road": road,
            "controller": {"kind": "passive"}, "timing": {"control_step": 1e-3, "duration": duration}}
    data.update(tables)
    return data


ISO = {"kind": "iso8608", "class": "C", "speed": 10.0, "duration": 0.6, "seed": 3}


def test_a_python_controller_sees_the_road_ahead_shifted_by_distance_over_speed():
    """``road_ahead_0.5`` at 10 m/s is the road 50 ms (50 samples) later, exactly as the road gives it."""
    from suspension_sim import api
    from suspension_sim.scenario import parse_scenario

    s = parse_scenario(_quarter(ISO, 0.5))
    ctrl, seen = _recording(["road", "road_ahead_0.5"], [0.0, 0.0])
    res = api.run(s, controller=ctrl)
    y = np.array(seen[0])
    t = np.arange(len(y)) * 1e-3
    assert np.array_equal(y[:, 1], res.run.road.heights(t + 0.5 / 10.0)[:, 0])
    assert np.array_equal(y[:, 0], res.run.heights[:len(y), 0])            # the road under the wheel
    np.testing.assert_allclose(y[:-50, 1], y[50:, 0], rtol=0, atol=1e-12 * np.abs(y).max())
    assert np.abs(y[:, 1]).max() > 1e-3                                     # a real road, not zeros


def test_an_lti_controller_commands_from_the_road_ahead():
    """A static LTI gain on ``road_ahead_1`` (and nothing else): its command is the gain times the road
    1 m ahead (100 ms at 10 m/s), through the folded compiled law."""
    from suspension_sim import api
    from suspension_sim.imported import LTIController
    from suspension_sim.scenario import parse_scenario

    k = 2000.0   # N/m
    ctrl = LTIController(np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), np.array([[k]]), None,
                         ("road_ahead_1",), ("u",), "N", 1)
    res = api.run(parse_scenario(_quarter(ISO, 0.5)), controller=ctrl)
    tr = res.trajectories
    ahead = res.run.road.heights(tr.t[:-1] + 1.0 / 10.0)[:, 0]
    np.testing.assert_allclose(tr.command[0, :, 0], k * ahead, rtol=1e-15, atol=0)
    np.testing.assert_allclose(tr.command[0, :-100, 0], k * tr.road[100:, 0], rtol=0,
                               atol=1e-12 * k * np.abs(tr.road).max())


def test_the_road_ahead_names_a_corner_and_needs_a_road_with_a_speed():
    from suspension_sim import api
    from suspension_sim.errors import SuspensionSimError
    from suspension_sim.scenario import parse_scenario

    half = build_plant("thesis-half")
    assert half.preview("road_ahead_2.5_t") == (1, 2.5) and half.preview("road_ahead_2.5") is None
    assert build_plant("quanser-bench").preview("road_ahead_0.1") == (0, 0.1)
    with pytest.raises(SuspensionSimError, match="road ahead, not an output"):
        build_plant("thesis-quarter").to_statespace(["travel", "road_ahead_1"])
    ctrl, _ = _recording(["road_ahead_1"], [0.0])
    with pytest.raises(SuspensionSimError, match="has no speed") as info:
        api.run(parse_scenario(_quarter({"kind": "step", "amplitude": 0.01}, 0.1)), controller=ctrl)
    assert info.value.key == "controller.inputs"


def _acceleration_run(data, gain=(-20.0, -3000.0)):
    """Each simulation's measured ``body_acc`` and the linear map of its own plant and of the nominal one,
    ``C x[k] + Du u[k-1]`` (the command held at the sample), and the trajectories."""
    from suspension_sim import api
    from suspension_sim.scenario import parse_scenario

    s = parse_scenario(data)
    ctrl, seen = _recording(["body_acc", "travel"], list(gain))
    res = api.run(s, controller=ctrl)
    tr = res.trajectories
    nominal = build_plant("thesis-quarter", res.run.models[0].values, passive=True).signals()["body_acc"]
    out = []
    for i, m in enumerate(res.run.models):
        own = build_plant("thesis-quarter", m.values, passive=True).signals()["body_acc"]
        u_held = np.vstack([np.zeros((1, 1)), tr.command[i, :, :]])[:len(seen[i])]
        x = tr.x[i, :len(seen[i])]
        out.append((np.array(seen[i])[:, 0], x @ own.C + u_held @ own.Du, x @ nominal.C + u_held @ nominal.Du))
    return out, tr


def test_body_acc_is_mujocos_acceleration_which_is_the_linear_map_in_the_linear_regime():
    """At nominal and at a vertex (M_c, M_s +-20%), 2 cm step: the measured acceleration equals the
    point's own linear map to 1e-9 of its peak; at the vertex the nominal map (what the loop measured
    before it read MuJoCo) is off by several percent."""
    data = _quarter({"kind": "step", "amplitude": 0.02, "time": 0.01}, 0.4)
    data["model"]["uncertainty"] = {"M_c": 0.2, "M_s": 0.2}
    runs, tr = _acceleration_run(data)
    assert all(st.ok for st in tr.status)
    for i, (measured, own, nominal) in enumerate(runs):
        peak = np.abs(measured).max()
        assert peak > 0.5
        np.testing.assert_allclose(measured, own, rtol=0, atol=1e-9 * peak)
        if i == 0:
            np.testing.assert_allclose(measured, nominal, rtol=0, atol=1e-9 * peak)
        else:
            assert np.abs(measured - nominal).max() > 0.02 * peak


def test_body_acc_differs_from_the_linear_map_where_a_bump_stop_acts():
    data = _quarter({"kind": "step", "amplitude": 0.02, "time": 0.01}, 0.4,
                    physics={"travel_limits": True, "travel_limit": 0.004})
    (measured, own, _), = _acceleration_run(data)[0]
    peak = np.abs(measured).max()
    first = np.flatnonzero(np.abs(measured - own) > 1e-9 * peak)
    assert first.size and first[0] > 10                    # equal until the stop is reached ...
    assert np.abs(measured - own).max() > 0.1 * peak       # ... then the stop's force is in it
