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
