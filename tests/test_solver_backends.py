"""The conic data solved by Clarabel (the default) and by CVXOPT agree, and both designs verify (#16)."""
import dataclasses

import numpy as np
import pytest

from suspension_sim.design import build_design
from suspension_sim import resources
from suspension_sim.spec import load_spec
from suspension_sim.synthesis import conic, h2, sof
from suspension_sim.verification import verify_state_feedback

pytest.importorskip("cvxopt")   # in the [test] extra; skipped only where it is not installed
from suspension_sim.synthesis import cvxopt_backend  # noqa: E402


def spec(name, **changes):
    s = load_spec(resources.folder("controllers") / f"{name}.toml")
    return dataclasses.replace(s, **changes) if changes else s


def test_layout_maps_clarabel_triangles_to_full_blocks_and_back():
    import clarabel

    rng = np.random.default_rng(3)
    M = rng.standard_normal((4, 4))
    M = M + M.T
    v = np.concatenate([[1.5, -2.0], conic.svec(M)])
    layout = cvxopt_backend.ConeRows([clarabel.NonnegativeConeT(2), clarabel.PSDTriangleConeT(4)])
    full = v[layout.g_rows] * layout.g_weight          # what CVXOPT sees
    assert layout.dims == {"l": 2, "q": [], "s": [4]}
    np.testing.assert_array_equal(full[:2], [1.5, -2.0])
    np.testing.assert_allclose(full[2:].reshape(4, 4, order="F"), M, rtol=1e-15)
    np.testing.assert_allclose(layout.to_clarabel(full), v, rtol=1e-15)


def test_small_sdp_matches_its_closed_form():
    """max t s.t. [[1, t], [t, 1]] >= 0 and t <= 0.5 + u, u <= 0.25: t = 0.75 (both backends)."""
    p = conic.LMIProgram()
    t, u = p.scalar(), p.scalar()
    p.psd(conic.bmat([[np.ones((1, 1)), t], [t, np.ones((1, 1))]]))
    p.nonneg(conic.bmat([[0.5 + u - t], [0.25 - u]]))
    p.maximize(t)
    for backend in conic.BACKENDS:
        with conic.using(backend):
            sol = conic.solve_data(*p.data())
        assert sol.status == "Solved"
        assert t.value(sol.x)[0, 0] == pytest.approx(0.75, abs=1e-6)
        assert sol.objective == pytest.approx(-0.75, abs=1e-6)


def test_infeasible_program_is_certified_by_both():
    """t >= 1 and [[1 - t, 0], [0, 1]] >= 0 ... with a margin of 0.5 is infeasible."""
    p = conic.LMIProgram()
    t = p.scalar()
    p.nonneg(t - 1.0)
    p.psd(conic.bmat([[1.0 - t, np.zeros((1, 1))], [np.zeros((1, 1)), np.ones((1, 1))]]), margin=0.5)
    p.minimize(t)
    for backend in conic.BACKENDS:
        with conic.using(backend):
            assert conic.solve_data(*p.data()).status == "PrimalInfeasible"


def test_quarter_car_h2_guaranteed_cost_agrees_and_verifies():
    problem = build_design(spec("thesis_quarter_h2gc_20")).problem
    default = h2.guaranteed_cost(problem)
    with conic.using("cvxopt"):
        other = h2.guaranteed_cost(problem)
    assert round(default.bound, 4) == round(other.bound, 4) == 0.7945          # the thesis's value
    assert other.bound == pytest.approx(default.bound, rel=1e-6)              # 8e-9 seen
    for result in (default, other):
        report = verify_state_feedback(problem, result)
        assert report.passed, report.failures


@pytest.mark.slow
def test_full_car_h2_guaranteed_cost_agrees_and_verifies():
    problem = build_design(spec("thesis_full_h2gc_50")).problem
    default = h2.guaranteed_cost(problem)
    with conic.using("cvxopt"):
        other = h2.guaranteed_cost(problem)
    assert round(other.bound, 2) == 180.20
    assert other.bound == pytest.approx(default.bound, rel=1e-6)              # 2e-8 seen
    assert verify_state_feedback(problem, other).passed


def test_sof_theorem1_agrees_feasible_and_infeasible():
    s = spec("paper_bench_sof")
    problem = build_design(s).problem
    literal = sof.Theorem1(problem, s.sof)
    direct = sof.DirectTheorem1(problem, s.sof, literal)
    direct.solve(9e-4, 3.6e-3)                      # the scaling's reference (through cvxpy)
    points = [(9e-4, 3.6e-3), (5.885e-4, 3.782e-3), (7e-4, 3.2e-3), (3e-3, 8e-3)]
    for rho, eta in points:
        a = direct.solve(rho, eta)
        with conic.using("cvxopt"):
            b = direct.solve(rho, eta)
        assert a is not None and b is not None
        assert b[0] == pytest.approx(a[0], rel=1e-6)
        np.testing.assert_allclose(b[1], a[1], rtol=1e-3)
    assert round(direct.solve(5.885e-4, 3.782e-3)[0], 8) == 1.6123e-4
    before = direct.stats["cvxpy"]
    assert direct.solve(1.0, 1e-6) is None                # infeasible, certified by Clarabel ...
    with conic.using("cvxopt"):
        assert direct.solve(1.0, 1e-6) is None            # ... and by CVXOPT,
    assert direct.stats["cvxpy"] == before                # neither by falling back to cvxpy
