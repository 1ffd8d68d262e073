"""Each synthesis method against an independent computation."""
import dataclasses

import control
import numpy as np
import pytest

from suspension_sim import analysis
from suspension_sim.design import build_design, run_design
from suspension_sim.errors import InfeasibleDesign
from suspension_sim.reproduce import CONTROLLERS
from suspension_sim.spec import load_spec
from suspension_sim.synthesis import synthesize


def spec(name, **changes):
    s = load_spec(CONTROLLERS / f"{name}.toml")
    return dataclasses.replace(s, **changes) if changes else s


@pytest.fixture(scope="module")
def quarter_nominal():
    return build_design(spec("thesis_quarter_lqr")).problem


def test_lqr_matches_python_control(quarter_nominal):
    n = quarter_nominal.nominal
    K = synthesize(quarter_nominal, "lqr").K
    K_ctl, _, _ = control.lqr(n.A, n.B2, n.C.T @ n.C, n.D.T @ n.D, n.C.T @ n.D)
    np.testing.assert_allclose(K, -K_ctl, rtol=1e-8)


def test_riccati_equals_lmi_on_nominal_h2(quarter_nominal):
    riccati = synthesize(quarter_nominal, "lqr")
    lmi = synthesize(quarter_nominal, "h2")          # Thm 3.5.1
    assert lmi.bound == pytest.approx(riccati.bound, rel=1e-6)
    # The cost is flat (quadratic) at the optimum, so a solver gap of 1e-7 fixes the
    # gain only to ~sqrt(1e-7); its true closed-loop norm is what must match tightly.
    A, B, C = quarter_nominal.nominal.closed_loop(lmi.K)
    assert analysis.h2_norm(A, B, C) == pytest.approx(riccati.bound, rel=1e-6)
    assert np.abs(lmi.K - riccati.K).max() <= 1e-3 * np.abs(riccati.K).max()


def test_hinf_lmi_equals_riccati_infimum():
    problem = build_design(spec("thesis_quarter_hinfgc_20", uncertainty={})).problem
    n = problem.nominal
    lmi = synthesize(problem, "hinf")                # Thm 3.6.2
    riccati = analysis.hinf_state_feedback_infimum(n.A, n.B1, n.B2, n.C, n.D, rtol=1e-8)
    assert lmi.bound == pytest.approx(riccati, rel=1e-5)
    A, B, C = n.closed_loop(lmi.K)
    assert analysis.hinf_norm_bisection(A, B, C) <= lmi.bound * (1 + 1e-6)


@pytest.mark.parametrize("name", ["thesis_quarter_h2gc_20", "thesis_quarter_hinfgc_20"])
def test_guaranteed_cost_bounds_every_vertex_and_sample(name):
    art = run_design(spec(name))
    v = art.verification
    assert v["passed"] and v["stable_everywhere"]
    kind = art.norm
    assert max(x[kind] for x in v["vertex"]) <= art.bound * (1 + 1e-6)
    assert v["samples_max_h2"] < float("inf")


def test_mixed_meets_both_bounds():
    art = run_design(spec("thesis_quarter_mixed_20", gamma=10.0))
    worst_hinf = max(x["hinf"] for x in art.verification["vertex"])
    worst_h2 = max(x["h2"] for x in art.verification["vertex"])
    assert worst_hinf <= 10.0 * (1 + 1e-6)
    assert worst_h2 <= art.bound * (1 + 1e-6)


def test_mixed_below_guaranteed_hinf_is_infeasible():
    gc = run_design(spec("thesis_quarter_hinfgc_20"))
    with pytest.raises(InfeasibleDesign, match="infeasible"):
        run_design(spec("thesis_quarter_mixed_20", gamma=0.95 * gc.bound))


def test_full_car_solves_optimal_after_scaling():
    art = run_design(spec("thesis_full_h2gc_50"))
    assert art.solver["status"] == "optimal"
    assert art.verification["passed"]


def test_failed_actuator_without_coupling_is_infeasible():
    # With td failed, no passive damper and K_bt = 0, wheel td hangs on its tyre
    # spring alone: an undamped mode no gain reaches, so no strict LMI holds.
    with pytest.raises(InfeasibleDesign, match="infeasible"):
        run_design(spec("thesis_full_h2_td_failed"))
