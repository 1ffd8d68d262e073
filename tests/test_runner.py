"""Physics validation of the closed loop: MuJoCo against the linear plants.

Where no nonlinearity is triggered, the MuJoCo loop must equal an LTI
simulation under the same zero-order hold; where one is, the response must
change, and only then.  Cost from simulation is checked against the
artifacts' guaranteed bounds, as in dm_control's ``suite/lqr_test.py``.
"""
from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from suspension_sim import model as mj
from suspension_sim.actuator import ActuatorSettings, Fault
from suspension_sim.artifact import load_artifact
from suspension_sim.controllers import DynamicFeedback, Passive, StateFeedback, from_artifact
from suspension_sim.design import build_design
from suspension_sim.linearity import linear_response
from suspension_sim.plants import nominal_values
from suspension_sim.config import Table
from suspension_sim.road import WheelGeometry, parse_road
from suspension_sim.runner import LoopSettings, _Gate, run_batch
from suspension_sim.spec import load_spec
from suspension_sim.errors import SuspensionSimError
from suspension_sim import compiled

# the compiled engine's cases skip where the C extension is not built (.ci/run requires it built)
COMPILED = pytest.param("compiled", marks=pytest.mark.skipif(bool(compiled.unavailable()),
                                                             reason=compiled.unavailable() or "built"))

ROOT = Path(__file__).resolve().parent.parent
DT = 1e-3


def artifact(name: str):
    return load_artifact(ROOT / "controllers" / f"{name}.json")


def controller_for(a, cm):
    return from_artifact(a, cm.name, cm.states, cm.actuators)


def step_heights(n_w: int, N: int, amplitude) -> np.ndarray:
    return np.tile(np.atleast_1d(amplitude), (N + 1, 1)).astype(float) * np.ones((N + 1, n_w))


def bump_heights(cm, N: int, amplitude: float, speed_kmh: float = 70.0) -> np.ndarray:
    """The thesis's bump (left side) under each wheel, from the road module."""
    p = mj.probes(cm)
    table = Table({"kind": "bump", "amplitude": amplitude, "speed_kmh": speed_kmh, "start": 0.2}, "road", None)
    road = parse_road(table, WheelGeometry(p.wheel_x, p.wheel_y, p.names), ROOT)
    return road.heights(np.arange(N + 1) * DT)


def rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.abs(a - b).max() / np.abs(b).max())


LINEAR_CASES = {
    "thesis-quarter": ("thesis_quarter_lqr", "step", 1e-3),
    "thesis-half": ("thesis_half_h2gc_20", "step", (1e-3, 1.5e-3)),
    "thesis-full": ("thesis_full_h2gc_50", "bump", 1e-3),
    "quanser-bench": ("paper_bench_sof", "step", 1e-3),
}


def linear_case(name: str, integrator: str = "RK4", timestep: float = 2e-4, duration: float = 1.0,
                scale: float = 1.0, **options):
    art, road, amp = LINEAR_CASES[name]
    cm = mj.compile_model(name, options=mj.PhysicsOptions(integrator=integrator, timestep=timestep, **options))
    N = int(round(duration / DT))
    amp = np.asarray(amp) * scale
    heights = bump_heights(cm, N, float(amp)) if road == "bump" else step_heights(len(cm.disturbances), N, amp)
    if name == "quanser-bench":   # its road stage ramps (velocity input) over the first control step
        heights[0] = 0.0
    ctl = controller_for(artifact(art), cm)
    tr = run_batch([cm], heights, ctl, LoopSettings(duration=duration, control_step=DT))
    x_lin, u_lin = linear_response(cm, ctl, heights, DT)
    return cm, tr, x_lin, u_lin


@pytest.mark.parametrize("name", list(LINEAR_CASES))
def test_linear_regime_rk4_equals_lti_closed_loop(name):
    cm, tr, x_lin, u_lin = linear_case(name)
    assert tr.status[0].ok
    assert rel(tr.x[0], x_lin) <= 1e-5
    assert rel(tr.command[0], u_lin) <= 1e-5
    # nonlinearities were on and not triggered
    p = mj.probes(cm)
    assert (tr.tyre_force[0] > 0).all()
    assert np.abs(tr.qpos[0][:, list(p.travel_qpos)]).max() < p.travel_limit


@pytest.mark.parametrize("integrator", ["implicitfast", "Euler"])
def test_first_order_integrators_converge_at_first_order(integrator):
    errors = [rel(tr.x[0], x_lin) for _, tr, x_lin, _ in
              (linear_case("thesis-quarter", integrator, h, duration=0.5) for h in (1e-3, 1e-4))]
    assert errors[0] > 1e-4            # visibly worse than RK4 ...
    assert 5 < errors[0] / errors[1] < 20   # ... and first order in the step
    _, tr, x_lin, _ = linear_case("thesis-quarter", "RK4", 1e-3, duration=0.5)
    assert rel(tr.x[0], x_lin) < errors[1] / 100


def _step_costs(a, design, dt: float) -> np.ndarray:
    amp, duration = 1e-3, 3.0
    opts = mj.PhysicsOptions(timestep=min(dt, 2e-4))
    models = [mj.compile_model("thesis-quarter", v, opts) for v in a.vertices]
    N = int(round(duration / dt))
    ctl = controller_for(a, models[0])
    tr = run_batch(models, step_heights(1, N, amp), ctl, LoopSettings(duration=duration, control_step=dt))
    E = np.array(a.change_of_variables)
    costs = []
    for i, system in enumerate(design.problem.vertices):
        x_hat = tr.x[i][:-1] - tr.road @ E.T
        z = x_hat @ system.C.T + tr.command[i] @ system.D.T
        costs.append(np.sqrt(np.sum(z ** 2) * dt) / amp)
    return np.array(costs)


def test_step_cost_converges_to_vertex_norm_and_stays_below_bound():
    """Thesis quarter car, H2 guaranteed cost ±20%: a road step of amplitude a at every vertex.

    With the change of variables the step is the initial condition ``x_hat(0) = -E a``, so
    ``sqrt(int z'z dt) / a`` is that vertex's H2 norm in continuous time; the sampled loop
    approaches it at first order in the control step, and stays below the bound.
    """
    a = artifact("thesis_quarter_h2gc_20")
    design = build_design(load_spec(ROOT / "controllers" / "thesis_quarter_h2gc_20.toml"))
    norms = np.array(a.vertex_norms)
    errors = []
    for dt in (1e-3, 1e-4):
        costs = _step_costs(a, design, dt)
        assert np.all(costs <= a.bound)
        errors.append(np.abs(costs / norms - 1).max())
    assert errors[1] < 2e-3
    assert 5 < errors[0] / errors[1] < 20


def test_sof_output_energy_from_every_initial_vertex_below_beta():
    """Paper, Theorem 1: from every vertex of the initial-condition box, at every plant vertex,
    the MuJoCo output energy is below beta (a batch of 64 simulations)."""
    a = artifact("paper_bench_sof")
    box = np.array([0.02, 0.15, 0.02, 0.15])
    signs = np.array(np.meshgrid(*[[-1, 1]] * 4, indexing="ij")).reshape(4, -1).T
    opts = mj.PhysicsOptions(unilateral_tyre=False, travel_limits=False)
    models, s0 = [], []
    for v in a.vertices:
        cm = mj.compile_model("quanser-bench", v, opts)
        n = 2 * cm.model.nv
        for sgn in signs:
            models.append(cm)
            s0.append(np.r_[np.linalg.solve(cm.T[:, :n], sgn * box), np.zeros(cm.model.na)])
    duration = 4.0
    N = int(round(duration / DT))
    ctl = controller_for(a, models[0])
    tr = run_batch(models, np.zeros((N + 1, 1)), ctl, LoopSettings(duration=duration, control_step=DT),
                   initial_state=np.array(s0))
    z = tr.x[:, :, [0, 2]]             # z = (x1, x3), R = I
    energy = np.sum(z[:, :-1] ** 2, axis=(1, 2)) * DT
    assert all(st.ok for st in tr.status)
    assert energy.max() <= a.bound
    assert energy.max() >= 0.3 * a.bound     # the bound is not vacuous
    peak = np.abs(tr.x[:, :, 0]).max()
    assert peak <= a.spec["design"]["peak"]["x1"]


def _pair(name, options_on, options_off, heights_fn, ctl_name, duration=1.0):
    runs = []
    for opts in (options_on, options_off):
        cm = mj.compile_model(name, options=opts)
        N = int(round(duration / DT))
        ctl = controller_for(artifact(ctl_name), cm)
        runs.append((cm, run_batch([cm], heights_fn(cm, N), ctl, LoopSettings(duration=duration, control_step=DT))))
    return runs


def test_lift_off_gives_exactly_zero_tyre_force_and_only_when_triggered():
    on, off = mj.PhysicsOptions(), mj.PhysicsOptions(unilateral_tyre=False)
    (_, big_on), (_, big_off) = _pair("thesis-quarter", on, off, lambda cm, N: bump_heights(cm, N, 0.10),
                                      "thesis_quarter_lqr")
    lifted = big_off.tyre_force[0] < 0
    assert lifted.any()
    assert (big_on.tyre_force[0] >= 0).all() and (big_on.tyre_force[0] == 0).any()
    assert rel(big_on.x[0], big_off.x[0]) > 1e-2
    (_, small_on), (_, small_off) = _pair("thesis-quarter", on, off, lambda cm, N: bump_heights(cm, N, 0.01),
                                          "thesis_quarter_lqr")
    assert (small_on.tyre_force[0] > 0).all()
    np.testing.assert_array_equal(small_on.x[0], small_off.x[0])


def test_bump_stops_change_the_response_only_beyond_the_stop():
    on = mj.PhysicsOptions(travel_limit=0.015)
    off = mj.PhysicsOptions(travel_limits=False)
    step = lambda a: (lambda cm, N: step_heights(1, N, a))
    (cm, big_on), (_, big_off) = _pair("thesis-quarter", on, off, step(0.02), "thesis_quarter_lqr")
    travel_off = np.abs(big_off.qpos[0][:, mj.probes(cm).travel_qpos[0]]).max()
    assert travel_off > 0.015
    assert rel(big_on.x[0], big_off.x[0]) > 1e-2
    (_, small_on), (_, small_off) = _pair("thesis-quarter", on, off, step(0.005), "thesis_quarter_lqr")
    np.testing.assert_array_equal(small_on.x[0], small_off.x[0])


def test_force_limit_saturates_only_when_reached():
    on = mj.PhysicsOptions(actuator_force_limit=4000.0)
    off = mj.PhysicsOptions()
    step = lambda a: (lambda cm, N: step_heights(1, N, a))
    (_, big_on), (_, big_off) = _pair("thesis-quarter", on, off, step(0.02), "thesis_quarter_lqr")
    assert np.abs(big_off.strut_force[0]).max() > 4000.0
    assert np.abs(big_on.strut_force[0]).max() == pytest.approx(4000.0)
    assert rel(big_on.x[0], big_off.x[0]) > 1e-3
    (_, small_on), (_, small_off) = _pair("thesis-quarter", on, off, step(0.002), "thesis_quarter_lqr")
    np.testing.assert_array_equal(small_on.x[0], small_off.x[0])


def test_rate_limit_acts_only_on_fast_commands():
    cm = mj.compile_model("thesis-quarter")
    ctl = controller_for(artifact("thesis_quarter_lqr"), cm)
    N = 1000
    settings = LoopSettings(duration=1.0, control_step=DT)
    limited = ActuatorSettings(rate_limit=1e5)
    free = run_batch([cm], step_heights(1, N, 0.02), ctl, settings)
    slow = run_batch([cm], step_heights(1, N, 0.02), ctl, settings, limited)
    assert np.abs(np.diff(free.command[0], axis=0)).max() > 1e5 * DT
    assert np.abs(np.diff(slow.ctrl[0], axis=0)).max() <= 1e5 * DT * (1 + 1e-12)
    assert slow.rate_limited[0].any()
    tiny_free = run_batch([cm], step_heights(1, N, 1e-5), ctl, settings)
    tiny_slow = run_batch([cm], step_heights(1, N, 1e-5), ctl, settings, limited)
    assert not tiny_slow.rate_limited[0].any()
    # the rate-limited run takes the general loop, the free one the folded fast loop: equal to round-off
    assert rel(tiny_slow.x[0], tiny_free.x[0]) < 1e-10   # ~1e-12 seen: ~1 N of command added to 2.8 kN of feedforward


def test_actuator_lag_is_first_order_in_mujoco():
    tau = 0.02
    cm = mj.compile_model("thesis-quarter", options=mj.PhysicsOptions(actuator_lag=tau, travel_limits=False))
    fault = ActuatorSettings(faults=(Fault("u", 0.1, 0.0, static=True),))   # command the strut to zero at 0.1 s
    tr = run_batch([cm], step_heights(1, 300, 0.0), Passive(1), LoopSettings(duration=0.3, control_step=DT),
                   fault)
    F0 = mj.probes(cm).strut_static[0]
    act = tr.act[0][:, -1]               # the strut's lag state, sampled at t_k
    after = tr.t >= 0.1
    # integration error over 200 ms of MuJoCo's RK4 on the activation: ~5e-7
    np.testing.assert_allclose(act[after], F0 * np.exp(-(tr.t[after] - 0.1) / tau), rtol=1e-6)
    np.testing.assert_array_equal(act[~after], F0)
    # The force MuJoCo reports is RK4's last-stage value, within a stage of gain * act(t_{k+1}).
    np.testing.assert_allclose(tr.strut_force[0][:, 0], act[1:], rtol=1e-4)


def test_derating_and_failure_from_their_time_on():
    cm = mj.compile_model("thesis-full")
    ctl = controller_for(artifact("thesis_full_h2gc_50"), cm)
    N = 500
    faults = ActuatorSettings(faults=(Fault("td", 0.2, 0.0), Fault("de", 0.3, 0.5)))
    tr = run_batch([cm], bump_heights(cm, N, 0.01), ctl, LoopSettings(duration=0.5, control_step=DT), faults)
    ff = cm.feedforward
    t = tr.t[:-1]
    dyn = tr.ctrl[0] - ff
    np.testing.assert_allclose(dyn[t < 0.2], tr.command[0][t < 0.2], atol=1e-9)
    np.testing.assert_array_equal(dyn[t >= 0.2, 3], 0.0)     # td failed: the static force only
    np.testing.assert_allclose(dyn[t >= 0.3, 0], 0.5 * tr.command[0][t >= 0.3, 0], atol=1e-9)
    np.testing.assert_allclose(dyn[(t >= 0.2), 1:3], tr.command[0][t >= 0.2, 1:3], atol=1e-9)


def test_large_angles_depart_from_the_linear_plant_at_second_order():
    """Full car, tyres bilateral and no stops: only the body's true rotations are nonlinear."""
    errors = []
    for scale in (1.0, 10.0, 50.0):
        _, tr, x_lin, _ = linear_case("thesis-full", unilateral_tyre=False, travel_limits=False, scale=scale)
        errors.append(rel(tr.x[0], x_lin))
    assert errors[0] < 1e-5
    assert errors[2] > 1e-4
    assert 3 < errors[2] / errors[1] < 8        # relative error grows in proportion to amplitude


@pytest.mark.parametrize("engine", [COMPILED, "batch"])
def test_divergent_simulation_is_stopped_and_the_others_go_on(engine):
    opts = mj.PhysicsOptions(unilateral_tyre=False, travel_limits=False, passive=True)
    stable = mj.compile_model("thesis-quarter", nominal_values("thesis-quarter", {"C_s": 6000.0}), opts)
    unstable = mj.compile_model("thesis-quarter", nominal_values("thesis-quarter", {"C_s": 500.0}), opts)
    K = np.array([[0.0, 0.0, 0.0, 3000.0]])    # negative absolute body damping
    N = 5000
    tr = run_batch([stable, unstable], step_heights(1, N, 0.01), StateFeedback(K, None),
                   LoopSettings(duration=5.0, control_step=DT), labels=["stable", "unstable"], engine=engine)
    assert tr.status[0].ok
    assert not tr.status[1].ok and "diverged" in tr.status[1].reason
    assert tr.status[1].stopped_at < 5.0
    assert np.isfinite(tr.x[0]).all()
    assert np.abs(tr.x[0][-1] - [0.01, 0.01, 0, 0]).max() < 1e-4   # the stable one settled


def test_dynamic_controller_state_runs_in_the_loop():
    """A low-passed skyhook with road feedthrough: xi' = a (v_body - xi) + r, u = -c xi - 100 y_c."""
    cm = mj.compile_model("thesis-quarter", options=mj.PhysicsOptions(passive=True))
    a, c = 30.0, 2000.0
    M = np.array([[0.0, 0.0, 0.0, 1.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0]])   # dy_c, y_c, r
    W = np.array([[0.0], [0.0], [1.0]])
    ctl = DynamicFeedback(Ac=np.array([[-a]]), Bc=np.array([[a, 0.0, 1.0]]), Cc=np.array([[-c]]),
                          Dc=np.array([[0.0, -100.0, 0.0]]), M=M, W=W)
    N = 1000
    heights = step_heights(1, N, 1e-3)
    tr = run_batch([cm], heights, ctl, LoopSettings(duration=1.0, control_step=DT))
    x_lin, u_lin = linear_response(cm, ctl, heights, DT)
    assert rel(tr.x[0], x_lin) <= 1e-5
    assert rel(tr.command[0], u_lin) <= 1e-5
    assert np.abs(u_lin).max() > 1.0      # the controller did act


def test_one_sample_delay_matches_the_delayed_linear_loop():
    cm = mj.compile_model("thesis-quarter")
    ctl = controller_for(artifact("thesis_quarter_h2gc_20"), cm)
    heights = step_heights(1, 1000, 1e-3)
    tr = run_batch([cm], heights, ctl, LoopSettings(duration=1.0, control_step=DT, delay=True))
    x_lin, u_lin = linear_response(cm, ctl, heights, DT, delay=True)
    x_now, _ = linear_response(cm, ctl, heights, DT)
    assert tr.command[0][0, 0] == 0.0          # nothing computed yet to apply
    assert rel(tr.x[0], x_lin) <= 1e-5
    assert rel(tr.command[0], u_lin) <= 1e-5
    assert rel(x_lin, x_now) > 1e-3            # and the delay matters


@pytest.mark.parametrize("engine", [COMPILED, "batch"])
def test_mujoco_warning_stops_the_simulation_even_without_runaway_check(tmp_path, monkeypatch, engine):
    monkeypatch.chdir(tmp_path)   # MuJoCo writes MUJOCO_LOG.TXT on a warning
    opts = mj.PhysicsOptions(unilateral_tyre=False, travel_limits=False, passive=True)
    stable = mj.compile_model("thesis-quarter", nominal_values("thesis-quarter", {"C_s": 6000.0}), opts)
    unstable = mj.compile_model("thesis-quarter", nominal_values("thesis-quarter", {"C_s": 500.0}), opts)
    K = np.array([[0.0, 0.0, 0.0, 3000.0]])
    tr = run_batch([stable, unstable], step_heights(1, 20000, 0.01), StateFeedback(K, None),
                   LoopSettings(duration=20.0, control_step=DT, runaway=np.inf, command_limit=np.inf),
                   engine=engine)
    assert tr.status[0].ok
    assert not tr.status[1].ok and "MuJoCo warning" in tr.status[1].reason


@pytest.mark.parametrize("delay,engine", [pytest.param(False, "compiled", marks=COMPILED.marks), (False, "batch"),
                                          (True, "batch")])
def test_ctrl_c_keeps_what_was_simulated(delay, engine):
    cm = mj.compile_model("thesis-quarter")
    ctl = controller_for(artifact("thesis_quarter_lqr"), cm)

    def interrupt(fraction):
        if fraction >= 0.5:
            raise KeyboardInterrupt

    tr = run_batch([cm, cm], step_heights(1, 1000, 1e-3), ctl,
                   LoopSettings(duration=1.0, control_step=DT, delay=delay), progress=interrupt, engine=engine)
    assert tr.interrupted
    assert all(not st.ok and st.reason == "interrupted" for st in tr.status)
    n = len(tr.t) - 1
    assert 450 <= n <= 550
    assert tr.x.shape[1] == n + 1 and tr.command.shape[1] == n and tr.strut_force.shape[1] == n
    x_lin, _ = linear_response(cm, ctl, step_heights(1, n, 1e-3), DT, delay=delay)
    assert rel(tr.x[0], x_lin) <= 1e-5


ENGINE_CASES = {   # model: artifact, a mass; each run with a derating, a failure and an initial offset
    "thesis-quarter": ("thesis_quarter_h2gc_20", "M_s"),
    "thesis-half": ("thesis_half_h2gc_20", "M_c"),
    "thesis-full": ("thesis_full_h2gc_50", "M_c"),
    "quanser-bench": ("paper_bench_sof", "M_s"),
}


@pytest.mark.parametrize("name", list(ENGINE_CASES))
@pytest.mark.skipif(bool(compiled.unavailable()), reason=compiled.unavailable() or "built")
def test_compiled_loop_equals_the_batch_loop(name):
    """The C loop and numpy between ``Batch.step`` calls run the same folded law on the same physics."""
    art, mass = ENGINE_CASES[name]
    nominal = mj.compile_model(name)
    heavy = mj.compile_model(name, nominal_values(name, {mass: 1.3 * nominal.values[mass]}))
    ctl = controller_for(artifact(art), nominal)
    first = nominal.actuators[0]
    faults = ActuatorSettings(faults=(Fault(actuator=first, time=0.2, efficiency=0.5),
                                      Fault(actuator=nominal.actuators[-1], time=0.35, efficiency=0.0)))
    s0 = np.zeros((2, nominal.model.nq + nominal.model.nv + nominal.model.na))
    s0[:, nominal.model.nq] = 0.05             # a first velocity
    N = 500
    heights = step_heights(len(nominal.disturbances), N, 2e-3)
    heights[0] = 0.0                           # the bench's road stage ramps over the first step
    settings = LoopSettings(duration=0.5, control_step=DT, noise=1e-4, seed=3, controller_start=0.05)
    fractions = {"compiled": [], "batch": []}
    runs = {engine: run_batch([nominal, heavy], heights, ctl, settings, faults, initial_state=s0,
                              progress=fractions[engine].append, engine=engine)
            for engine in ("compiled", "batch")}
    a, b = runs["compiled"], runs["batch"]
    assert a.status == b.status and all(st.ok for st in a.status)
    fields = ("x", "qpos", "qvel", "command", "ctrl", "strut_force", "tyre_force", "tyre_length") + \
        (("act",) if a.act.size else ())
    for field in fields:
        assert rel(getattr(a, field), getattr(b, field)) <= 1e-12, field
    assert rel(a.x[1], a.x[0]) > 1e-3          # the two parameter points differ
    assert fractions["compiled"][-1] == 1.0 and len(fractions["compiled"]) >= 10


def test_compiled_engine_refuses_a_law_it_cannot_fold():
    cm = mj.compile_model("thesis-quarter")
    ctl = controller_for(artifact("thesis_quarter_lqr"), cm)
    with pytest.raises(SuspensionSimError, match="compiled loop cannot run this"):
        run_batch([cm], step_heights(1, 10, 1e-3), ctl, LoopSettings(duration=0.01, control_step=DT, delay=True),
                  engine="compiled")



@pytest.mark.skipif(bool(compiled.unavailable()), reason=compiled.unavailable() or "built")
def test_engines_agree_on_bad_and_shared_initial_states(tmp_path, monkeypatch):
    """A NaN or huge initial velocity is checked, and reset by MuJoCo, as ``Batch.forward`` does; one
    initial row is every simulation's."""
    monkeypatch.chdir(tmp_path)   # MuJoCo writes MUJOCO_LOG.TXT on a warning
    cm = mj.compile_model("thesis-quarter")
    ctl = controller_for(artifact("thesis_quarter_lqr"), cm)
    settings = LoopSettings(duration=0.1, control_step=DT)
    heights = step_heights(1, 100, 1e-3)
    s0 = np.zeros((3, 4))
    s0[1, 2], s0[2, 3] = np.nan, 1e11
    runs = [run_batch([cm] * 3, heights, ctl, settings, initial_state=s0, engine=e) for e in ("compiled", "batch")]
    assert runs[0].status == runs[1].status and not runs[0].status[1].ok and not runs[0].status[2].ok
    for field in ("x", "command", "tyre_force"):
        np.testing.assert_array_equal(getattr(runs[0], field), getattr(runs[1], field))
    one = np.array([0.0, 0.0, 0.05, 0.0])
    shared = [run_batch([cm] * 2, heights, ctl, settings, initial_state=one, engine=e) for e in ("compiled", "batch")]
    for tr in shared:
        assert tr.qvel[0, 0, 0] == tr.qvel[1, 0, 0] == 0.05
    with pytest.raises(ValueError, match="initial_state must be"):
        run_batch([cm] * 3, heights, ctl, settings, initial_state=np.zeros((2, 4)))


@pytest.mark.parametrize("engine", [COMPILED, "batch"])
def test_a_run_of_no_control_step_reports_its_progress(engine):
    cm = mj.compile_model("thesis-quarter")
    seen = []
    tr = run_batch([cm], step_heights(1, 0, 0.0), controller_for(artifact("thesis_quarter_lqr"), cm),
                   LoopSettings(duration=0.0, control_step=DT), progress=seen.append, engine=engine)
    assert tr.x.shape == (1, 1, 4) and tr.status[0].ok
    assert seen == [1.0]   # done at once


@pytest.mark.parametrize("engine", [COMPILED, "batch"])
def test_progress_rises_in_steps_of_about_5_percent_to_the_end(engine):
    cm = mj.compile_model("thesis-quarter")
    seen = []
    run_batch([cm], step_heights(1, 45, 0.0), controller_for(artifact("thesis_quarter_lqr"), cm),
              LoopSettings(duration=45 * DT, control_step=DT), progress=seen.append, engine=engine)
    assert seen == [k / 45 for k in range(2, 45, 2)] + [1.0]   # every 45 // 20 = 2 samples, then the end


@pytest.mark.slow
@pytest.mark.parametrize("engine", [COMPILED, "batch"])
def test_a_long_calm_run_is_not_taken_for_a_reset(engine):
    """MuJoCo's clock is a running sum of the step; its rounding passes 1e-9 s at about 64 s with a
    0.1 ms step.  A car at rest for 70 s must stay ok."""
    opts = mj.PhysicsOptions(timestep=1e-4, integrator="Euler", passive=True)
    cm = mj.compile_model("thesis-quarter", options=opts)
    N = 7000
    tr = run_batch([cm], step_heights(1, N, 0.0), Passive(1), LoopSettings(duration=70.0, control_step=1e-2),
                   engine=engine)
    assert tr.status[0].ok, tr.status[0]
    assert np.abs(tr.x[0]).max() < 1e-9


def test_the_state_gate_bounds_what_T_reads_and_lets_no_nan_through():
    """The numpy loops' cheap test (``_Gate.states``) passes a state only where ``|x_i| <= runaway`` is
    certain; entries of ``s`` that ``T`` does not read (a rolling car's travel, its rings' spin) may grow
    without failing it (the full check every step cost the rolling ring 10% of its run), but a NaN or inf
    there still fails it.  T reads s_0 and s_1 here: ``max ||T_i||_1 = 2``, so the bound on ``||s_T||`` is 5."""
    T = np.zeros((2, 2, 4))
    T[:, 0, 0], T[:, 1, 1] = 1.0, 2.0
    sim = SimpleNamespace(T=T, physics_step=1e-3, time=np.zeros((2, 1)), nsim=2)
    gate = _Gate(sim, LoopSettings(duration=1.0, control_step=1e-3, runaway=10.0))
    s = np.zeros((2, 4))
    s[:, 2:] = 1e6             # unread: 1000 km of travel, as many radians of spin
    s[1, :2] = 3.0, 3.9        # ||s_T|| = 4.92 <= 5: |x| <= 7.8 certain
    assert gate.states(s, 0.0)
    s[1, :2] = 3.0, 4.1        # ||s_T|| = 5.08: |x_1| = 8.2 is within runaway, but not certainly: full check
    assert not gate.states(s, 0.0)
    s[1, :2] = 0.0
    for bad in (np.nan, np.inf, -np.inf):
        s[0, 3] = bad
        assert not gate.states(s, 0.0)
