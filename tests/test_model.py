"""MuJoCo models against the linear plants, and their nonlinear switches (real MuJoCo)."""
from __future__ import annotations

import mujoco
import numpy as np
import pytest

from suspension_sim import model as mj
from suspension_sim.plants import build_plant, nominal_values

NAMES = ["thesis-quarter", "thesis-half", "thesis-full", "quanser-bench"]
VARIANTS = [(n, p) for n in NAMES for p in ((True,) if n == "quanser-bench" else (False, True))]
TOL = 1e-6


def rel(a: np.ndarray, b: np.ndarray) -> float:
    """max|a - b| / max|b|."""
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


def compare(name: str, passive: bool = False, overrides=None, **opts) -> dict[str, float]:
    """Relative errors of MuJoCo's linearizations against the analytic plant."""
    cm = mj.compile_model(name, nominal_values(name, overrides), mj.PhysicsOptions(passive=passive, **opts))
    plant = build_plant(name, overrides, passive)
    h = cm.model.opt.timestep
    errors = {}
    for label, got in (("continuous", mj.linearize(cm)), ):
        for key, a, b in zip(("A", "B1", "B2"), got, (plant.A, plant.B1, plant.B2)):
            errors[f"{label} {key}"] = rel(a, b)
    want = mj.discretize(plant, h)
    zoh = mj.discretize(type(plant)(**{**plant.__dict__, "A": got[0], "B1": got[1], "B2": got[2]}), h)
    for label, mats in (("transitionFD+ZOH", zoh), ("RK4 step", mj.step_jacobians(cm))):
        for key, a, b in zip(("Ad", "B1d", "B2d"), mats, want):
            errors[f"{label} {key}"] = rel(a, b)
    return errors


def assert_small(errors: dict[str, float], tol: float = TOL) -> None:
    bad = {k: v for k, v in errors.items() if not v <= tol}
    assert not bad, bad


@pytest.mark.parametrize("name,passive", VARIANTS)
def test_linearization_matches_plant(name, passive):
    assert_small(compare(name, passive))


@pytest.mark.parametrize("M_s", [1.455, 1.455 + 0.4975, 2.45])
@pytest.mark.parametrize("efficiency", [1.0, 0.5])
def test_quanser_linearization_over_mass_and_efficiency(M_s, efficiency):
    assert_small(compare("quanser-bench", True, {"M_s": M_s, "actuator_efficiency": efficiency}))


@pytest.mark.parametrize("name,overrides", [
    ("thesis-quarter", {"M_c": 288.90 * 1.2, "K_p": 2.0e5}),
    ("thesis-half", {"M_c": 640.0 * 1.2, "K_p": 1.3e5, "l_d": 1.3, "I_xx": 2600.0, "efficiency_t": 0.0}),
    ("thesis-full", {"M_c": 1460.0 * 1.2, "K_p": 1.6e5, "K_bd": 8000.0, "K_bt": 5000.0, "b_c": 0.8}),
])
def test_override_changes_model_and_still_matches(name, overrides):
    values = nominal_values(name, overrides)
    cm = mj.compile_model(name, values)
    m = cm.model
    body = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "body")
    assert m.body_mass[body] == pytest.approx(values["M_c"], rel=1e-12)
    for idx in cm.road_ctrl:
        assert m.actuator_gainprm[idx[0], 0] == pytest.approx(values["K_p"], rel=1e-12)
    for passive in (False, True):
        assert_small(compare(name, passive, overrides))


def test_state_map_wheel_rows_are_site_jacobians():
    for name in NAMES:
        cm = mj.compile_model(name)
        m, d = cm.model, mujoco.MjData(cm.model)
        mj.reset_to_equilibrium(cm, d)
        jac = np.zeros((3, m.nv))
        for i, idx in enumerate(cm.road_ctrl):
            site = m.actuator_trnid[idx[0], 0]
            mujoco.mj_jacSite(m, d, jac, None, site)
            # thesis: x_i = wheel height (qpos columns); bench: x4 = z_us' (qvel columns)
            got = cm.T[3, m.nv:2 * m.nv] if name == "quanser-bench" else cm.T[i, :m.nv]
            np.testing.assert_allclose(got, jac[2], atol=1e-12)


@pytest.mark.parametrize("name,passive", VARIANTS)
def test_static_equilibrium(name, passive):
    cm = mj.compile_model(name, options=mj.PhysicsOptions(passive=passive))
    d = mujoco.MjData(cm.model)
    mj.reset_to_equilibrium(cm, d)
    assert np.max(np.abs(d.qacc)) < 1e-9
    assert (np.asarray(cm.feedforward) == 0).all() == (passive or name == "quanser-bench")
    mj.set_controls(cm, d, np.zeros(len(cm.disturbances)), np.zeros(len(cm.actuators)))
    mujoco.mj_step(cm.model, d, nstep=1000)
    assert np.max(np.abs(mj.plant_state(cm, d))) < 1e-9


def test_feedforward_carries_the_weight():
    values = nominal_values("thesis-half", {"actuator_efficiency": 0.5})
    cm = mj.compile_model("thesis-half", values)
    L = values["l_d"] + values["l_t"]
    want = np.array([values["l_t"], values["l_d"]]) * values["M_c"] * 9.81 / L / 0.5
    np.testing.assert_allclose(cm.feedforward, want, rtol=1e-12)


def lifted(name: str, unilateral: bool) -> tuple[mj.CompiledModel, mujoco.MjData]:
    """A model at equilibrium with every road 1 m below."""
    cm = mj.compile_model(name, options=mj.PhysicsOptions(unilateral_tyre=unilateral))
    d = mujoco.MjData(cm.model)
    mj.reset_to_equilibrium(cm, d)
    if cm.model.na:       # bench: the road height is the tyre's activation
        d.act[:] = -1.0
    else:
        mj.set_controls(cm, d, -np.ones(len(cm.disturbances)), np.zeros(len(cm.actuators)))
    mujoco.mj_forward(cm.model, d)
    return cm, d


@pytest.mark.parametrize("name", NAMES)
def test_unilateral_tyre_gives_zero_force_when_lifted(name):
    cm, d = lifted(name, True)
    tyres = [i for idx in cm.road_ctrl for i in idx]     # bench: tyre and road damper
    assert (d.actuator_force[tyres] == 0.0).all()
    mujoco.mj_step(cm.model, d, nstep=200)          # the car falls freely
    assert (d.actuator_force[tyres] == 0.0).all()
    cm, d = lifted(name, False)                      # bilateral: the tyre pulls
    assert (d.actuator_force[[idx[0] for idx in cm.road_ctrl]] < -1000.0).all()


def limit_rows(cm: mj.CompiledModel, travel: float) -> int:
    d = mujoco.MjData(cm.model)
    mj.reset_to_equilibrium(cm, d)
    for i, c in enumerate(mj.LAYOUTS[cm.name].corners):
        j = mujoco.mj_name2id(cm.model, mujoco.mjtObj.mjOBJ_JOINT, f"travel_{c}" if c else "travel")
        d.qpos[cm.model.jnt_qposadr[j]] = travel
    mujoco.mj_forward(cm.model, d)
    return int(np.sum(d.efc_type[:d.nefc] == mujoco.mjtConstraint.mjCNSTR_LIMIT_JOINT))


@pytest.mark.parametrize("name", NAMES)
def test_travel_limit_engages_only_beyond_range(name):
    cm = mj.compile_model(name)
    limit = mj.LAYOUTS[name].travel_limit
    n = len(mj.LAYOUTS[name].corners)
    assert limit_rows(cm, 0.95 * limit) == 0
    assert limit_rows(cm, -0.95 * limit) == 0
    assert limit_rows(cm, 1.05 * limit) == n
    assert limit_rows(cm, -1.05 * limit) == n
    off = mj.compile_model(name, options=mj.PhysicsOptions(travel_limits=False))
    assert limit_rows(off, 1.5 * limit) == 0
    custom = mj.compile_model(name, options=mj.PhysicsOptions(travel_limit=0.5 * limit))
    assert limit_rows(custom, 0.6 * limit) == n


def test_actuator_force_limit():
    cm = mj.compile_model("thesis-quarter", options=mj.PhysicsOptions(actuator_force_limit=1000.0))
    d = mujoco.MjData(cm.model)
    mj.reset_to_equilibrium(cm, d)
    assert d.actuator_force[cm.actuator_ctrl[0]] == 1000.0   # cannot even carry the weight


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("feedforward", [True, False])
def test_scene_steps_5s_without_warnings(name, feedforward):
    cm = mj.compile_model(name, scene=True)
    m, d = cm.model, mujoco.MjData(cm.model)
    mj.reset_to_equilibrium(cm, d)
    d.qvel[:] = 0.3                          # kick every coordinate
    if not feedforward:
        d.ctrl[list(cm.actuator_ctrl)] = 0.0  # active cars sink onto the bump stops
    for _ in range(50):
        mujoco.mj_step(m, d, nstep=100)
        mj.sync_road_visual(cm, d)
    assert d.time == pytest.approx(5.0)
    assert all(w.number == 0 for w in d.warning), [w.number for w in d.warning]
    assert np.isfinite(d.qpos).all() and np.isfinite(d.qvel).all()


def test_bare_models_compile_and_unknown_names_fail():
    for name in NAMES:
        cm = mj.compile_model(name, scene=False)
        assert cm.model.nmocap == 0
    with pytest.raises(Exception, match="unknown model"):
        mj.compile_model("nope")
    with pytest.raises(Exception, match="unknown integrator"):
        mj.compile_model("thesis-quarter", options=mj.PhysicsOptions(integrator="leapfrog"))


@pytest.mark.parametrize("name", NAMES)
def test_small_road_step_trajectory_matches_linear_plant(name):
    """Time domain, nonlinear MuJoCo (RK4, true rotations) vs the ZOH plant, 0.5 s."""
    cm = mj.compile_model(name)
    plant = build_plant(name)
    Ad, B1d, _ = mj.discretize(plant, cm.model.opt.timestep)
    w = 1e-3 * np.arange(1, len(cm.disturbances) + 1)    # mm steps (m/s on the bench)
    d = mujoco.MjData(cm.model)
    mj.reset_to_equilibrium(cm, d)
    mj.set_controls(cm, d, w, np.zeros(len(cm.actuators)))
    x = np.zeros(plant.n_states)
    peak, err = 0.0, 0.0
    for _ in range(500):
        mujoco.mj_step(cm.model, d)
        x = Ad @ x + B1d @ w
        peak, err = max(peak, np.abs(x).max()), max(err, np.abs(mj.plant_state(cm, d) - x).max())
    assert err <= 1e-4 * peak
