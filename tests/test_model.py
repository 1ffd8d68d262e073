"""MuJoCo models against the linear plants, and their nonlinear switches (real MuJoCo)."""
from __future__ import annotations

import mujoco
import numpy as np
import pytest

from suspension_sim import model as mj
from suspension_sim.errors import SuspensionSimError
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
    with pytest.raises(SuspensionSimError, match="unknown model") as info:
        mj.compile_model("nope")
    assert info.value.key == "plant.model"
    with pytest.raises(SuspensionSimError, match="unknown integrator") as info:
        mj.compile_model("thesis-quarter", options=mj.PhysicsOptions(integrator="leapfrog"))
    assert info.value.key == "physics.integrator"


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


# ---------------------------------------------------------------- the raw MJCF files

SCENES = sorted(mj.MJCF_ROOT.glob("**/scene*.xml"))
DIRECTORY_MODEL = {lay.directory: name for name, lay in mj.LAYOUTS.items()}


def numeric_fields(m: mujoco.MjModel) -> dict[str, np.ndarray]:
    """Every numeric field of ``m`` and of ``m.opt`` (sizes, arrays, options), by name."""
    fields = {}
    for owner, prefix in ((m, ""), (m.opt, "opt.")):
        for key in dir(owner):
            value = getattr(owner, key) if not key.startswith("_") else None
            if isinstance(value, (np.ndarray, int, float)) and not isinstance(value, bool):
                fields[prefix + key] = np.asarray(value)
    return fields


def bitwise_differences(a: mujoco.MjModel, b: mujoco.MjModel) -> dict[str, str]:
    """The fields where ``a`` and ``b`` differ in any bit (``-0.0`` is not ``0.0``)."""
    fa, fb = numeric_fields(a), numeric_fields(b)
    out = {k: "missing" for k in set(fa) ^ set(fb)}
    for k in set(fa) & set(fb):
        x, y = fa[k], fb[k]
        if x.shape != y.shape or x.dtype != y.dtype:
            out[k] = f"shape/dtype {x.shape} {x.dtype} vs {y.shape} {y.dtype}"
        elif x.tobytes() != y.tobytes():
            i = np.argwhere(x.view(np.uint8).reshape(x.size, -1) != y.view(np.uint8).reshape(y.size, -1))[0, 0]
            out[k] = f"[{np.unravel_index(i, x.shape)}] {x.ravel()[i]!r} (file) vs {y.ravel()[i]!r} (parameters.py)"
    return out


def noisy_run(m: mujoco.MjModel, n_steps: int, seed: int = 0) -> tuple[mujoco.MjData, np.ndarray]:
    """Step ``m`` from its ``equilibrium`` keyframe with piecewise-constant random controls.

    Each control is redrawn every 10 ms, uniformly over its ctrlrange where it
    has one, else over the keyframe's ctrl +- a range by kind: road height
    +-2 cm (tyre), road velocity +-0.1 m/s (bench tyre, road damper), strut
    force from 0 to twice its static force (at least +-20 N).  Returns the data
    and the ``[qpos, qvel, act]`` trajectory.
    """
    d = mujoco.MjData(m)
    key = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_KEY, "equilibrium")
    mujoco.mj_resetDataKeyframe(m, d, key)
    centre = m.key_ctrl[key].copy()
    radius = np.empty(m.nu)
    for i in range(m.nu):
        name = m.actuator(i).name
        if name.startswith("strut"):
            radius[i] = max(abs(centre[i]), 20.0)
        else:
            radius[i] = 0.1 if m.actuator_dyntype[i] == mujoco.mjtDyn.mjDYN_INTEGRATOR or name == "road_damper" else 0.02
    limited = m.actuator_ctrllimited.astype(bool)
    centre[limited] = m.actuator_ctrlrange[limited].mean(axis=1)
    radius[limited] = np.diff(m.actuator_ctrlrange[limited], axis=1).ravel() / 2
    rng = np.random.default_rng(seed)
    hold = max(1, round(0.01 / m.opt.timestep))
    traj = []
    for k in range(n_steps):
        if k % hold == 0:
            d.ctrl[:] = centre + radius * rng.uniform(-1.0, 1.0, m.nu)
            if m.nu and "road_damper" in [m.actuator(i).name for i in range(m.nu)]:   # one road velocity
                d.ctrl[1] = d.ctrl[0]
        mujoco.mj_step(m, d)
        traj.append(np.r_[d.qpos, d.qvel, d.act])
    return d, np.array(traj)


def test_every_model_folder_has_a_scene():
    assert sorted({p.parent.name for p in SCENES}) == sorted(DIRECTORY_MODEL)


@pytest.mark.parametrize("path", SCENES, ids=lambda p: f"{p.parent.name}/{p.name}")
def test_raw_scene_steps_with_noisy_controls_without_warnings(path):
    m = mujoco.MjModel.from_xml_path(str(path))
    d, traj = noisy_run(m, round(3.0 / m.opt.timestep))
    assert [w.number for w in d.warning] == [0] * len(d.warning)
    assert np.isfinite(traj).all()
    assert np.ptp(traj[:, :m.nq], axis=0).max() > 1e-3   # the noise moved the car


TIERS = [(directory, tyre) for directory, name in sorted(DIRECTORY_MODEL.items()) for tyre in mj.TYRES
         if (mj.MJCF_ROOT / directory / ("scene.xml" if tyre == "point" else f"scene_{tyre}.xml")).is_file()]


@pytest.mark.parametrize("directory,tyre", TIERS)
@pytest.mark.parametrize("scene", [True, False], ids=["scene", "bare"])
def test_raw_file_is_the_nominal_model_of_parameters_py(directory, tyre, scene):
    """The XML alone compiles to exactly the model that build_spec makes from parameters.py."""
    name = DIRECTORY_MODEL[directory]
    raw = mujoco.MjModel.from_xml_path(str(mj.model_file(name, tyre, scene)))
    step = mujoco.MjModel.from_xml_path(str(mj.model_file(name, tyre, scene))).opt.timestep   # the ring's 0.2 ms
    built = mj.compile_model(name, options=mj.PhysicsOptions(tyre=tyre, timestep=step), scene=scene).model
    assert bitwise_differences(raw, built) == {}
    _, a = noisy_run(raw, 500, seed=1)
    _, b = noisy_run(built, 500, seed=1)
    assert a.tobytes() == b.tobytes()


def test_bitwise_comparison_sees_a_changed_value():
    m = mj.compile_model("thesis-quarter").model
    other = mj.compile_model("thesis-quarter", {"K_p": 1.559e5 * (1 + 1e-15)}).model
    assert set(bitwise_differences(m, other)) >= {"actuator_gainprm", "actuator_biasprm"}
    signed = mj.compile_model("thesis-quarter").model
    signed.actuator_biasprm[0, 2] = 0.0     # the file's -0 is not 0
    assert set(bitwise_differences(m, signed)) == {"actuator_biasprm"}


@pytest.mark.parametrize("path", SCENES, ids=lambda p: f"{p.parent.name}/{p.name}")
def test_raw_equilibrium_keyframe_is_at_rest(path):
    m = mujoco.MjModel.from_xml_path(str(path))
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_KEY, "equilibrium"))
    q0 = d.qpos.copy()
    mujoco.mj_step(m, d, nstep=2000)
    assert np.abs(d.qpos - q0).max() < 1e-12 and np.abs(d.qvel).max() < 1e-12


@pytest.mark.parametrize("directory", sorted(DIRECTORY_MODEL))
def test_model_folder_has_menagerie_files(directory):
    folder = mj.MJCF_ROOT / directory
    for f in ("README.md", "LICENSE", "CHANGELOG.md", f"{directory}.xml", "scene.xml"):
        assert (folder / f).is_file(), f
    assert (folder / "LICENSE").read_text() == (mj.MJCF_ROOT / "quarter_car" / "LICENSE").read_text()
