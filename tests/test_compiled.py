"""The compiled loop's access to MuJoCo's C library (real MuJoCo, through the private names it needs)."""
from __future__ import annotations

import ctypes

import mujoco
import numpy as np
import pytest

from suspension_sim import compiled
from suspension_sim import model as mj

pytestmark = pytest.mark.skipif(compiled.unavailable().startswith("the C extension is not built"),
                                reason="the C extension is not built")


def test_the_loop_can_use_this_mujoco():
    """Fails, naming the private name that went, when a MuJoCo release changes what the loop relies on."""
    assert compiled.unavailable() == ""
    internals = compiled.MujocoInternals.load()
    assert internals.mj_step.value and internals.mj_getState.value


def test_mj_step_through_the_c_pointer_is_the_bindings_mj_step():
    """The function found is the bindings' own mj_step, on the same MjModel/MjData structs."""
    internals = compiled.MujocoInternals.load()
    step = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_void_p)(internals.mj_step.value)
    cm = mj.compile_model("thesis-full")
    via_c, via_bindings = mujoco.MjData(cm.model), mujoco.MjData(cm.model)
    for d in (via_c, via_bindings):
        mj.reset_to_equilibrium(cm, d)
        d.qvel[:] = 0.2
    address = compiled.MujocoInternals.address
    for _ in range(100):
        step(address(cm.model), address(via_c))
        mujoco.mj_step(cm.model, via_bindings)
    assert via_c.time == via_bindings.time == pytest.approx(0.1)
    assert np.r_[via_c.qpos, via_c.qvel].tobytes() == np.r_[via_bindings.qpos, via_bindings.qvel].tobytes()


def test_mj_getState_through_the_c_pointer():
    internals = compiled.MujocoInternals.load()
    get = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_void_p, ctypes.POINTER(ctypes.c_double),
                           ctypes.c_int)(internals.mj_getState.value)
    cm = mj.compile_model("quanser-bench")
    d = mujoco.MjData(cm.model)
    mj.reset_to_equilibrium(cm, d)
    mujoco.mj_step(cm.model, d, nstep=7)
    sig = int(mujoco.mjtState.mjSTATE_PHYSICS)
    want = np.empty(mujoco.mj_stateSize(cm.model, sig))
    mujoco.mj_getState(cm.model, d, want, sig)
    got = np.zeros_like(want)
    address = compiled.MujocoInternals.address
    get(address(cm.model), address(d), got.ctypes.data_as(ctypes.POINTER(ctypes.c_double)), sig)
    assert got.tobytes() == want.tobytes()
