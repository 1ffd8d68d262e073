"""The rolling ring (``[physics] rolling = true``): the car rolls over still roads, its rings spinning with
friction; against the stationary ring tier, the point tier and a rigid ring's geometry (real MuJoCo)."""
from __future__ import annotations

import tomllib
from dataclasses import replace
from pathlib import Path

import mujoco
import numpy as np
import pytest

from test_tyres import SMOOTH, obstacle, rigid_ring_centre, window_runs
from suspension_sim import metrics
from suspension_sim import model as mj
from suspension_sim.cli import main
from suspension_sim.plants import nominal_values
from suspension_sim.scenario import build_run, load_scenario, parse_scenario, scenario_points

REPO = Path(__file__).resolve().parents[1]
SPEED = 10.0


def rolling(speed: float = SPEED, road_length: float = 30.0, **physics) -> mj.PhysicsOptions:
    return mj.PhysicsOptions(tyre="ring", timestep=2e-4, road_length=road_length, speed=speed, rolling=True, **physics)


def on_the_road(cm: mj.CompiledModel, d: mujoco.MjData, start: float) -> None:
    """Reset to the keyframe with every corner's strip still, its wheel over road position ``start`` (m)."""
    mj.reset_to_equilibrium(cm, d)
    for mocap, base in zip(cm.road_mocap, cm.road_base):
        d.mocap_pos[mocap] = base - [start, 0.0, 0.0]
    mujoco.mj_forward(cm.model, d)


def dof(cm: mj.CompiledModel, joint: str) -> int:
    return int(cm.model.jnt_dofadr[cm.model.joint(joint).id])


@pytest.mark.parametrize("model", ["thesis-quarter", "thesis-half", "thesis-full"])
def test_the_rolling_car_is_the_stationary_ring_car_with_a_surge_and_spinning_rings(model):
    """Every joint of the stationary ring's model is in the rolling one with the same fields; the rolling
    one adds exactly ``surge`` (the body's first joint, along world x) and a ``spin`` hinge per ring."""
    still = mj.compile_model(model, options=mj.PhysicsOptions(tyre="ring", timestep=2e-4)).model
    rolls = mj.compile_model(model, options=rolling()).model
    names = lambda m: [m.joint(j).name for j in range(m.njnt)]
    corners = mj.LAYOUTS[model].corners
    spins = {f"spin_{c}" if c else "spin" for c in corners}
    assert set(names(rolls)) == set(names(still)) | {"surge"} | spins
    assert names(rolls)[0] == "surge" and rolls.jnt_bodyid[0] == rolls.body("body").id
    np.testing.assert_array_equal(rolls.jnt_axis[0], [1.0, 0.0, 0.0])
    for j in names(still):
        a, b = still.joint(j).id, rolls.joint(j).id
        for f in ("type", "axis", "pos", "range", "limited", "stiffness", "solref", "solimp", "margin"):
            np.testing.assert_array_equal(getattr(still, f"jnt_{f}")[a], getattr(rolls, f"jnt_{f}")[b], err_msg=f"{j}.{f}")
        for f in ("damping", "armature", "frictionloss"):
            assert getattr(still, f"dof_{f}")[still.jnt_dofadr[a]] == getattr(rolls, f"dof_{f}")[rolls.jnt_dofadr[b]]
        assert still.qpos_spring[still.jnt_qposadr[a]] == rolls.qpos_spring[rolls.jnt_qposadr[b]]
    np.testing.assert_array_equal(still.body_mass, rolls.body_mass)
    assert rolls.nu == still.nu and rolls.na == still.na


@pytest.mark.parametrize("model,controller", [("thesis-quarter", "thesis_quarter_h2gc_20.json"),
                                              ("thesis-half", "thesis_half_h2gc_20.json"),
                                              ("thesis-full", "thesis_full_h2gc_50.json")])
def test_on_a_long_smooth_road_the_rolling_ring_is_the_stationary_ring_and_the_point_tier(model, controller):
    """The 10 m, 2 cm bump at 10 m/s of test_tyres.py, closed loop: the rolling ring's plant states are the
    point tier's to 5e-3, the ring's target (measured 1.3e-3 quarter, 2.3e-3 half, 2.6e-3 full car), and
    the stationary ring's to 5e-3 (measured 1.1e-3, 8.7e-4, 6.6e-4: the stationary ring's strip holds
    its mid-step position over RK4's stages, the rolling car moves within the step).  The car's speed
    stays at 10 m/s: measured deviation 9e-8, 2e-7, 3.4e-7 of it (the longitudinal impulse of the
    contacts over the surge slide's armature)."""
    text = SMOOTH.format(model=model, tyre="ring", controller=REPO / "controllers" / controller)
    scenarios = {"point": text.replace('tyre = "ring"', 'tyre = "point"'), "ring": text,
                 "rolling": text.replace('tyre = "ring"', 'tyre = "ring"\nrolling = true')}
    runs = {k: build_run(parse_scenario(tomllib.loads(t))) for k, t in scenarios.items()}
    out = {k: r.simulate() for k, r in runs.items()}
    assert all(st.ok for st in out["rolling"].status)
    assert out["rolling"].engine == "compiled"
    x = {k: tr.x[0] for k, tr in out.items()}
    rel = lambda a, b: np.abs(a - b).max() / np.abs(b).max()
    assert rel(x["rolling"], x["point"]) <= 5e-3
    assert rel(x["rolling"], x["ring"]) <= 5e-3
    cm = runs["rolling"].models[0]
    speed = out["rolling"].qvel[0][:, dof(cm, "surge")]
    assert np.abs(speed - SPEED).max() <= 1e-6 * SPEED
    # the car went the road's way: its x is v t, to the same deviation
    t = np.arange(len(speed)) * runs["rolling"].scenario.loop.control_step
    x_car = out["rolling"].qpos[0][:, mj.surge_qpos(cm)[0]]
    assert np.abs(x_car - SPEED * t).max() <= 1e-6 * SPEED * t[-1]


def rings(cm: mj.CompiledModel) -> list[tuple[str, int]]:
    """Each ring's spin hinge and tyre geom: ``spin``/``tyre`` on the quarter car, ``spin_<c>``/``tyre_<c>``."""
    m = cm.model
    spins = [m.joint(j).name for j in range(m.njnt) if m.joint(j).name.split("_")[0] == "spin"]
    return [(s, m.geom(s.replace("spin", "tyre", 1)).id) for s in spins]


@pytest.mark.parametrize("model", ["thesis-quarter", "thesis-half", "thesis-full"])
@pytest.mark.parametrize("speed", [5.0, 10.0, 20.0])
def test_the_ring_spins_at_the_speed_over_its_rolling_radius(model, speed):
    """On a flat road each ring's spin ``w`` (mean over 0.5-1 s, after it settles) is ``v / R_eff`` with
    ``R - delta <= R_eff <= R``: the ring sinks ``delta`` (the static penetration of its contacts, 0.1 mm;
    each corner its own, by its load) into the road, MuJoCo puts the contact point midway (``R - delta /
    2``, the keyframe's spin), and the 2-3 grid triangles it touches at once roll it at a radius between
    the ring's surface and the road's.  Measured ``R - R_eff`` = 0.19-0.26 delta at 5 and 10 m/s,
    0.21-0.32 delta at 20 m/s, on every model and corner.  The ring's tyre deflection (2 cm) is the tread
    spring's and does not shrink the ring: a real tyre's rolling radius, about R - delta/3 of its
    deflection, is not modelled.  The spin ripples over the grid by < 3e-5 of itself."""
    cm = mj.compile_model(model, options=rolling(speed))
    m, d = cm.model, mujoco.MjData(cm.model)
    on_the_road(cm, d, mj.road_columns(cm)[0] + 2.0)
    corners = rings(cm)
    assert len(corners) == {"thesis-quarter": 1, "thesis-half": 2, "thesis-full": 4}[model]
    spin = {name: [] for name, _ in corners}
    deltas = {}
    for name, tyre in corners:
        touching = [j for j in range(d.ncon) if tyre in (d.contact.geom1[j], d.contact.geom2[j])]
        deltas[name] = float(np.mean(-d.contact.dist[touching]))
        radius = float(m.geom_size[tyre, 0])
        assert touching and 5e-5 < deltas[name] < 2e-4
        assert m.key_qvel[cm.key][dof(cm, name)] == pytest.approx(speed / (radius - deltas[name] / 2), rel=1e-12)
    for _ in range(round(1.0 / m.opt.timestep)):
        mujoco.mj_step(m, d)
        for name, _ in corners:
            spin[name].append(d.qvel[dof(cm, name)])
    for name, tyre in corners:
        w = np.array(spin[name][len(spin[name]) // 2:])
        radius, r_eff = float(m.geom_size[tyre, 0]), speed / w.mean()
        assert radius - deltas[name] <= r_eff <= radius, name
        assert (w.max() - w.min()) / w.mean() < 3e-5, name
    assert [x.number for x in d.warning] == [0] * len(d.warning)


@pytest.mark.parametrize("model", ["thesis-quarter", "thesis-half", "thesis-full"])
def test_friction_acts_along_the_road_only(model):
    """Each pair's friction is (1e-5, 1): MuJoCo's first tangent of a sphere-heightfield contact on a road
    the same across the lane is the lateral axis (checked here at every contact of a run over a bump),
    so the ring has no lateral friction (the thesis cars have no lateral tyre; with it, the full car's
    body roll dragged the contacts sideways by R roll and its states differed from the point tier's by
    7e-2) and longitudinal friction 1; ``impratio`` keeps the longitudinal regularization an isotropic
    cone's.  Every ring spun 1% slow is brought back to rolling within 15 ms (its slip halves every 2 ms)
    by a friction force of up to 190 N (at most 0.2 of the load), every contact inside or on its cone;
    on the half and full car too, each ring on its own load (measured: 190 N, 0.11-0.17 of the load)."""
    cm = mj.compile_model(model, options=rolling())
    m, d = cm.model, mujoco.MjData(cm.model)
    assert m.opt.cone == mujoco.mjtCone.mjCONE_ELLIPTIC
    np.testing.assert_array_equal(m.pair_friction[:, :2], [[1e-5, 1.0]] * m.npair)
    assert m.opt.impratio == pytest.approx(1e-10)
    columns = mj.road_columns(cm)
    start = columns[0] + 2.0
    for field in range(m.nhfield):   # every corner's strip: the bump 1 m ahead of its wheel
        mj.set_road_profile(cm, columns, obstacle(columns - start - 1.0, "bump"), field=field)
    on_the_road(cm, d, start)
    corners = rings(cm)
    for name, _ in corners:
        d.qvel[dof(cm, name)] *= 0.99
    lateral, friction, cone = [], [], []
    slip = {name: [] for name, _ in corners}
    grip = {name: [] for name, _ in corners}
    f = np.zeros(6)
    for k in range(round(0.4 / m.opt.timestep)):
        mujoco.mj_step(m, d)
        mujoco.mj_forward(m, d)
        total = {tyre: np.zeros(3) for _, tyre in corners}
        for j in range(d.ncon):
            lateral.append(abs(d.contact.frame[j, 4]))   # the first tangent's y component
            mujoco.mj_contactForce(m, d, j, f)
            friction.append(np.hypot(f[1], f[2]))
            cone.append(np.hypot(f[1] / 1e-5, f[2]) / f[0] if f[0] > 0 else np.hypot(f[1], f[2]))   # <= 1 inside
            tyre = d.contact.geom1[j] if d.contact.geom1[j] in total else d.contact.geom2[j]
            total[tyre] += d.contact.frame[j].reshape(3, 3).T @ f[:3]
        for name, tyre in corners:
            slip[name].append(d.qvel[dof(cm, name)] * m.geom_size[tyre, 0] - d.qvel[dof(cm, "surge")])
            grip[name].append(abs(total[tyre][0]) / abs(total[tyre][2]))   # longitudinal over vertical
    assert min(lateral) > 0.999
    at = lambda t: round(t / m.opt.timestep)
    for name, _ in corners:
        ring_slip = np.abs(np.array(slip[name])) / SPEED   # ring surface speed against the car's, over v
        # halving every 2 ms (measured), then 9.4e-5 on the flat road before the bump (R / R_eff - 1)
        assert ring_slip[0] > 9e-3 and ring_slip[at(0.015):at(0.09)].max() < 1.5e-4, name
        assert max(grip[name]) < 0.2, name      # the ring as a whole grips
    # Coulomb at every contact (a barely touching one slides, on the cone)
    assert 100.0 < max(friction) and max(cone) <= 1.0 + 1e-9


@pytest.mark.parametrize("model", ["thesis-quarter", "thesis-half", "thesis-full"])
def test_an_airborne_rolling_ring_carries_zero_force_and_keeps_its_spin(model):
    """Strips lowered 1 m: no contact, exactly 0 N of tyre force (normal and friction), no constraint force
    on the spins or the surge, so for 200 physics steps every ring's spin and the car's speed are exactly
    what they were."""
    cm = mj.compile_model(model, options=rolling())
    m, d = cm.model, mujoco.MjData(cm.model)
    on_the_road(cm, d, mj.road_columns(cm)[0] + 2.0)
    for mocap in cm.road_mocap:
        d.mocap_pos[mocap] -= [0.0, 0.0, 1.0]
    mujoco.mj_forward(m, d)
    corners = mj.LAYOUTS[model].corners
    held = [dof(cm, f"spin_{c}" if c else "spin") for c in corners] + [dof(cm, "surge")]
    before = d.qvel[held].copy()
    before_world = before[:-1] + (d.qvel[dof(cm, "pitch")] if model != "thesis-quarter" else 0.0)
    for _ in range(200):
        mujoco.mj_step(m, d)
    mujoco.mj_forward(m, d)
    assert d.ncon == 0 and (mj.tyre_forces(cm, d) == 0.0).all()
    for c in corners:
        sensor = m.sensor_adr[m.sensor(f"tyre_force_{c}" if c else "tyre_force").id]
        assert (d.sensordata[sensor:sensor + 3] == 0.0).all()
    assert (d.qfrc_constraint[held] == 0.0).all()
    if model == "thesis-quarter":
        assert np.array_equal(d.qvel[held], before)
    else:   # the falling body pitches; no torque reaches a ring, so its spin in the world stays
        pitch = dof(cm, "pitch")
        assert abs(d.qvel[pitch]) > 0.01
        np.testing.assert_allclose(d.qvel[held[:-1]] + d.qvel[pitch], before_world, rtol=1e-12)


def roll_over(kind: str, speed: float = 1.0, length: float = 6.0):
    """The rolling quarter car over ``kind`` at ``speed``: the road position under the wheel (from the car's
    own x), the ring centre's rise and the tyre spring's load every physics step, and the profile."""
    cm = mj.compile_model("thesis-quarter", options=rolling(speed, road_length=12.0))
    columns = mj.road_columns(cm)
    heights = obstacle(columns, kind)
    mj.set_road_profile(cm, columns, heights)
    m, d = cm.model, mujoco.MjData(cm.model)
    start = -2.0
    on_the_road(cm, d, start)
    tread, surge = m.body("tread").id, mj.surge_qpos(cm)[0]
    z0 = d.xpos[tread, 2]
    x, rise, forces = [], [], []
    for _ in range(round(length / speed / m.opt.timestep)):
        mujoco.mj_step(m, d)
        x.append(start + d.qpos[surge])
        rise.append(d.xpos[tread, 2] - z0)
        forces.append(-d.qfrc_spring[dof(cm, "tread")])
    assert [w.number for w in d.warning] == [0] * len(d.warning)
    return np.array(x), np.array(rise), np.array(forces), columns, heights, cm


@pytest.mark.parametrize("kind", ["step", "cleat"])
def test_the_rolling_ring_rolls_over_an_obstacle_as_a_rigid_ring(kind):
    """test_tyres.py's rigid-ring reference holds on the rolling tier: at 1 m/s over a 2 cm step and a
    2 cm x 10 cm cleat the ring's centre rises as a rigid ring's over the same profile (numpy geometry),
    to within the ring's compliance under the load it carries (the tread spring's, over one contact's
    stiffness), with the road position taken from the car's own x."""
    x, rise, forces, columns, heights, cm = roll_over(kind)
    radius = cm.model.geom_size[cm.model.geom("tyre").id, 0]
    want = rigid_ring_centre(x, columns, heights, radius)
    k_c = mj.RING_STIFFNESS * nominal_values("thesis-quarter")["K_p"]
    assert (np.abs(rise - want) <= forces / k_c).all()
    assert want.max() == pytest.approx(0.02, abs=1e-9) and rise.max() > 0.0195
    assert rise[np.searchsorted(x, -0.05)] > 0.005   # it envelopes: up before the edge


@pytest.mark.parametrize("kind", ["step", "cleat"])
def test_the_rolling_full_cars_rings_roll_over_an_obstacle_as_rigid_rings(kind):
    """The full car at 1 m/s over a 2 cm step and a 2 cm x 10 cm cleat laid across all four strips: each
    corner's ring centre rises as a rigid ring's over the profile (numpy geometry, no MuJoCo), to within
    its compliance under the load it carries (its tread spring's, over one contact's stiffness), the road
    position under it taken from its own x (the car pitches as its wheels meet the edge, at different loads
    front and rear).  Compared at every fourth physics step."""
    cm = mj.compile_model("thesis-full", options=rolling(1.0, road_length=12.0))
    m, d = cm.model, mujoco.MjData(cm.model)
    columns = mj.road_columns(cm)
    heights = obstacle(columns, kind)
    for field in range(m.nhfield):
        mj.set_road_profile(cm, columns, heights, field=field)
    start = -2.0
    on_the_road(cm, d, start)
    corners = ("de", "dd", "te", "td")
    treads = [m.body(f"tread_{c}").id for c in corners]
    springs = [dof(cm, f"tread_{c}") for c in corners]
    x0, z0 = d.xpos[treads, 0].copy(), d.xpos[treads, 2].copy()
    x, rise, forces = [], [], []
    for _ in range(round(3.0 / m.opt.timestep)):    # from 2 m before the edge to 1 m past it
        mujoco.mj_step(m, d)
        x.append(start + d.xpos[treads, 0] - x0)
        rise.append(d.xpos[treads, 2] - z0)
        forces.append(-d.qfrc_spring[springs])
    assert [w.number for w in d.warning] == [0] * len(d.warning)
    every = slice(None, None, 4)    # the reference's Python loop, at every fourth physics step
    x, rise, forces = np.array(x)[every], np.array(rise)[every], np.array(forces)[every]
    radius = m.geom_size[m.geom("tyre_de").id, 0]
    k_c = mj.RING_STIFFNESS * nominal_values("thesis-full")["K_p"]
    for c in range(len(corners)):
        want = rigid_ring_centre(x[:, c], columns, heights, radius)
        assert (np.abs(rise[:, c] - want) <= forces[:, c] / k_c).all(), corners[c]
        assert want.max() == pytest.approx(0.02, abs=1e-9) and rise[:, c].max() > 0.0195
        assert rise[np.searchsorted(x[:, c], -0.05), c] > 0.005   # it envelopes: up before the edge


def test_rolling_needs_the_ring_a_car_and_a_speed():
    with pytest.raises(mj.SuspensionSimError, match='rolling = true needs tyre = "ring"') as info:
        mj.compile_model("thesis-quarter", options=mj.PhysicsOptions(tyre="point", rolling=True, speed=10.0))
    assert info.value.key == "physics.rolling"
    with pytest.raises(mj.SuspensionSimError, match="shaker rig") as info:
        mj.compile_model("quanser-bench", options=mj.PhysicsOptions(tyre="ring", rolling=True, speed=10.0,
                                                                    timestep=2e-4))
    assert info.value.key == "physics.rolling"
    with pytest.raises(mj.SuspensionSimError, match="give the car's speed") as info:
        mj.compile_model("thesis-quarter", options=mj.PhysicsOptions(tyre="ring", rolling=True, timestep=2e-4))
    assert info.value.key == "physics.speed"


@pytest.mark.parametrize("physics,key,words", [
    ('tyre = "contact"\nrolling = true', "physics.rolling", 'needs tyre = "ring"'),
    ('tyre = "ring"\nrolling = "yes"', "physics.rolling", "expected"),
    ('tyre = "ring"\nrolling = true', "physics.speed", "give the car's speed"),
])
def test_a_wrong_rolling_setting_is_a_one_line_error_naming_its_key(physics, key, words, tmp_path, capsys):
    from scenario_files import quarter_step
    sc = tmp_path / "bad.toml"
    sc.write_text(quarter_step('kind = "passive"', 0.1, f"[physics]\n{physics}"))
    assert main(["run", str(sc), "-o", str(tmp_path / "bad.mcap"), "-q"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and err.startswith("error:") and key in err and words in err, err


def test_the_shipped_rolling_scenario_runs_logs_and_replays_bit_for_bit(tmp_path, capsys):
    """scenarios/quarter_cleat_ring_rolling.toml (0.7 s of it: the cleat is at 0.05 s): every metric of
    every point, a log whose qpos_0 is the car's x (v t) and whose road columns are the cleat under each
    wheel, replayed bit for bit."""
    shipped = REPO / "scenarios" / "quarter_cleat_ring_rolling.toml"
    s = load_scenario(shipped)
    assert s.physics.tyre == "ring" and s.physics.rolling
    r = build_run(s)
    assert r.models[0].options.speed == s.road.speed
    text = shipped.read_text().replace("duration = 1.0", "duration = 0.7").replace(
        '"../controllers/', f'"{REPO / "controllers"}/')
    sc = tmp_path / "rolling.toml"
    sc.write_text(text)
    log = tmp_path / "rolling.mcap"
    assert main(["run", str(sc), "-o", str(log), "-q"]) == 0
    from suspension_sim.log import read_log
    read = read_log(log)
    head = read.metadata["suspension_sim"]
    assert head["tyre"] == "ring" and head["rolling"] == "true" and head["engine"] == "compiled"
    tr = read.trajectories
    t = np.arange(tr.qpos.shape[1]) * s.loop.control_step
    np.testing.assert_allclose(tr.qpos[:, :, 0], np.broadcast_to(s.road.speed * t, tr.qpos.shape[:2]), atol=1e-5)
    assert tr.road.max() == pytest.approx(0.02) and tr.road.min() == 0.0
    probes = [mj.probes(m) for m in r.models]
    ms = metrics.compute(r.simulate(), probes)
    assert all(x.ok for x in ms) and min(x.dynamic_load_ratio for x in ms) > 1.0   # the cleat strikes the ring
    capsys.readouterr()
    assert main(["replay", str(log)]) == 0
    out = capsys.readouterr().out
    assert "identical" in out and "bit for bit" in out, out


def test_the_3d_view_rides_with_the_rolling_car():
    """scene.poses zeroes surge: the bodies are where the stationary ring's are (the car at x = 0, the
    road's frame moving under it as before), while the log keeps the car's x in qpos."""
    s = load_scenario(REPO / "scenarios" / "quarter_cleat_ring_rolling.toml")
    from dataclasses import replace
    from suspension_sim import scene
    s = replace(s, loop=replace(s.loop, duration=0.1))
    r = build_run(s, scenario_points(s)[:1])
    tr = r.simulate()
    cm = r.models[0]
    ticks = np.arange(0, tr.qpos.shape[1], 10)
    poses = scene.poses(cm, tr, 0, ticks)
    bodies, names = scene.body_names(cm)
    body = names.index("body")
    assert tr.qpos[0][-1, mj.surge_qpos(cm)[0]] == pytest.approx(1.0, rel=1e-6)   # 0.1 s at 10 m/s
    assert (poses[:, body, 0] == cm.model.body_pos[cm.model.body("body").id][0]).all()


@pytest.mark.parametrize("model,integrator,rolling,window", [("thesis-full", "RK4", True, True),
                                                              ("thesis-full", "implicitfast", False, True),
                                                              ("thesis-half", "implicitfast", True, False),
                                                              ("thesis-quarter", "RK4", False, False)])
def test_the_compiled_loop_moves_the_ring_road_as_the_batch_engine_does(model, integrator, rolling, window):
    """The ring tier on the compiled C loop against the numpy loop on mujoco.batch.Batch: a batch of three cars
    (two threads) over a 3 cm cleat, passive (so that the law's sums, which C and numpy round differently,
    are exactly zero on both).  The C loop lays the windows, moves the strips, reads the sensors and guards
    the rings as RoadDrive.advance and guard do: every trajectory is the batch engine's, bit for bit."""
    text = SMOOTH.format(model=model, tyre="ring", controller="")
    head, tail = text.split("[road]")
    physics = f'[model.uncertainty]\nM_c = 0.2\n[physics]\nintegrator = "{integrator}"\nrolling = {str(rolling).lower()}'
    text = (head.replace("[physics]", physics) + "[road]\n" + CLEAT + '\n[controller]\nkind = "passive"\n'
            + "[timing]" + tail.split("[timing]")[1])
    s = parse_scenario(tomllib.loads(text.replace("control_step = 2e-4", "control_step = 1e-3")
                                     .replace("duration = 1.5", "duration = 0.4")))
    whole = lambda name, values, physics: mj.compile_model(name, values, replace(physics, road_window=None))
    compiler = mj.compile_model if window else whole
    on_c, on_batch = (build_run(s, compiler=compiler).simulate(engine=e) for e in ("compiled", "batch"))
    assert on_c.engine == "compiled" and on_batch.engine == "batch" and on_c.nsim == 3
    assert [st.ok for st in on_c.status] == [st.ok for st in on_batch.status] == [True] * 3
    for name in ("x", "qpos", "qvel", "ctrl", "strut_force", "tyre_force", "tyre_length"):
        np.testing.assert_array_equal(getattr(on_c, name), getattr(on_batch, name), err_msg=name)
    assert np.abs(on_c.tyre_force).max() > 1e3 and np.ptp(on_c.x, axis=1).max() > 1e-3   # loaded, moved by the cleat


def test_a_campaign_sweeps_the_rolling_ring(tmp_path):
    """A campaign sweeping ``rolling = [false, true]`` on the ring over a 2 cm x 10 cm cleat: nominal and two
    vertices each, every row ok with its ``rolling`` column, the summary's tiers split in two, and the
    switch reached the runs (each point's rolling run differs from its stationary one; the RMS body
    acceleration by 0.2% at most, measured)."""
    import json
    from campaign_files import quarter_campaign, read
    controller = str(REPO / "controllers" / "thesis_quarter_h2gc_20.json")
    text = quarter_campaign([controller], 0.3, "uncertainty = {M_s = 0.2}").replace(
        '[road]\nkind = "step"\namplitude = 0.02\n', '[physics]\ntyre = "ring"\nrolling = [false, true]\n'
        '[road]\nkind = "cleat"\nheight = 0.02\nlength = 0.1\nspeed = 10.0\nstart = 0.5\n')
    assert 'kind = "cleat"' in text
    path = tmp_path / "rolling_campaign.toml"
    path.write_text(text)
    assert main(["campaign", str(path), "-o", str(tmp_path / "out"), "-q", "--no-plots", "--workers", "1"]) == 0
    rows = read(tmp_path / "out" / "results.csv")
    assert len(rows) == 6 and all(r["tyre"] == "ring" and r["status"] == "ok" for r in rows)
    assert sorted(r["rolling"] for r in rows) == ["False"] * 3 + ["True"] * 3
    cost = {(r["point"], r["rolling"]): float(r["rms_body_acceleration"]) for r in rows}
    for point in {r["point"] for r in rows}:   # the switch reached the runs: the same point, another run
        assert np.isfinite(cost[point, "True"]) and cost[point, "True"] != cost[point, "False"]
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert set(summary["thesis_quarter_h2gc_20"]["by_tyre"]) == {"ring", "ring rolling"}


# ---------------------------------------------------------------- the rolling ring's road window (the default)

def rolling_window_runs(model: str, controller: str, road: str, uncertainty: str = ""):
    """test_tyres.py's window_runs with the car rolling: a window of the road in each heightfield (the default)
    and the whole road; ``uncertainty`` (a [model.uncertainty] line) makes it a batch of several cars."""
    window, _ = window_runs(model, controller, road)
    s = window.scenario
    if uncertainty:
        text = SMOOTH.format(model=model, tyre="ring", controller=REPO / "controllers" / controller)
        box = parse_scenario(tomllib.loads(text.replace("[physics]", f"[model.uncertainty]\n{uncertainty}\n"
                                                                      "[physics]"))).uncertainty
        s = replace(s, uncertainty=box)
    s = replace(s, physics=replace(s.physics, rolling=True))
    whole = lambda name, values, physics: mj.compile_model(name, values, replace(physics, road_window=None))
    points = scenario_points(s)
    return build_run(s, points), build_run(s, points, compiler=whole)


CLEAT = 'kind = "cleat"\nheight = 0.03\nlength = 0.1\nspeed = 10.0\ntime = 0.2'
POTHOLE = 'kind = "pothole"\ndepth = 0.03\nlength = 0.1\nspeed = 10.0\ntime = 0.2'


@pytest.mark.parametrize("road", [CLEAT, POTHOLE, 'kind = "iso8608"\nclass = "C"\nspeed = 20.0\nduration = 1.5'])
def test_the_rolling_rings_road_window_runs_as_the_whole_road(road):
    """Each still strip holds only the cells its ring can touch within a control step, its mocap body moved by
    whole cells once a control step (11-14 columns here instead of 951-1701): the same trajectories as the
    whole road to 1e-11 (states) and 1e-9 (tyre forces) over a 3 cm cleat and pothole (measured <= 3.3e-12 and
    6.5e-11: the window's positions round differently), and to 1e-6 over a rough road that starts 11 mm high
    (measured 2e-11 quarter, 1.8e-8 full car: that rounding grown through the rings' lift-offs and landings,
    as on the stationary ring's window)."""
    for model, controller in (("thesis-quarter", "thesis_quarter_h2gc_20.json"),
                              ("thesis-full", "thesis_full_h2gc_50.json")):
        window, whole = rolling_window_runs(model, controller, road)
        cm = window.models[0]
        assert cm.options.rolling and cm.model.hfield_ncol.max() <= 14
        assert whole.models[0].options.road_window is None and whole.models[0].model.hfield_ncol.min() > 900
        a, b = window.simulate(), whole.simulate()
        assert all(st.ok for st in a.status + b.status)
        rough = "iso8608" in road
        assert np.abs(a.x - b.x).max() <= (1e-6 if rough else 1e-11) * np.abs(b.x).max()
        assert np.abs(a.tyre_force - b.tyre_force).max() <= (1e-6 if rough else 1e-9) * np.abs(b.tyre_force).max()
        np.testing.assert_array_equal(a.qpos[:, :, 0] != 0.0, b.qpos[:, :, 0] != 0.0)   # both cars rolled


def test_a_batch_of_rolling_cars_shares_a_window_and_runs_as_the_whole_road():
    """Five cars (nominal and the vertices of M_c +- 20%, M_s +- 20%) in one batch: one window for all of
    them (their x differ by 0.2 um), the same trajectories as on the whole road (measured 4.7e-12)."""
    window, whole = rolling_window_runs("thesis-quarter", "thesis_quarter_h2gc_20.json", CLEAT,
                                        "M_c = 0.2\nM_s = 0.2")
    assert len(window.models) == 5
    a, b = window.simulate(), whole.simulate()
    assert all(st.ok for st in a.status + b.status)
    assert np.abs(a.x - b.x).max() <= 1e-11 * np.abs(b.x).max()
    x = a.qpos[:, :, 0]
    assert 0.0 < np.abs(x - x[0]).max() < 1e-5       # the cars' own x: apart, by far less than a cell


def test_a_rolling_car_off_its_track_gets_its_window_from_its_own_x(monkeypatch):
    """Were the cars to stray more than ROLLING_STRAY from v t, each control step's window comes from their
    own x and speed (RollingLattice.window) and the guard's rigid rings from their own x: forced here on
    every step, the run is still the whole road's (measured 1.1e-12, as on the track)."""
    from suspension_sim import tyres
    window, whole = rolling_window_runs("thesis-quarter", "thesis_quarter_h2gc_20.json", CLEAT)
    calls = []
    monkeypatch.setattr(tyres.RollingLattice, "on_track", lambda self, *a: calls.append(1) and False)
    a, b = window.simulate(engine="batch"), whole.simulate(engine="batch")
    assert len(calls) == len(a.t) - 1
    assert all(st.ok for st in a.status)
    assert np.abs(a.x - b.x).max() <= 1e-11 * np.abs(b.x).max()


def test_the_compiled_loop_leaves_a_car_off_its_track_to_python(monkeypatch):
    """The compiled loop, with a lattice whose track no car keeps to (its padding far negative): every control
    step ends the C call twice, for the car's own window (RoadDrive.off_track_window) and for its guard
    (RoadDrive.car_sunk), and the run is still the whole road's (to 1e-11, as on the track)."""
    from suspension_sim import tyres
    window, whole = rolling_window_runs("thesis-quarter", "thesis_quarter_h2gc_20.json", CLEAT)
    compiled_road, calls = tyres.RoadDrive.compiled_road, []
    monkeypatch.setattr(tyres.RoadDrive, "compiled_road", lambda self, *a: compiled_road(self, *a) | {"pad": -10 ** 6})
    for name in ("off_track_window", "car_sunk"):
        method = getattr(tyres.RoadDrive, name)
        counted = lambda self, *a, _m=method, _n=name: calls.append(_n) or _m(self, *a)
        monkeypatch.setattr(tyres.RoadDrive, name, counted)
    a, b = window.simulate(), whole.simulate()
    assert a.engine == "compiled" and all(st.ok for st in a.status)
    assert calls.count("off_track_window") == calls.count("car_sunk") == len(a.t) - 1
    assert np.abs(a.x - b.x).max() <= 1e-11 * np.abs(b.x).max()


def test_the_rolling_lattice_holds_what_a_car_near_its_track_touches():
    """RollingLattice against ring_windows at the cars' own positions (every RK4 stage of a control step),
    over a 2 cm cleat: for cars anywhere within ROLLING_STRAY of v t the step's track span holds their span
    and its highest rigid ring bounds theirs (to the lattice's h^2 / 8R, a rigid ring's rise between two
    points); window() holds their span wherever they are; heights() is ring_windows' rest at a point and
    linear between points."""
    from suspension_sim import tyres
    columns = np.arange(601) * 0.02 - 6.0
    profile = obstacle(columns + 2.0, "cleat")[:, None] * [1.0, 0.5]    # the cleat 2 m on, two corners
    radius, start, speed, dt, nsub, steps = 0.25, -4.0, 10.0, 1e-3, 5, 400
    lattice = tyres.RollingLattice.of(columns, profile, radius, start, speed, dt, nsub, steps)
    stages = np.arange(2 * nsub + 1) / (2 * nsub)
    v = np.array([speed])
    for k in range(160, 240, 3):          # the rings over the cleat
        for stray in (-0.9 * tyres.ROLLING_STRAY, -0.37e-3, 0.0, 0.61e-3, 0.9 * tyres.ROLLING_STRAY):
            x = np.array([speed * k * dt + stray])
            span, rest = tyres.ring_windows(columns, profile, radius, start,
                                            start + x[:, None] + speed * stages[None, :] * dt)
            assert lattice.on_track(x, v, k, dt)
            assert lattice.track[k, 0] <= span[0, 0] and span[0, 1] <= lattice.track[k, 1]
            assert (rest[0] <= lattice.highest[k] + lattice.h ** 2 / (8 * radius)).all()
            first, last = lattice.window(x, v, dt)
            assert first <= span[0, 0] and span[0, 1] <= last
    assert lattice.highest[160:240, 0].max() == pytest.approx(0.02) and lattice.highest[:100].max() == 0.0
    assert not lattice.on_track(np.array([speed * 100 * dt + 3 * tyres.ROLLING_STRAY]), v, 100, dt)
    i = 1234 * 2 + 7
    x_i = (i - lattice.pad) * lattice.h
    rigid = tyres.ring_windows(columns, profile, radius, start, np.array([[start + x_i]]))[1][0]
    np.testing.assert_allclose(lattice.rest[i], rigid, rtol=0, atol=1e-15)
    np.testing.assert_allclose(lattice.heights(np.array([x_i]))[0], lattice.rest[i], rtol=0, atol=1e-15)
    between = lattice.heights(np.array([x_i + 0.25 * lattice.h]))[0]
    np.testing.assert_allclose(between, 0.75 * lattice.rest[i] + 0.25 * lattice.rest[i + 1], rtol=0, atol=1e-15)


def test_a_rolling_ring_deeper_than_its_window_allows_for_stops_its_simulation(monkeypatch):
    from suspension_sim import tyres
    window, _ = rolling_window_runs("thesis-quarter", "thesis_quarter_h2gc_20.json", CLEAT)
    monkeypatch.setattr(tyres, "RING_DEPTH", 1.9e-3)    # allows for less than nothing: the guard must trip
    st = window.simulate().status[0]
    assert not st.ok and st.stopped_at <= 5e-3
    assert "deeper than its road window allows for" in st.reason and "physics.road_window" in st.reason
