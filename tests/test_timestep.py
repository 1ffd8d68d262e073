"""The physics step chosen per batch (#16): the criterion, the choice, where it is printed and logged,
and that replay pins the logged step.

The accuracy of the chosen step on the shipped scenarios is tests/test_accuracy.py's (at the step
asserted here to be the one chosen for them).
"""
from __future__ import annotations

import dataclasses
import glob
import json
import math
import tomllib
from pathlib import Path

import mujoco
import numpy as np
import pytest

from campaign_files import quarter_campaign
from scenario_files import artifact, quarter_step
from suspension_sim import campaign as cp
from suspension_sim import timestep
from suspension_sim.cli import main
from suspension_sim.errors import SuspensionSimError
from suspension_sim.log import read_log, record, write_recording
from suspension_sim.metrics import compute
from suspension_sim.model import PhysicsOptions, compile_model, probes
from suspension_sim.plants import nominal_values
from suspension_sim.replay import replay
from suspension_sim.resources import folder
from suspension_sim.scenario import build_run, load_scenario, parse_scenario, physics_step_for, scenario_points

M_S = nominal_values("thesis-quarter")["M_s"]


def passive_quarter(scale: float, timestep_: float | None = None, duration: float = 0.5) -> dict:
    """The passive quarter car on the 2 cm step at ``M_s x scale``, as scenario data."""
    data = {"model": {"name": "thesis-quarter", "variant": "passive", "parameters": {"M_s": M_S * scale}},
            "road": {"kind": "step", "amplitude": 0.02}, "controller": {"kind": "passive"},
            "timing": {"control_step": 1e-3, "duration": duration}}
    if timestep_ is not None:
        data["physics"] = {"timestep": timestep_}
    return data


# ---------------------------------------------------------------- the criterion

def _rk4_step(lam: complex, h: float) -> complex:
    """One classical RK4 step of x' = lam x from x = 1, stage by stage."""
    f = lambda x: lam * x   # noqa: E731
    k1 = f(1.0)
    k2 = f(1.0 + h / 2 * k1)
    k3 = f(1.0 + h / 2 * k2)
    k4 = f(1.0 + h * k3)
    return 1.0 + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


@pytest.mark.parametrize("lam", [-1.0, -6422.0, 330j, -33 + 68j, 2.0])
def test_the_amplification_is_one_rk4_step(lam):
    h = 3e-4
    assert timestep.rk4_amplification(np.array(lam * h)) == pytest.approx(_rk4_step(lam, h), rel=1e-14)


def test_rk4_stability_limits_on_the_axes_are_the_textbook_ones():
    """2.7853 on the negative real axis, 2 sqrt(2) on the imaginary one (Hairer & Wanner IV.2)."""
    assert timestep.stable_step(-1.0, "RK4") * timestep.MARGIN == pytest.approx(2.7853, abs=2e-4)
    assert timestep.stable_step(1j, "RK4") * timestep.MARGIN == pytest.approx(2 * math.sqrt(2), abs=2e-4)
    assert timestep.stable_step(0j, "RK4") == math.inf


def _mujoco_modes(cm) -> np.ndarray:
    """Eigenvalues of MuJoCo's own continuous dynamics at the equilibrium keyframe, the command held:
    ``d[q; v; act]/dt = [v; qacc; act_dot]`` by central differences of ``mj_forward`` (any integrator)."""
    m = cm.model
    base = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, base, cm.key)
    nv, na = m.nv, m.na
    n = 2 * nv + na

    def rate(dx):
        d = mujoco.MjData(m)
        mujoco.mj_resetDataKeyframe(m, d, cm.key)
        mujoco.mj_integratePos(m, d.qpos, dx[:nv], 1.0)
        d.qvel[:] += dx[nv:2 * nv]
        d.act[:] += dx[2 * nv:]
        mujoco.mj_forward(m, d)
        return np.r_[d.qvel, d.qacc, d.act_dot]

    eps = 1e-6
    A = np.column_stack([(rate(eps * e) - rate(-eps * e)) / (2 * eps) for e in np.eye(n)])
    return np.linalg.eigvals(A)


@pytest.mark.parametrize("name,passive,lag,scale", [
    ("thesis-quarter", True, None, 0.01), ("thesis-quarter", False, 0.005, 1.0),
    ("quanser-bench", False, None, 1.0), ("thesis-full", True, None, 1.0), ("thesis-half", False, 0.002, 1.0)])
def test_the_plant_modes_are_the_ones_mujoco_integrates(name, passive, lag, scale):
    """The criterion's eigenvalues are those of MuJoCo's own dynamics, linearized by finite differences:
    the fastest mode to 1e-6."""
    values = nominal_values(name)
    if name == "thesis-quarter":
        values = nominal_values(name, {"M_s": values["M_s"] * scale})
    cm = compile_model(name, values, PhysicsOptions(passive=passive, actuator_lag=lag))
    mj = _mujoco_modes(cm)
    ours = timestep.open_loop_eigenvalues(name, values, passive, lag)
    assert np.max(np.abs(mj)) == pytest.approx(np.max(np.abs(ours)), rel=1e-6)


# ---------------------------------------------------------------- the choice

def test_every_shipped_scenario_runs_at_its_models_measured_default():
    """The shipped scenarios' fastest modes (<= 128 rad/s) are far inside the margin: the automatic
    step is the measured default, 1 ms, at which test_accuracy holds every metric within 1e-4 (the ring
    tier's scenario: the ring's own default, 0.2 ms, which its mode needs)."""
    files = sorted(glob.glob(str(folder("scenarios") / "*.toml")))
    assert len(files) >= 9
    for f in files:
        s = load_scenario(f)
        assert s.automatic_step
        step = build_run(s).step
        want = timestep.default_step(s.model, s.physics.integrator, s.physics.tyre)
        assert (step.source, step.step) == ("automatic", want), f
        assert step.fastest < 130
        assert step.step == (1e-3 if s.physics.tyre == "point" else 2e-4) == want, f
        if s.physics.tyre == "point":
            assert want == timestep.DEFAULT_STEP[s.model]


def test_a_stiff_point_reduces_the_step_of_its_whole_batch():
    """The passive quarter car at M_s x0.05 (mode -1207 /s) and x0.01 (-6422 /s): 0.25 ms and 1/19 ms;
    a batch holding the nominal point and x0.01 runs both at 1/19 ms."""
    s = parse_scenario(passive_quarter(1.0))
    for scale, n in ((1.0, 1), (0.05, 4), (0.01, 19)):
        values = nominal_values("thesis-quarter", {"M_s": M_S * scale})
        step = build_run(s, [("p", values)]).step
        assert step.step == pytest.approx(1e-3 / n, rel=1e-12), scale
    both = build_run(s, [("nominal", s.nominal), ("x0.01", nominal_values("thesis-quarter", {"M_s": M_S * 0.01}))])
    assert both.step.step == pytest.approx(1e-3 / 19) and both.step.point == "x0.01" and both.step.reduced
    assert all(m.model.opt.timestep == both.step.step for m in both.models)


def test_the_step_stays_on_the_control_steps_ladder():
    data = passive_quarter(1.0)
    data["timing"] = {"control_step": 5e-4, "duration": 0.1}
    assert build_run(parse_scenario(data)).step.step == 5e-4            # below the default: n = 1
    data["timing"] = {"control_step": 2.5e-3, "duration": 0.1}
    assert build_run(parse_scenario(data)).step.step == pytest.approx(2.5e-3 / 3)   # <= 1 ms


def test_a_scenarios_own_step_is_honoured_as_is():
    s = parse_scenario(passive_quarter(0.01, timestep_=1e-3))
    r = build_run(s)
    assert not s.automatic_step and (r.step.source, r.step.step) == ("scenario", 1e-3)
    assert r.models[0].model.opt.timestep == 1e-3


@pytest.mark.parametrize("physics", [{"integrator": "Euler"}, {"tyre": "contact"}, {"tyre": "ring", "speed": 10.0}])
def test_other_integrators_and_tyre_tiers_keep_their_old_step(physics):
    """(The ring on a road that starts flat: its contact admits 12 contacts, stable past 0.2 ms under RK4;
    test_the_ring_under_implicitfast_gets_a_step_its_contact_is_stable_at has one that does not.)"""
    data = passive_quarter(1.0, duration=0.05)
    data["physics"] = physics
    data["road"]["time"] = 0.01
    s = parse_scenario(data)
    assert s.physics.timestep == physics_step_for(s, scenario_points(s)).step == timestep.OTHER_STEP == 2e-4


def test_an_actuator_lag_too_fast_for_any_ladder_step_is_one_error():
    data = passive_quarter(1.0)
    data["model"]["variant"] = "active"
    data["actuator"] = {"lag": 1e-9}
    with pytest.raises(SuspensionSimError, match="physics steps per control step") as info:
        build_run(parse_scenario(data))
    assert info.value.key == "physics.timestep"


def test_the_passive_quarter_car_at_a_hundredth_of_its_wheel_mass_stays_finite():
    """The case that kept 1 ms from being the default: it diverges at 1 and 0.5 ms; at the automatic
    step it is finite, and within 1e-4 of RK4 at 20 us (2e-7 measured)."""
    def run(step=None):
        s = parse_scenario(passive_quarter(0.01, step))
        r = build_run(s)
        tr = r.simulate()
        return r, compute(tr, [probes(m) for m in r.models])[0]

    for fixed in (1e-3, 5e-4):
        assert not run(fixed)[1].ok
    r, auto = run()
    assert auto.ok and r.step.step == pytest.approx(1e-3 / 19)
    _, ref = run(2e-5)
    for key in ("peak_body_acceleration", "rms_body_acceleration", "peak_travel", "peak_tyre_deflection"):
        assert abs(getattr(auto, key) - getattr(ref, key)) <= 1e-4 * abs(getattr(ref, key)), key


@pytest.mark.parametrize("name", ["quarter_beyond_polytope", "full_car_h2_vs_lqr", "bench_sof_derating"])
def test_the_shipped_campaigns_passive_batches_stay_finite_at_their_extreme_points(name):
    """Every point of each shipped campaign (its polytope, the enlarged vertices and each parameter far
    beyond) under the passive suspension: stable at the automatic step (the quarter car's batch is
    reduced to 0.25 ms by M_s x0.05)."""
    c = cp.load_campaign(folder("campaigns") / f"{name}.toml")
    job = next(j for j in cp.jobs(c) if j.controller == "passive")
    short = dict(job.data, timing={**job.data["timing"], "duration": 0.5})
    rows = cp.run_job(dataclasses.replace(job, data=short))
    assert rows and all(row["stable"] for row in rows), [r["point"] for r in rows if not r["stable"]]
    step = job.build().step
    assert step.step == (2.5e-4 if name == "quarter_beyond_polytope" else 1e-3)


# ---------------------------------------------------------------- printed, logged, replayed

def test_run_prints_the_step_and_why(tmp_path, capsys):
    path = tmp_path / "q.toml"
    path.write_text(quarter_step(artifact("thesis_quarter_lqr"), 0.05))
    assert main(["run", str(path), "-o", str(tmp_path / "q.mcap")]) == 0
    err = capsys.readouterr().err
    assert "physics 1 ms (automatic: the model's default; fastest mode" in err
    path.write_text(quarter_step(artifact("thesis_quarter_lqr"), 0.05, "[physics]\ntimestep = 5e-4"))
    assert main(["run", str(path), "-o", str(tmp_path / "q.mcap")]) == 0
    assert "physics 0.5 ms (physics.timestep, set by the scenario)" in capsys.readouterr().err


def _log(tmp_path: Path, pinned: float | None, with_choice: bool = True) -> Path:
    """The passive quarter car at M_s x0.05 (automatic: 0.25 ms) logged at ``pinned`` (as if chosen
    then), with or without the ``physics_step_choice`` record."""
    s = parse_scenario(passive_quarter(0.05, duration=0.2), name="stiff")
    r = build_run(s, physics_step=pinned)
    if not with_choice:
        r = dataclasses.replace(r, step=None)
    tr = r.simulate()
    return write_recording(tmp_path / "stiff.mcap", record(s, r, tr))


def test_the_log_records_the_step_and_why(tmp_path):
    log = read_log(_log(tmp_path, None))
    choice = json.loads(log.metadata["run"]["physics_step_choice"])
    assert choice["source"] == "automatic" and choice["step"] == 2.5e-4 == log.trajectories.physics_step
    assert "reduced from the default 1 ms" in choice["reason"]


@pytest.mark.parametrize("with_choice", [True, False])
def test_replay_uses_the_logged_step_not_a_new_choice(tmp_path, with_choice):
    """Logged at 0.2 ms (the pre-#16 default; with and without the new record) where the choice would
    now be 0.25 ms: the replay is bit-identical, so it ran at the logged step."""
    path = _log(tmp_path, 2e-4, with_choice)
    assert read_log(path).trajectories.physics_step == 2e-4
    res = replay(path)
    assert res.ok and res.identical, res.summary()
    # and the step matters: the automatic one gives other trajectories
    s = parse_scenario(passive_quarter(0.05, duration=0.2))
    again = build_run(s).simulate()
    assert not np.array_equal(again.x, read_log(path).trajectories.x)


def test_a_campaign_worst_log_runs_at_its_batchs_step():
    """A worst-run log re-simulates one point alone: it must run at the step its batch ran at (chosen
    from every point), and says so in its scenario."""
    text = quarter_campaign(["passive"], 0.1, "nominal = true\nvertices = false\n[points.beyond]\nM_s = [0.01]")
    c = cp.parse_campaign(tomllib.loads(text), name="tiny")
    j = cp.jobs(c)[0]
    nominal = next(i for i, p in enumerate(j.points) if p.kind == "nominal")
    data = cp.point_scenario(c, j, nominal)
    assert data["physics"]["timestep"] == pytest.approx(1e-3 / 19) == j.build().step.step


# ---------------------------------------------------------------- the ring tyre's contact

def _semi_implicit_euler_radius(w2: float, c: float, h: float) -> float:
    """Spectral radius of MuJoCo's Euler step (v += h a, then x += h v) on x'' + c x' + w2 x = 0, built by
    stepping the two unit states."""
    def step(x, v):
        v = v + h * (-w2 * x - c * v)
        return x + h * v, v
    M = np.array([step(1.0, 0.0), step(0.0, 1.0)]).T
    return float(np.max(np.abs(np.linalg.eigvals(M))))


@pytest.mark.parametrize("n", [1, 4, 16, 40])
def test_the_contact_step_is_the_integrators_stability_edge(n):
    """timestep.contact_step for a ring on n contacts (K_c = 100 K_p, 2 kg, 0.1 of critical each: the
    damping ratio 0.1 sqrt(n)): the semi-implicit Euler's map is stable just below it and not just above;
    RK4's amplification (stage by stage) is within 1 just below it on both roots, past 1 just above."""
    k_c, m_t = 100 * nominal_values("thesis-quarter")["K_p"], 2.0
    w2, c = n * k_c / m_t, n * 0.2 * math.sqrt(k_c / m_t)
    h = timestep.contact_step(w2, c, "implicitfast")
    assert h == timestep.contact_step(w2, c, "Euler") == timestep.contact_step(w2, c, "implicit")
    assert _semi_implicit_euler_radius(w2, c, h * (1 - 1e-6)) <= 1.0 + 1e-12
    assert _semi_implicit_euler_radius(w2, c, h * (1 + 1e-3)) > 1.0
    h = timestep.contact_step(w2, c, "RK4")
    roots = np.roots([1.0, c, w2]).astype(complex)
    assert max(abs(_rk4_step(lam, h * (1 - 1e-3))) for lam in roots) <= 1.0
    assert max(abs(_rk4_step(lam, h * (1 + 1e-3))) for lam in roots) > 1.0


def rough_ring(model: str, integrator: str, timestep_: float | None = None) -> dict:
    """The model on the ring tyre over an ISO 8608 class B road at 20 m/s for 1.5 s, its H2 gain, 1 ms control."""
    controller = {"thesis-quarter": "thesis_quarter_h2gc_20.json", "thesis-full": "thesis_full_h2gc_50.json"}[model]
    physics = {"tyre": "ring", "integrator": integrator}
    if timestep_ is not None:
        physics["timestep"] = timestep_
    return {"model": {"name": model}, "physics": physics,
            "road": {"kind": "iso8608", "class": "B", "speed": 20.0, "duration": 1.5},
            "controller": {"kind": "artifact", "path": str(folder("controllers") / controller)},
            "timing": {"control_step": 1e-3, "duration": 1.5}}


@pytest.mark.parametrize("model,contacts,n", [("thesis-quarter", 16, 9), ("thesis-full", 18, 10)])
def test_the_ring_under_implicitfast_gets_a_step_its_contact_is_stable_at(model, contacts, n):
    """Issue #17: the ring under implicitfast at 0.2 ms diverges on an ISO class B road at 20 m/s (the road
    starts 6-7 mm high, and the rings that deep in it: the quarter car's window guard stops it, the full
    car's states run past 100 at 42 ms).  The automatic
    step counts the contacts the run admits (tyres.ring_contacts: 16 and 18, the rings 9.7 and 10.9 mm deep
    at most) and takes the semi-implicit Euler's edge for them: 1/9 and 1/10 ms on the ladder, where the
    runs are ok.  (The rule is sufficient, not tight: on the quarter car 1/8 and 1/6 ms also ran,
    measured.)  RK4 keeps 0.2 ms: its edge for the same contacts is past it."""
    from suspension_sim import tyres
    s = parse_scenario(rough_ring(model, "implicitfast"))
    assert tyres.ring_contacts(s.physics, s.road, s.loop.duration, model) == contacts
    run = build_run(s)
    assert run.step.step == pytest.approx(1e-3 / n, rel=1e-12) and run.step.reduced
    assert not math.isnan(run.step.contact) and "contact mode" in run.step.describe()
    assert run.step.to_json()["contact"] == run.step.contact
    assert all(st.ok for st in run.simulate().status)
    at_02 = build_run(parse_scenario(rough_ring(model, "implicitfast", 2e-4))).simulate().status[0]
    # the quarter car's ring sinks past its window's guard, the full car's state runs away first
    assert not at_02.ok and ("deeper than its road window allows for" in at_02.reason or
                             at_02.reason.startswith("diverged"))
    rk4 = physics_step_for(parse_scenario(rough_ring(model, "RK4")), [("nominal", s.nominal)])
    assert rk4.step == 2e-4 and math.isnan(rk4.contact) and not rk4.reduced


def test_a_ring_that_starts_deep_in_a_step_gets_a_shorter_step_under_rk4_too():
    """A 2 cm step at t = 0 is under the ring's front half from the start: the run admits the ring 24 mm deep,
    24 contacts, whose mode (13.7e3 rad/s, damping 0.49 of critical) RK4 keeps stable up to 0.19 ms:
    1/6 ms on the ladder."""
    from suspension_sim import tyres
    data = passive_quarter(1.0, duration=0.05)
    data["physics"] = {"tyre": "ring", "speed": 10.0}
    s = parse_scenario(data)
    assert tyres.ring_contacts(s.physics, s.road, s.loop.duration, s.model) == 24
    step = physics_step_for(s, scenario_points(s))
    assert step.step == pytest.approx(1e-3 / 6, rel=1e-12) and step.contact == pytest.approx(13677.7, rel=1e-5)
