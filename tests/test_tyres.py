"""The contact tyre tier against the point tyre (real MuJoCo, both tiers stepped side by side)."""
from __future__ import annotations

import mujoco
import numpy as np
import pytest

from suspension_sim import model as mj
from suspension_sim.plants import nominal_values
from suspension_sim import tyres

NAMES = ["thesis-quarter", "thesis-half", "thesis-full", "quanser-bench"]


def smooth_run(name: str, tyre: str, integrator: str, timestep: float, amplitude: float = 2e-3,
               force: float = 20.0, duration: float = 2.0):
    """Plant states and tyre forces every 1 ms over a long smooth road, struts driven open loop.

    The road is a 1 s raised-cosine bump of ``amplitude`` (m; a different
    height at each corner; the bench's ctrl is its velocity), the struts
    add a 1.5 Hz sine of ``force`` (N; 1/50 of it on the bench) to their
    static force: the linear regime (no lift-off, no bump stop).
    """
    cm = mj.compile_model(name, options=mj.PhysicsOptions(tyre=tyre, integrator=integrator, timestep=timestep))
    d = mujoco.MjData(cm.model)
    mj.reset_to_equilibrium(cm, d)
    corners = 1 + 0.3 * np.arange(len(cm.disturbances))
    scale = 0.02 if name == "quanser-bench" else 1.0
    nsub = round(1e-3 / timestep)
    x, f = [], []
    for k in range(round(duration / 1e-3)):
        t = k * 1e-3
        if name == "quanser-bench":      # the derivative of the height below
            w = amplitude * np.pi * np.sin(2 * np.pi * t) * (t < 1.0)
        else:
            w = amplitude * (1 - np.cos(2 * np.pi * min(t, 1.0))) / 2
        mj.set_controls(cm, d, w * corners, scale * force * np.sin(3 * np.pi * t) * np.ones(len(cm.actuators)))
        mj.step(cm, d, nsub)
        x.append(mj.plant_state(cm, d))
        f.append(mj.tyre_forces(cm, d))
    return np.array(x), np.array(f)


def rel(a, b) -> float:
    return float(np.abs(a - b).max() / np.abs(b).max())


# the bench under implicitfast: test_bench_contact_tier_under_implicitfast_converges
@pytest.mark.parametrize("name,integrator", [(n, i) for n in NAMES for i in ("RK4", "implicitfast")
                                             if (n, i) != ("quanser-bench", "implicitfast")])
def test_contact_tier_equals_point_tier_in_the_linear_regime(name, integrator):
    x_point, f_point = smooth_run(name, "point", integrator, 2e-4)
    x_contact, f_contact = smooth_run(name, "contact", integrator, 2e-4)
    assert rel(x_contact, x_point) <= 1e-4
    # the contact force also carries d = 1e-4 times the wheel's other forces (the virtual mass)
    assert rel(f_contact, f_point) <= 2e-4


def test_bench_contact_tier_under_implicitfast_converges():
    """implicitfast integrates the point tyre's damping (an actuator's velocity term) implicitly and
    the contact's explicitly: two first-order discretizations of one system, which meet as h -> 0."""
    errors = []
    for h in (2e-4, 1e-4):
        errors.append(rel(smooth_run("quanser-bench", "contact", "implicitfast", h)[0],
                          smooth_run("quanser-bench", "point", "implicitfast", h)[0]))
    assert errors[0] <= 1e-3
    assert errors[0] / errors[1] == pytest.approx(2.0, rel=0.05)


@pytest.mark.parametrize("name", NAMES)
def test_static_tyre_deflection_is_load_over_stiffness(name):
    cm = mj.compile_model(name, options=mj.PhysicsOptions(tyre="contact"))
    m, d = cm.model, mujoco.MjData(cm.model)
    mj.reset_to_equilibrium(cm, d)
    assert np.abs(d.qacc).max() < 1e-9                      # the keyframe is at rest
    v = nominal_values(name)
    g = -m.opt.gravity[2]
    stiffness = v["k_us"] if name == "quanser-bench" else v["K_p"]
    load = mj.probes(cm).tyre_static                         # corner load + wheel weight (N)
    deflection = np.zeros(len(load))
    for j in range(d.ncon):
        deflection[[i for i, c in enumerate(mj.LAYOUTS[name].corners)
                    if d.contact.geom1[j] == m.geom(f"tyre_{c}" if c else "tyre").id]] = -d.contact.dist[j]
    np.testing.assert_allclose(deflection, load / stiffness, rtol=1e-4)
    # exactly: the wheel's weight the impedance d takes away
    wheel = np.array([m.body_mass[m.geom(f"tyre_{c}" if c else "tyre").bodyid[0]] for c in mj.LAYOUTS[name].corners])
    d_imp = m.pair_solimp[0, 0]
    np.testing.assert_allclose(deflection, (load - d_imp / (1 - d_imp) * wheel * g) / stiffness, rtol=1e-12)
    np.testing.assert_allclose(mj.tyre_forces(cm, d), load, rtol=1e-4)


@pytest.mark.parametrize("name", NAMES)
def test_airborne_wheel_carries_exactly_zero_contact_force(name):
    cm = mj.compile_model(name, options=mj.PhysicsOptions(tyre="contact"))
    d = mujoco.MjData(cm.model)
    mj.reset_to_equilibrium(cm, d)
    if cm.model.na:          # bench: the road height is the road stage's activation
        d.act[:] = -1.0
    mj.set_controls(cm, d, -np.ones(len(cm.disturbances)) * (cm.model.na == 0), np.zeros(len(cm.actuators)))
    mj.step(cm, d)           # moves the bench's plate to its height
    mujoco.mj_forward(cm.model, d)
    assert d.ncon == 0 and (mj.tyre_forces(cm, d) == 0.0).all()
    mj.step(cm, d, 200)      # the car falls freely
    assert d.ncon == 0 and (mj.tyre_forces(cm, d) == 0.0).all()
    assert not (d.efc_type[:d.nefc] == mujoco.mjtConstraint.mjCNSTR_CONTACT_FRICTIONLESS).any()   # bump stops may act


def test_contact_tyre_cannot_pull():
    with pytest.raises(mj.SuspensionSimError, match="only pushes") as info:
        mj.compile_model("thesis-quarter", options=mj.PhysicsOptions(tyre="contact", unilateral_tyre=False))
    assert info.value.key == "physics.unilateral_tyre"
    with pytest.raises(mj.SuspensionSimError, match="unknown tyre") as info:
        mj.compile_model("thesis-quarter", options=mj.PhysicsOptions(tyre="tread"))
    assert info.value.key == "physics.tyre"


# ---------------------------------------------------------------- the ring tier (model level, quarter car)

RING = mj.PhysicsOptions(tyre="ring", timestep=2e-4)


def obstacle(x: np.ndarray, kind: str) -> np.ndarray:
    """Road heights (m): a 2 cm step at x = 0, a 2 cm x 10 cm cleat, or a 2 m, 2 cm raised-cosine bump."""
    if kind == "step":
        return np.where(x > 0, 0.02, 0.0)
    if kind == "cleat":
        return np.where((x > 0) & (x < 0.1), 0.02, 0.0)
    return np.where((x > 0) & (x < 2.0), 0.01 * (1 - np.cos(np.pi * x)), 0.0)


def rigid_ring_centre(x: np.ndarray, columns: np.ndarray, heights: np.ndarray, radius: float) -> np.ndarray:
    """Height (above its height on a flat road) of a rigid ring's centre rolling over the
    piecewise-linear profile through ``(columns, heights)``: the point of the profile under the
    ring that lifts it most, ``max_s h(x + s) + sqrt(R^2 - s^2) - R``, over a fine grid of ``s`` and
    every vertex of the profile (where an edge touches).  Pure geometry, no MuJoCo."""
    fine = np.linspace(-radius, radius, 4001)
    out = np.empty(len(x))
    for i, xc in enumerate(x):
        vertices = columns[(columns > xc - radius) & (columns < xc + radius)] - xc
        s = np.r_[fine, vertices]
        out[i] = np.max(np.interp(xc + s, columns, heights) + np.sqrt(radius ** 2 - s ** 2) - radius)
    return out


def ring_run(kind: str, speed: float, start: float = -2.0, length: float = 6.0, options=RING):
    """The ring-tier quarter car driven at ``speed`` over ``kind``: road position of the wheel,
    ring-centre rise, plant states and the tyre spring's load every physics step, and the profile."""
    cm = mj.compile_model("thesis-quarter", options=options)
    columns = mj.road_columns(cm)
    heights = obstacle(columns, kind)
    mj.set_road_profile(cm, columns, heights)
    m, d = cm.model, mujoco.MjData(cm.model)
    mj.reset_to_equilibrium(cm, d)
    tread = m.body("tread").id
    h = m.opt.timestep
    x, rise, states, forces = [], [], [], []
    z0 = None
    for k in range(round(length / speed / h)):
        mj.set_road_position(cm, d, start + speed * (k + 0.5) * h)   # where the wheel is mid-step
        if z0 is None:
            mujoco.mj_forward(m, d)
            z0 = d.xpos[tread, 2]
        mujoco.mj_step(m, d)
        x.append(start + speed * (k + 1) * h)
        rise.append(d.xpos[tread, 2] - z0)
        states.append(mj.plant_state(cm, d))
        forces.append(-d.qfrc_spring[m.jnt_dofadr[m.joint("tread").id]])   # the tyre spring's load
    assert [w.number for w in d.warning] == [0] * len(d.warning)
    return np.array(x), np.array(rise), np.array(states), np.array(forces), columns, heights, cm


@pytest.mark.parametrize("kind", ["step", "cleat"])
def test_ring_rolls_over_an_obstacle_as_a_rigid_ring(kind):
    """At walking pace (1 m/s, quasi-static) the ring's centre rises as a rigid ring's does over the
    same piecewise-linear profile, to within the ring's own compliance: it sinks into the road by
    at most the load it carries over one contact's stiffness (0.2 mm at the static load)."""
    x, rise, _, forces, columns, heights, cm = ring_run(kind, speed=1.0)
    radius = cm.model.geom_size[cm.model.geom("tyre").id, 0]
    want = rigid_ring_centre(x, columns, heights, radius)
    k_c = mj.RING_STIFFNESS * nominal_values("thesis-quarter")["K_p"]
    assert (np.abs(rise - want) <= forces / k_c).all()
    assert want.max() == pytest.approx(0.02, abs=1e-9) and rise.max() > 0.0195
    # the ring envelopes: it rises before it reaches an edge (the point tyre rises at x = 0),
    # and a cleat shorter than the ring lifts it for longer than the cleat's own 10 cm
    assert rise[np.searchsorted(x, -0.05)] > 0.005
    if kind == "cleat":   # lifted by more than 1 cm over 0.2 m, as the rigid ring (to a step's travel)
        lifted, rigid = x[rise > 0.01], x[want > 0.01]
        assert lifted.max() - lifted.min() > 0.1
        assert lifted.max() - lifted.min() == pytest.approx(rigid.max() - rigid.min(), abs=1e-3)


def test_ring_airborne_carries_exactly_zero_force():
    cm = mj.compile_model("thesis-quarter", options=RING)
    d = mujoco.MjData(cm.model)
    mj.reset_to_equilibrium(cm, d)
    d.mocap_pos[cm.road_mocap[0]] = cm.road_base[0] - [0.0, 0.0, 1.0]
    mujoco.mj_forward(cm.model, d)
    assert d.ncon == 0 and (mj.tyre_forces(cm, d) == 0.0).all()


def test_ring_tier_needs_its_short_step_and_holds_its_heightfields_range():
    with pytest.raises(mj.SuspensionSimError, match="physics step") as info:
        mj.compile_model("thesis-quarter", options=mj.PhysicsOptions(tyre="ring"))
    assert info.value.key == "physics.timestep"
    cm = mj.compile_model("thesis-quarter", options=RING)
    with pytest.raises(mj.SuspensionSimError, match=r"heightfield holds \[0, 0.1\] m"):
        mj.set_road_profile(cm, [0.0, 1.0], [0.0, -0.01])
    mj.set_road_profile(cm, [0.0, 1.0], [0.0, -0.01], floor=-0.01)     # a pothole: the bottom lowered
    assert cm.model.hfield_data.min() == 0.0 and cm.model.hfield_data.max() == pytest.approx(0.1, rel=1e-6)


@pytest.mark.parametrize("name", NAMES)
def test_ring_static_tyre_deflection_is_load_over_stiffness(name):
    """At the equilibrium keyframe (at rest) each tread spring carries the point tyre's static load, so its
    deflection is load / K_p, and the road carries that plus the ring's weight."""
    cm = mj.compile_model(name, options=RING)
    m, d = cm.model, mujoco.MjData(cm.model)
    mj.reset_to_equilibrium(cm, d)
    assert np.abs(d.qacc).max() < 1e-9
    load = mj.probes(mj.compile_model(name)).tyre_static     # the point tyre's static force (N)
    v = nominal_values(name)
    stiffness = v["k_us"] if name == "quanser-bench" else v["K_p"]
    treads = [m.joint(f"tread_{c}" if c else "tread") for c in mj.LAYOUTS[name].corners]
    spring = np.array([-d.qfrc_spring[j.dofadr[0]] for j in treads])
    deflection = np.array([d.qpos[j.qposadr[0]] - m.qpos_spring[j.qposadr[0]] for j in treads])
    np.testing.assert_allclose(spring, load, rtol=1e-12)
    np.testing.assert_allclose(deflection, load / stiffness, rtol=1e-12)
    ring = np.array([m.body_mass[j.bodyid[0]] for j in treads])
    np.testing.assert_allclose(mj.tyre_forces(cm, d), load + ring * -m.opt.gravity[2], rtol=1e-8)


# ---------------------------------------------------------------- the bench's ring (a plate, nothing to envelope)

def test_bench_ring_tier_equals_point_tier_in_the_linear_regime():
    """The bench's ring (a 0.05 kg tread on k_us and B_us, one hard contact on the plate) on the smooth
    road: its states are the point tier's to 5e-3 (measured 3.3e-3: the ring's compliance, 0.5% of the
    tyre's, in series with it; 6.5e-3 with a contact as soft as one of the cars')."""
    x_point, f_point = smooth_run("quanser-bench", "point", "RK4", 2e-4)
    x_ring, f_ring = smooth_run("quanser-bench", "ring", "RK4", 2e-4)
    assert rel(x_ring, x_point) <= 5e-3
    # the road carries the ring's weight too (0.49 N on 24.6 N) and its inertia (measured 1.2e-2 of the force)
    cm = mj.compile_model("quanser-bench", options=RING)
    ring_weight = cm.model.body("tread").mass[0] * -cm.model.opt.gravity[2]
    assert np.abs(f_ring - ring_weight - f_point).max() / np.abs(f_point).max() <= 2e-2


def test_bench_ring_airborne_carries_exactly_zero_force():
    cm = mj.compile_model("quanser-bench", options=RING)
    d = mujoco.MjData(cm.model)
    mj.reset_to_equilibrium(cm, d)
    d.act[:] = -1.0            # the plate 1 m down
    mj.step(cm, d)             # moves the plate to its height
    mujoco.mj_forward(cm.model, d)
    assert d.ncon == 0 and (mj.tyre_forces(cm, d) == 0.0).all()
    mj.step(cm, d, 200)        # the bench falls freely
    assert d.ncon == 0 and (mj.tyre_forces(cm, d) == 0.0).all()


# ---------------------------------------------------------------- the tiers in the runner (scenarios)

from dataclasses import asdict, replace   # noqa: E402
from pathlib import Path   # noqa: E402

from scenario_files import quarter_step   # noqa: E402
from suspension_sim import metrics   # noqa: E402
from suspension_sim.cli import main   # noqa: E402
from suspension_sim.errors import SuspensionSimError   # noqa: E402
from suspension_sim.scenario import build_run, load_scenario, parse_scenario, scenario_points   # noqa: E402

REPO = Path(__file__).resolve().parents[1]


def on_tier(s, tyre: str, **physics):
    return replace(s, physics=replace(s.physics, tyre=tyre, **physics))


def run_metrics(s, points=None):
    r = build_run(s, points)
    tr = r.simulate()
    return r, tr, metrics.compute(tr, [mj.probes(m) for m in r.models])


def metric_rel(a: metrics.Metrics, b: metrics.Metrics) -> dict:
    """Relative difference of every numeric metric of ``a`` from ``b`` (absolute where ``b`` is 0)."""
    out = {}
    for k, v in asdict(b).items():
        if isinstance(v, float):
            out[k] = abs(asdict(a)[k] - v) / (abs(v) if v else 1.0)
    return out


@pytest.mark.parametrize("scenario,amplitude,duration", [("quarter_step_h2gc_20", None, None),
                                                       ("full_bump_50", 0.005, None),
                                                       ("bench_sof_15s", 0.002, 6.0)])
def test_a_shipped_scenario_on_the_contact_tier_has_the_point_tiers_metrics(scenario, amplitude, duration):
    """Every metric of every simulation (nominal and polytope vertices) to <= 1e-4; the full car's bump
    at 5 mm and the bench's square wave at 2 mm (the linear regime: at 5 cm the full car's 50% vertices
    leave it, at 2 cm the bench's wheel lifts off), the bench to 1 s after its controller starts."""
    s = load_scenario(REPO / "scenarios" / f"{scenario}.toml")
    points = None
    if amplitude is not None:
        a = s.road.amplitude
        a = tuple(np.sign(a) * amplitude) if isinstance(a, tuple) else amplitude
        s = replace(s, road=replace(s.road, amplitude=a))
        points = scenario_points(s)[:1]
    if duration is not None:
        s = replace(s, loop=replace(s.loop, duration=duration))
    r_point, tr_point, point = run_metrics(s, points)
    r_contact, tr_contact, contact = run_metrics(on_tier(s, "contact"), points)
    assert tr_contact.engine == "compiled" and r_contact.models[0].options.tyre == "contact"
    assert all(m.ok for m in point + contact)
    worst = max(max(metric_rel(c, p).values()) for c, p in zip(contact, point))
    assert worst <= 1e-4


def test_the_contact_tier_in_the_runner_steps_as_the_model_does():
    """The runner's contact tier (mocap road held over each control step, a forward at its end for the
    sensors) is bit for bit a plain loop of set_controls and mj_step."""
    s = parse_scenario(load_toml_text(quarter_step('kind = "passive"', 0.2)))
    r, tr, _ = run_metrics(on_tier(s, "contact"))
    cm = r.models[0]
    d = mujoco.MjData(cm.model)
    mj.reset_to_equilibrium(cm, d)
    nsub = round(s.loop.control_step / cm.model.opt.timestep)
    x = [mj.plant_state(cm, d)]
    for k in range(s.loop.samples):
        mj.set_controls(cm, d, r.heights[k], np.zeros(1))
        mujoco.mj_step(cm.model, d, nstep=nsub)
        x.append(mj.plant_state(cm, d))
    assert np.array_equal(tr.x[0], np.array(x))


def load_toml_text(text: str) -> dict:
    import tomllib
    return tomllib.loads(text)


def test_an_airborne_wheel_has_zero_tyre_force_in_the_metrics():
    """A 10 cm drop under the passive car lifts the wheel off: exactly 0 N while airborne on the
    contact tier, and the lift-off time within a control step of the point tier's."""
    text = quarter_step('kind = "passive"', 0.5).replace("amplitude = 0.02", "amplitude = -0.1")
    s = parse_scenario(load_toml_text(text))
    _, tr_point, point = run_metrics(s)
    _, tr, contact = run_metrics(on_tier(s, "contact"))
    airborne = tr.tyre_force[0] <= 0
    assert airborne.sum() >= 20 and (tr.tyre_force[0][airborne] == 0.0).all()
    assert contact[0].lift_off_time > 0.02
    assert abs(contact[0].lift_off_time - point[0].lift_off_time) <= s.loop.control_step


def test_a_contact_tier_log_replays_bit_for_bit_and_names_its_tier(tmp_path, capsys):
    sc = tmp_path / "contact.toml"
    sc.write_text(quarter_step('kind = "passive"', 0.2, '[model.uncertainty]\nM_s = 0.2\n[physics]\ntyre = "contact"'))
    log = tmp_path / "contact.mcap"
    assert main(["run", str(sc), "-o", str(log), "-q"]) == 0
    from suspension_sim.log import read_log
    assert read_log(log, signals=False).metadata["suspension_sim"]["tyre"] == "contact"
    capsys.readouterr()
    assert main(["replay", str(log)]) == 0
    out = capsys.readouterr().out
    assert "identical" in out and "bit for bit" in out, out


@pytest.mark.parametrize("physics,key,words", [
    ('tyre = "radial"', "physics.tyre", "must be one of 'point', 'contact', 'ring'"),
    ('tyre = "ring"', "physics.speed", "give the car's speed"),
    ('tyre = "ring"\nspeed = -1.0', "physics.speed", "must be > 0"),
    ('tyre = "contact"\nunilateral_tyre = false', "physics.unilateral_tyre", "only pushes"),
])
def test_a_wrong_tyre_setting_is_a_one_line_error_naming_its_key(physics, key, words, tmp_path, capsys):
    sc = tmp_path / "bad.toml"
    sc.write_text(quarter_step('kind = "passive"', 0.1, f"[physics]\n{physics}"))
    assert main(["run", str(sc), "-o", str(tmp_path / "bad.mcap"), "-q"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and err.startswith("error:") and key in err and words in err, err


@pytest.mark.parametrize("model,tyre,integrator", [("thesis-quarter", "contact", "RK4"),
                                                   ("thesis-full", "contact", "implicitfast"),
                                                   ("quanser-bench", "contact", "RK4"),
                                                   ("quanser-bench", "ring", "implicitfast")])
def test_the_compiled_loop_moves_the_contact_roads_as_the_batch_engine_does(model, tyre, integrator):
    """A contact road held at each sample's height, the bench's plate ramping within the step (and its ring):
    on the compiled C loop as on mujoco.batch.Batch, passive (the law's sums, which C and numpy round
    differently, exactly zero on both), two cars over a bump that lifts the wheels' load: every
    trajectory bit for bit (the ring's strips: tests/test_tyres_rolling.py)."""
    if model == "quanser-bench":
        text = BENCH_BUMP.format(tyre=tyre, controller="", duration=1.0)
        text = text.replace("amplitude = 0.002", "amplitude = 0.01")
    else:
        text = SMOOTH.format(model=model, tyre=tyre, controller="")
        text = text.replace("[physics]", "[model.uncertainty]\nM_c = 0.2\n[physics]").replace("length = 10.0", "length = 1.0")
        text = text.replace("control_step = 2e-4", "control_step = 1e-3").replace("duration = 1.5", "duration = 0.6")
    text = text.replace('kind = "artifact"\npath = ""', 'kind = "passive"')
    s = parse_scenario(load_toml_text(text.replace("[physics]", f'[physics]\nintegrator = "{integrator}"')))
    on_c, on_batch = (build_run(s).simulate(engine=e) for e in ("compiled", "batch"))
    assert on_c.engine == "compiled" and on_batch.engine == "batch" and on_c.nsim >= 2
    assert all(st.ok for st in on_c.status + on_batch.status)
    for name in ("x", "qpos", "qvel", "ctrl", "strut_force", "tyre_force", "tyre_length"):
        np.testing.assert_array_equal(getattr(on_c, name), getattr(on_batch, name), err_msg=name)
    assert np.ptp(on_c.tyre_force, axis=1).max() > 0.02 * np.abs(on_c.tyre_force).max()   # the road moved the load


SMOOTH = """
[model]
name = "{model}"
[physics]
timestep = 2e-4
tyre = "{tyre}"
[road]
kind = "bump"
amplitude = 0.02
length = 10.0
speed = 10.0
time = 0.2
[controller]
kind = "artifact"
path = "{controller}"
[timing]
control_step = 2e-4
duration = 1.5
"""


@pytest.mark.parametrize("model,controller", [("thesis-quarter", "thesis_quarter_h2gc_20.json"),
                                              ("thesis-half", "thesis_half_h2gc_20.json"),
                                              ("thesis-full", "thesis_full_h2gc_50.json")])
def test_the_ring_tier_on_a_long_smooth_road_is_the_point_tier_to_5e_3(model, controller):
    """A 10 m, 2 cm raised-cosine bump at 10 m/s, 40 times the ring's radius: the rigid ring's own
    enveloping of it is 2.5e-4 of its height (R h'^2 / 2 at the steepest slope), and the ring tier's
    plant states are the point tier's to 5e-3 (measured 1.4e-3 quarter, 2.6e-3 half and full car).
    Both loops at the 0.2 ms physics step, so that the point tier's held road lags by only 0.1 ms.
    On a 2 m bump the ring's enveloping is real and not small (6e-3 of the height on the input,
    1.3e-2 on the states): see the README."""
    text = SMOOTH.format(model=model, tyre="{tyre}", controller=REPO / "controllers" / controller)
    runs = {t: build_run(parse_scenario(load_toml_text(text.format(tyre=t)))).simulate() for t in ("point", "ring")}
    point, ring = runs["point"].x[0], runs["ring"].x[0]
    assert all(st.ok for st in runs["ring"].status)
    assert np.abs(ring - point).max() / np.abs(point).max() <= 5e-3


def test_a_ring_tier_log_replays_bit_for_bit(tmp_path, capsys):
    text = SMOOTH.format(model="thesis-quarter", tyre="ring",
                         controller=REPO / "controllers" / "thesis_quarter_h2gc_20.json")
    sc = tmp_path / "ring.toml"
    sc.write_text(text.replace("duration = 1.5", "duration = 0.3").replace("time = 0.2", "time = 0.05"))
    log = tmp_path / "ring.mcap"
    assert main(["run", str(sc), "-o", str(log), "-q"]) == 0
    capsys.readouterr()
    assert main(["replay", str(log)]) == 0
    out = capsys.readouterr().out
    assert "identical" in out and "bit for bit" in out, out


def test_a_campaign_summary_splits_the_bound_by_tyre_tier():
    from suspension_sim.campaign.summary import by_tyre
    row = lambda tyre, point, cost, held: {"tyre": tyre, "point": point, "fault_actuator": "", "fault_efficiency": 1.0,
                                           "road_length": 0.05, "measured_cost": cost, "bound": 10.0,
                                           "bound_held": held}
    rows = [row("point", "nominal", 1.0, True), row("point", "vertex 1", 2.0, True),
            row("ring", "nominal", 3.0, True), row("ring", "vertex 1", 12.0, False)]
    tiers = by_tyre(rows)
    assert list(tiers) == ["point", "ring"]
    assert tiers["point"]["bound_held_fraction"] == 1.0 and tiers["point"]["max_cost_over_bound"] == 0.2
    assert tiers["ring"]["bound_held_fraction"] == 0.5 and tiers["ring"]["max_cost_over_bound"] == 1.2
    assert (tiers["ring"]["cost_vs_point_min"], tiers["ring"]["cost_vs_point_max"]) == (3.0, 6.0)
    assert "vertex 1" in tiers["ring"]["cost_vs_point_max_at"]


BENCH_BUMP = """
[model]
name = "quanser-bench"
[model.uncertainty]
M_s = [1.455, 2.45]
[physics]
timestep = 2e-4
tyre = "{tyre}"
[road]
kind = "bump"
amplitude = 0.002
length = 1.0
speed = 1.0
time = 0.5
[controller]
kind = "artifact"
path = "{controller}"
[timing]
control_step = 1e-3
duration = {duration}
"""


def test_the_bench_ring_tier_in_the_runner_has_the_point_tiers_states_and_metrics():
    """Both sprung masses, the paper's static output feedback, a 1 s, 2 mm bump: states to 5e-3 (measured
    1.1e-3) and every metric to 2e-2 (measured 1.1e-2, the peak tyre deflection: the ring's compliance),
    but the dynamic load ratio: the point tier records the tyre actuator's force without the road damper's
    B_us dz_r (runner), which the ring's tread damper carries; with it added the two agree to 2e-2
    (measured 1.4e-2: the ring's weight and inertia)."""
    controller = REPO / "controllers" / "paper_bench_sof.json"
    runs = {t: run_metrics(parse_scenario(load_toml_text(BENCH_BUMP.format(tyre=t, controller=controller,
                                                                           duration=3.0))))
            for t in ("point", "ring")}
    (r_point, tr_point, point), (_, tr_ring, ring) = runs["point"], runs["ring"]
    assert tr_ring.engine == "compiled" and all(m.ok for m in point + ring)
    assert np.abs(tr_ring.x - tr_point.x).max() / np.abs(tr_point.x).max() <= 5e-3
    for a, b in zip(ring, point):
        assert max(v for k, v in metric_rel(a, b).items() if k != "dynamic_load_ratio") <= 2e-2
    damper = nominal_values("quanser-bench")["B_us"] * np.diff(r_point.heights[:, 0]) / r_point.scenario.loop.control_step
    for i, cm in enumerate(r_point.models):
        static_point = mj.probes(cm).tyre_static[0]
        dlr_point = np.abs(tr_point.tyre_force[i, :, 0] + damper - static_point).max() / static_point
        assert ring[i].dynamic_load_ratio == pytest.approx(dlr_point, rel=2e-2)


def test_a_bench_ring_tier_log_replays_bit_for_bit(tmp_path, capsys):
    sc = tmp_path / "bench_ring.toml"
    sc.write_text(BENCH_BUMP.format(tyre="ring", controller=REPO / "controllers" / "paper_bench_sof.json",
                                    duration=0.5))
    log = tmp_path / "bench_ring.mcap"
    assert main(["run", str(sc), "-o", str(log), "-q"]) == 0
    capsys.readouterr()
    assert main(["replay", str(log)]) == 0
    out = capsys.readouterr().out
    assert "identical" in out and "bit for bit" in out, out


# ---------------------------------------------------------------- the ring's road window (the runner's default)

def window_runs(model: str, controller: str, road: str):
    """The ring tier's run of ``SMOOTH`` with ``road`` (a [road] table's lines) at a 1 ms control step, on
    a window of the road (the default) and on the whole road."""
    text = SMOOTH.format(model=model, tyre="ring", controller=REPO / "controllers" / controller)
    head, tail = text.split("[road]")
    text = head + "[road]\n" + road + "\n[controller]" + tail.split("[controller]")[1]
    s = parse_scenario(load_toml_text(text.replace("control_step = 2e-4", "control_step = 1e-3")))
    whole = lambda name, values, physics: mj.compile_model(name, values, replace(physics, road_window=None))
    return build_run(s), build_run(s, compiler=whole)


@pytest.mark.parametrize("road", ['kind = "cleat"\nheight = 0.03\nlength = 0.1\nspeed = 10.0\ntime = 0.2',
                                  'kind = "pothole"\ndepth = 0.03\nlength = 0.1\nspeed = 10.0\ntime = 0.2',
                                  'kind = "iso8608"\nclass = "C"\nspeed = 20.0\nduration = 1.5'])
def test_the_rings_road_window_runs_as_the_whole_road(road):
    """Each heightfield holds only the cells its ring can touch in a control step (re-laid every step), 14
    columns at most here instead of the 26 under a 0.25 m ring: the same trajectories to 1e-9 over a cleat
    and a pothole (measured <= 3e-13: the window's positions round differently), and to 1e-6 over a rough
    road that starts 11 mm high, the rings that deep in it (measured 1.2e-11 quarter, 1.5e-8 full car: that
    rounding, grown through the rings' lift-offs and landings; a window that left out the road's initial
    height, 9 columns, missed contacts there and parted by 2.5e-2)."""
    for model, controller in (("thesis-quarter", "thesis_quarter_h2gc_20.json"),
                              ("thesis-full", "thesis_full_h2gc_50.json")):
        window, whole = window_runs(model, controller, road)
        cm = window.models[0]
        assert cm.model.hfield_ncol.max() <= 14 and whole.models[0].options.road_window is None
        a, b = window.simulate(), whole.simulate()
        assert all(st.ok for st in a.status + b.status)
        tolerance = 1e-6 if "iso8608" in road else 1e-9
        assert np.abs(a.x - b.x).max() <= tolerance * np.abs(b.x).max()
        assert np.abs(a.tyre_force - b.tyre_force).max() <= tolerance * np.abs(b.tyre_force).max()


@pytest.mark.parametrize("rolling", [False, True])
def test_a_ring_deeper_than_its_window_allows_for_stops_its_simulation(monkeypatch, rolling):
    """On both engines, the car still or rolling (whose guard the compiled loop leaves to Python once the
    bound trips): the same stop, at the same sample, for the same reason."""
    window, _ = window_runs("thesis-quarter", "thesis_quarter_h2gc_20.json",
                            'kind = "cleat"\nheight = 0.03\nlength = 0.1\nspeed = 10.0\ntime = 0.2')
    s = replace(window.scenario, physics=replace(window.scenario.physics, rolling=rolling))
    monkeypatch.setattr(tyres, "RING_DEPTH", 1.9e-3)    # allows for less than nothing: the guard must trip
    out = {engine: build_run(s).simulate(engine=engine) for engine in ("compiled", "batch")}
    st = out["compiled"].status[0]
    assert out["compiled"].engine == "compiled" and out["batch"].status[0] == st
    assert not st.ok and st.stopped_at <= 5e-3    # within its first control steps
    assert "deeper than its road window allows for" in st.reason and "physics.road_window" in st.reason


def test_the_window_guard_stops_only_the_simulation_whose_ring_sank(monkeypatch):
    """Nominal and M_c -+30% over a 3 cm cleat: their rings sink at most 0.99, 0.32 and 0.50 mm below the rigid
    ring (measured); with the guard at 0.75 mm the nominal simulation stops as it strikes the cleat, as a
    diverged one is stopped, and the two others run to the end, bit for bit as without the guard."""
    text = SMOOTH.format(model="thesis-quarter", tyre="ring",
                         controller=REPO / "controllers" / "thesis_quarter_h2gc_20.json")
    head, tail = text.split("[road]")
    text = (head.replace("[physics]", "[model.uncertainty]\nM_c = 0.3\n[physics]") + "[road]\nkind = \"cleat\"\n"
            "height = 0.03\nlength = 0.1\nspeed = 10.0\ntime = 0.2\n[controller]" + tail.split("[controller]")[1])
    s = parse_scenario(load_toml_text(text.replace("control_step = 2e-4", "control_step = 1e-3")))
    free = build_run(s).simulate()
    guarded = build_run(s)
    monkeypatch.setattr(tyres.RoadDrive, "deepest", property(lambda self: 0.75e-3))   # the guard alone
    out = guarded.simulate()
    nominal, *vertices = out.status
    assert all(st.ok for st in free.status) and all(st.ok for st in vertices)
    assert not nominal.ok and 0.18 < nominal.stopped_at <= 0.2 and "physics.road_window" in nominal.reason
    np.testing.assert_array_equal(out.x[1:], free.x[1:])


@pytest.mark.parametrize("raise_by", [0.5e-3, 2e-3, 4e-3, 11e-3, 25e-3])
def test_a_deep_ring_has_at_most_the_contacts_its_chord_spans(raise_by):
    """tyres.contacts_at, the count the physics step's stability rule takes (timestep.contact_step), against
    MuJoCo: the quarter car's ring with its flat road raised by 0.5-25 mm, at 8 positions along a cell:
    never more contacts than two per cell its chord spans, and at most two fewer (measured 16 with the ring
    11 mm deep, the rule's 18)."""
    cm = mj.compile_model("thesis-quarter", options=mj.PhysicsOptions(tyre="ring", timestep=2e-4, road_length=4.0))
    m, d = cm.model, mujoco.MjData(cm.model)
    radius = float(m.geom_size[m.geom("tyre").id, 0])
    counts, bound = [], []
    for x in np.arange(8) * 0.02 / 8:
        mj.reset_to_equilibrium(cm, d)
        d.mocap_pos[cm.road_mocap[0]] = cm.road_base[0] + [-x, 0.0, raise_by]
        mujoco.mj_forward(m, d)
        counts.append(d.ncon)
        bound.append(tyres.contacts_at(float(-d.contact.dist[:d.ncon].min()), radius, 0.02))
    assert all(n <= b for n, b in zip(counts, bound))
    assert max(counts) >= max(bound) - 2


def test_sensor_addresses_become_equal_basic_slices_where_they_step_evenly():
    """RoadDrive reads its sensors every control step through basic slices (views) where it can."""
    a = np.arange(60.0).reshape(2, 30)
    for index in ([2, 5, 8, 11], [4], [0, 1, 2], [3, 7, 8], [9, 4], []):
        at = tyres._as_slice(np.array(index, int))
        assert isinstance(at, slice) == (len(index) >= 1 and index in ([2, 5, 8, 11], [4], [0, 1, 2]))
        np.testing.assert_array_equal(a[:, at], a[:, np.array(index, int)])
