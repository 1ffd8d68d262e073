"""Youla-parametrized dynamic output feedback (thesis §3.7, §5.5; issue #6).

Everything about the committed controller is recomputed here from the
artifact's realization and the plant, independently of the synthesis code:
the LFT, its eigenvalues, its H-infinity norm (dense sweep refined by local
maximization) and its step response (scipy.signal on a finer grid).
"""
from pathlib import Path

import numpy as np
import pytest
import scipy.optimize
import scipy.signal

from suspension_sim import model as mj
from suspension_sim.artifact import from_json, load_artifact
from suspension_sim.config import load_toml
from suspension_sim.controllers import DynamicFeedback, from_artifact
from suspension_sim.design import run_design
from suspension_sim.errors import InfeasibleDesign, SuspensionSimError
from suspension_sim.linearity import linear_response
from suspension_sim.plants import build_plant
from suspension_sim.runner import LoopSettings, run_batch
from suspension_sim.spec import parse_spec
from suspension_sim.synthesis import youla

ROOT = Path(__file__).resolve().parent.parent
SPEC = ROOT / "controllers" / "thesis_quarter_youla.toml"
ART = ROOT / "controllers" / "thesis_quarter_youla.json"
# The gridded bound is a lower bound on the true norm.  The design grid (400
# log points over 0.1..1e4 rad/s, refined by the exchange step on a 10x grid)
# leaves the committed design's peak within 1e-6 of the truth; 1e-4 allowed.
GRID_TOLERANCE = 1e-4


@pytest.fixture(scope="module")
def art():
    return load_artifact(ART)


def lft(art):
    """``(A, B, C, D)`` from the road step ``r`` to ``(y_s, y_c, u)``, and to ``z``."""
    p = build_plant("thesis-quarter")
    real = art.details["realization"]
    Ac, Bc, Cc, Dc = (np.array(real[k], float) for k in "ABCD")
    assert real["inputs"] == ["r", "y_c", "y_s"] and real["outputs"] == ["u"]
    M = np.array([[0.0, 0, 0, 0], [0, 1, 0, 0], [1, 0, 0, 0]])
    W = np.array([[1.0], [0], [0]])
    A = np.block([[p.A + p.B2 @ Dc @ M, p.B2 @ Cc], [Bc @ M, Ac]])
    B = np.vstack([p.B1 + p.B2 @ Dc @ W, Bc @ W])
    n = p.A.shape[0]
    C = np.vstack([np.eye(n + len(Ac))[:2], np.hstack([Dc @ M, Cc])])        # y_s, y_c, u
    D = np.vstack([np.zeros((2, 1)), Dc @ W])
    w = art.weights
    Zo = np.array([[0, -w["W1"], 0], [-w["W2"], w["W2"], 0], [0, 0, w["W3"]]])
    return (A, B, C, D), (A, B, Zo @ C, Zo @ D + np.array([[w["W1"]], [0], [0]]))


def sigma(sys, om):
    A, B, C, D = sys
    return np.linalg.norm(D + C @ np.linalg.solve(1j * om * np.eye(len(A)) - A, B))


def sweep_norm(sys, points=20000):
    om = np.logspace(-2, 5, points)
    vals = np.array([sigma(sys, x) for x in om])
    i = int(np.argmax(vals))
    lo, hi = np.log10(om[max(i - 1, 0)]), np.log10(om[min(i + 1, points - 1)])
    res = scipy.optimize.minimize_scalar(lambda x: -sigma(sys, 10 ** x), bounds=(lo, hi), method="bounded",
                                         options={"xatol": 1e-12})
    return max(vals.max(), -res.fun, np.linalg.norm(sys[3]))


# ---------------------------------------------------------------- the basis

def test_ritz_basis_is_stable_strictly_proper_and_right():
    a, N = 15.0, 5
    basis = youla.ritz_basis(a, N)
    om = np.array([0.0, 1.0, 15.0, 300.0])
    for i, Q in enumerate(basis, start=1):
        assert Q.A.shape == (i, i)
        assert np.all(np.linalg.eigvals(Q.A).real < 0)
        assert np.all(Q.D == 0)                                       # strictly proper
        expected = (a / (1j * om + a)) ** i
        assert np.allclose(Q.freq(om)[:, 0, 0], expected, rtol=1e-12, atol=1e-14)


@pytest.mark.parametrize("a, N, what", [(0.0, 5, "a > 0"), (-15.0, 5, "a > 0"), (15.0, 0, "N >= 1")])
def test_non_proper_basis_is_a_one_line_error(a, N, what):
    with pytest.raises(SuspensionSimError) as exc:
        youla.ritz_basis(a, N)
    assert what in str(exc.value) and "\n" not in str(exc.value)


# ---------------------------------------------------------------- the committed controller

def test_artifact_round_trips_and_matches_its_spec(art):
    assert from_json(art.to_json()) == art
    assert art.spec == load_toml(SPEC)
    assert art.method == "youla" and art.norm == "hinf" and art.verification.passed
    assert art.details["ritz"]["a"] == 15.0 and art.details["ritz"]["N"] == 5


def test_closed_loop_is_stable_and_tracks_statically(art):
    (A, B, C, D), _ = lft(art)
    assert np.linalg.eigvals(A).real.max() < -1.0
    dc = D - C @ np.linalg.solve(A, B)                       # (y_s, y_c, u) / r at s = 0
    assert np.allclose(dc[:, 0], [1.0, 1.0, 0.0], atol=1e-6)


def test_true_hinf_norm_is_at_least_the_gridded_bound_and_close(art):
    _, z = lft(art)
    true = sweep_norm(z)
    assert true >= art.bound * (1 - 1e-6)                    # the grid can only miss peaks
    assert true <= art.bound * (1 + GRID_TOLERANCE)
    assert abs(true - art.verification.evidence["hinf_true"]) <= 1e-6 * true   # Hamiltonian bisection agrees


def test_step_constraints_hold_on_a_finer_grid(art):
    (A, B, C, D), _ = lft(art)
    o = youla.options_from_spec(parse_spec(load_toml(SPEC), name="x"))
    t = np.linspace(0.0, o.horizon, 40 * (o.time_points - 1) + 1)     # 40x the design grid
    _, y = scipy.signal.step((A, B, C, D), T=t)
    y_c, u = y[:, 1], y[:, 2]
    assert (y_c - 1).max() <= o.tracking_limit * (1 + 1e-5)
    assert np.abs(y_c[t >= o.settle_time] - 1).max() <= o.tracking_limit * (1 + 1e-5)
    assert np.abs(u).max() <= o.force_limit * (1 + 1e-5)
    assert np.abs(u).max() >= 0.99 * o.force_limit                   # the force bound is active


def test_mujoco_loop_equals_the_linear_loop(art):
    cm = mj.compile_model("thesis-quarter")
    ctl = from_artifact(art, "thesis-quarter", cm.states, cm.actuators)
    assert isinstance(ctl, DynamicFeedback) and ctl.Ac.shape == (9, 9)
    dt, N, amp = 1e-3, 1000, 1e-3
    heights = np.full((N + 1, 1), amp)
    tr = run_batch([cm], heights, ctl, LoopSettings(duration=N * dt, control_step=dt))
    x, u = linear_response(cm, ctl, heights, dt)
    assert tr.status[0].ok
    assert np.abs(tr.x[0] - x).max() <= 1e-5 * np.abs(x).max()
    assert np.abs(tr.command[0] - u).max() <= 1e-5 * np.abs(u).max()
    assert np.abs(u).max() > 10.0                                      # it did push


# ---------------------------------------------------------------- cost against N

def test_cost_does_not_increase_with_N():
    plant = build_plant("thesis-quarter")
    free, bounded = [], []
    for N in range(1, 6):
        free.append(youla.synthesize(plant, youla.YoulaOptions(N=N, time_points=301)).gridded_bound)
        try:
            r = youla.synthesize(plant, youla.YoulaOptions(N=N, time_points=601, tracking_limit=0.2,
                                                           force_limit=1e5))
            bounded.append(r.gridded_bound)
        except InfeasibleDesign:
            bounded.append(np.inf)
    for costs in (free, bounded):
        assert all(b <= a * (1 + 1e-5) for a, b in zip(costs, costs[1:])), costs
    assert free[-1] < free[0] and np.isfinite(bounded[-1])


# ---------------------------------------------------------------- bad input

BASE = {"plant": {"model": "thesis-quarter"}, "design": {"method": "youla", "youla": {}}}


def spec_with(**youla_keys):
    data = {"plant": dict(BASE["plant"]), "design": {"method": "youla", "youla": dict(youla_keys)}}
    return data


@pytest.mark.parametrize("keys, key, words", [
    ({"a": -1.0}, "design.youla.a", "must be > 0, got -1"),
    ({"N": 0}, "design.youla.N", "must be >= 1, got 0"),
    ({"force_limit": -8e4}, "design.youla.force_limit", "must be > 0, got -80000"),
    ({"tracking_limit": 0.0}, "design.youla.tracking_limit", "> 0"),
    ({"settle_time": 5.0, "horizon": 3.0}, "design.youla.settle_time", "horizon"),
    ({"freq_range": [10.0, 1.0]}, "design.youla.freq_range", "low < high"),
    ({"bogus": 1}, "design.youla.bogus", "unknown key"),
    ({"weights": {"W4": 1.0}}, "design.youla.weights.W4", "unknown key"),
])
def test_bad_spec_is_a_one_line_error(keys, key, words):
    with pytest.raises(SuspensionSimError) as exc:
        parse_spec(spec_with(**keys), name="bad", file="bad.toml")
    assert exc.value.key == key and words in exc.value.message
    assert "\n" not in str(exc.value)


def test_youla_table_only_for_the_youla_method():
    data = {"plant": {"model": "thesis-quarter"}, "design": {"method": "lqr", "youla": {"a": 15.0}}}
    with pytest.raises(SuspensionSimError, match="only for method"):
        parse_spec(data)


def test_infeasible_constraints_name_the_design():
    spec = parse_spec(spec_with(tracking_limit=0.01, force_limit=1e3, time_points=301), name="too_tight",
                      file="too_tight.toml")
    with pytest.raises(InfeasibleDesign) as exc:
        run_design(spec)
    msg = str(exc.value)
    assert "too_tight" in msg and "infeasible" in msg and "\n" not in msg


# ---------------------------------------------------------------- figs. 5.58-5.64

def test_comparison_data_and_figures(tmp_path):
    from suspension_sim import youla_compare

    data = youla_compare.figure_data(points=601, n_freq=200)
    h = {k: d["hinf"] for k, d in data["designs"].items()}
    assert h["Youla"] < h["LQR"] < h["passive"]
    for d in data["designs"].values():
        assert abs(d["step_y_c"][-1] - 1) < 1e-2 and abs(d["step_workspace"][-1]) < 1e-2
    assert not np.any(data["designs"]["passive"]["step_force"])
    paths = youla_compare.write_figures(data, tmp_path)
    assert len(paths) == 7 and all(p.stat().st_size > 1000 for p in paths)
