"""Each synthesis method against an independent computation."""
import dataclasses

import control
import numpy as np
import pytest

from suspension_sim import analysis, resources
from suspension_sim.design import build_design, run_design
from suspension_sim.errors import InfeasibleDesign
from suspension_sim.spec import load_spec
from suspension_sim.synthesis import synthesize

CONTROLLERS = resources.folder("controllers")


def spec(name, **changes):
    s = load_spec(CONTROLLERS / f"{name}.toml")
    return dataclasses.replace(s, **changes) if changes else s


@pytest.fixture(scope="module")
def quarter_nominal():
    return build_design(spec("thesis_quarter_lqr")).problem


def method(name, base="thesis_quarter_lqr", **changes):
    """The spec ``base`` with ``design.method = name`` (the registry dispatches on it)."""
    return spec(base, method=name, **changes)


def test_lqr_matches_python_control(quarter_nominal):
    n = quarter_nominal.nominal
    K = synthesize(quarter_nominal, method("lqr")).K
    K_ctl, _, _ = control.lqr(n.A, n.B2, n.C.T @ n.C, n.D.T @ n.D, n.C.T @ n.D)
    np.testing.assert_allclose(K, -K_ctl, rtol=1e-8)


def test_riccati_equals_lmi_on_nominal_h2(quarter_nominal):
    riccati = synthesize(quarter_nominal, method("lqr"))
    lmi = synthesize(quarter_nominal, method("h2"))          # Thm 3.5.1
    assert lmi.bound == pytest.approx(riccati.bound, rel=1e-6)
    # The cost is flat (quadratic) at the optimum, so a solver gap of 1e-7 fixes the
    # gain only to ~sqrt(1e-7); its true closed-loop norm is what must match tightly.
    assert analysis.h2_norm(quarter_nominal.nominal.closed_loop(lmi.K)) == pytest.approx(riccati.bound, rel=1e-6)
    assert np.abs(lmi.K - riccati.K).max() <= 1e-3 * np.abs(riccati.K).max()


def test_hinf_lmi_equals_riccati_infimum():
    problem = build_design(spec("thesis_quarter_hinfgc_20", uncertainty={})).problem
    n = problem.nominal
    lmi = synthesize(problem, method("hinf"))                # Thm 3.6.2
    riccati = analysis.hinf_state_feedback_infimum(n.A, n.B1, n.B2, n.C, n.D, rtol=1e-8)
    assert lmi.bound == pytest.approx(riccati, rel=1e-5)
    assert analysis.hinf_norm(n.closed_loop(lmi.K)) <= lmi.bound * (1 + 1e-6)


@pytest.mark.parametrize("name", ["thesis_quarter_h2gc_20", "thesis_quarter_hinfgc_20"])
def test_guaranteed_cost_bounds_every_vertex_and_sample(name):
    art = run_design(spec(name))
    v = art.verification
    assert v.passed and v.stable_everywhere
    kind = art.norm
    assert max(x[kind] for x in v.vertex) <= art.bound * (1 + 1e-6)
    assert v.evidence["samples_max_h2"] < float("inf")


def test_mixed_meets_both_bounds():
    art = run_design(spec("thesis_quarter_mixed_20", gamma=10.0))
    worst_hinf = max(x["hinf"] for x in art.verification.vertex)
    worst_h2 = max(x["h2"] for x in art.verification.vertex)
    assert worst_hinf <= 10.0 * (1 + 1e-6)
    assert worst_h2 <= art.bound * (1 + 1e-6)


def test_mixed_below_guaranteed_hinf_is_infeasible():
    gc = run_design(spec("thesis_quarter_hinfgc_20"))
    with pytest.raises(InfeasibleDesign, match="infeasible"):
        run_design(spec("thesis_quarter_mixed_20", gamma=0.95 * gc.bound))


def test_full_car_solves_optimal_after_scaling():
    art = run_design(spec("thesis_full_h2gc_50"))
    assert art.solver["status"] == "optimal"
    assert art.verification.passed


def test_failed_actuator_without_coupling_is_infeasible():
    # With td failed, no passive damper and K_bt = 0, wheel td hangs on its tyre
    # spring alone: an undamped mode no gain reaches, so no strict LMI holds.
    with pytest.raises(InfeasibleDesign, match="infeasible"):
        run_design(spec("thesis_full_h2_td_failed"))


# -- the direct (hand-assembled conic data) paths against the literal cvxpy ones --

def test_conic_program_matches_cvxpy_on_a_small_lmi():
    import cvxpy as cp
    from suspension_sim.synthesis import conic

    rng = np.random.default_rng(0)
    n = 4
    A = rng.normal(size=(n, n)) - 3 * np.eye(n)
    Q = rng.normal(size=(n, n))
    Q = Q @ Q.T + np.eye(n)
    G = rng.normal(size=(n, 2))
    p = conic.LMIProgram()
    X, Y = p.symmetric(n), p.matrix(2, 3)
    p.psd(-(conic.He(A @ X) + Q), margin=1e-3)
    p.psd(conic.bmat([[X, G + X @ np.ones((n, 2))], [(G + X @ np.ones((n, 2))).T, 500 * np.eye(2)]]))
    p.nonneg(Y - 0.1)
    p.minimize((np.ones((1, n)) @ X @ np.ones((n, 1))) + (np.ones((1, 2)) @ Y @ np.ones((3, 1))) + X.trace())
    Ad, b, c, cones = p.data()
    sol = conic.solve_data(Ad, b, c, cones)

    Xc, Yc = cp.Variable((n, n), symmetric=True), cp.Variable((2, 3))
    W = G + Xc @ np.ones((n, 2))
    ref = cp.Problem(cp.Minimize(cp.sum(Xc) + cp.sum(Yc) + cp.trace(Xc)),
                     [-(A @ Xc + Xc @ A.T + Q) >> 1e-3 * np.eye(n), cp.bmat([[Xc, W], [W.T, 500 * np.eye(2)]]) >> 0,
                      Yc >= 0.1])
    ref.solve(solver=cp.CLARABEL)
    assert sol.status == "Solved" and ref.status == "optimal"
    assert sol.objective == pytest.approx(ref.value, rel=1e-6)
    np.testing.assert_allclose(X.value(sol.x), Xc.value, atol=1e-5)
    v = rng.normal(size=10)
    np.testing.assert_allclose(conic.svec(conic.smat(v, 4)), v)


@pytest.mark.parametrize("name", ["thesis_quarter_h2gc_20", "thesis_quarter_h2gc_50", "thesis_half_h2gc_20"])
def test_direct_h2_guaranteed_cost_matches_cvxpy(name):
    from suspension_sim.synthesis import h2

    problem = build_design(spec(name)).problem
    direct = h2.guaranteed_cost(problem)
    literal = h2.guaranteed_cost(problem, backend="cvxpy")
    assert direct.details["backend"] == "direct" and direct.solver.status == "optimal"
    assert direct.bound == pytest.approx(literal.bound, rel=1e-6)
    # The optimum is flat in K; the true worst-case norms of the two gains agree tightly.
    worst = [max(analysis.h2_norm(v.closed_loop(r.K)) for v in problem.vertices) for r in (direct, literal)]
    assert worst[0] == pytest.approx(worst[1], rel=1e-5)
    assert worst[0] <= direct.bound


@pytest.mark.slow
def test_direct_h2_full_car_matches_cvxpy():
    from suspension_sim.synthesis import h2

    problem = build_design(spec("thesis_full_h2gc_50")).problem
    direct = h2.guaranteed_cost(problem)
    literal = h2.guaranteed_cost(problem, backend="cvxpy")
    assert round(direct.bound, 2) == round(literal.bound, 2) == 180.20
    assert direct.bound == pytest.approx(literal.bound, rel=1e-5)   # 2e-6 seen: Clarabel's tolerance on Tr Z


def test_direct_sof_matches_cvxpy():
    from suspension_sim.synthesis import sof

    s = spec("paper_bench_sof")
    problem = build_design(s).problem
    literal = sof.Theorem1(problem, s.sof)
    direct = sof.DirectTheorem1(problem, s.sof, literal)
    # The first point solved is the reference of the scaling (it goes through cvxpy).
    near = [(9e-4, 3.6e-3), (5.885e-4, 3.782e-3), (7e-4, 3.2e-3)]
    rng = np.random.default_rng(7)
    far = [tuple(p) for p in rng.uniform(1e-6, 0.01, (4, 2))]
    betas = []
    for points, rtol in ((near, 1e-7), (far, 1e-5)):      # far from the reference: solver tolerance, unscaled
        for rho, eta in points:
            a, b = direct.solve(rho, eta), literal.solve(rho, eta)
            assert a is not None and b is not None
            assert a[0] == pytest.approx(b[0], rel=rtol)
            np.testing.assert_allclose(a[1], b[1], rtol=1e-3)
            betas.append(a[0])
    assert direct.stats["direct"] >= len(near) + len(far) - 1 and direct.stats["cvxpy"] == 1
    assert round(betas[0], 8) == 1.6671e-4 and round(betas[1], 8) == 1.6123e-4


@pytest.mark.slow
def test_tuned_sof_reaches_the_de_optimum_and_verifies():
    s = spec("paper_bench_sof")
    art = run_design(dataclasses.replace(s, sof=dataclasses.replace(s.sof, rho=None, eta=None)))
    d = art.details
    assert art.verification.passed and art.solver["status"] == "optimal"
    assert d["solves"] == 1010
    assert art.bound == pytest.approx(1.6123e-4, rel=1e-4)
    assert d["rho"] == pytest.approx(5.885e-4, rel=1e-2) and d["eta"] == pytest.approx(3.782e-3, rel=1e-2)
    # The search ran on the direct path; the design is the literal cvxpy solve at the point found.
    assert d["search"]["beta"] == pytest.approx(art.bound, rel=1e-6)
    assert d["search"]["direct"] >= 1000 and d["search"]["cvxpy"] <= 5


def test_every_spec_method_is_registered_once():
    from suspension_sim.spec import METHODS as SPEC_METHODS
    from suspension_sim.synthesis import METHODS

    assert tuple(METHODS) == SPEC_METHODS
    assert all(m.name == name for name, m in METHODS.items())
