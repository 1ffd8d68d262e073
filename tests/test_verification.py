"""``verification`` on small plants whose norms, costs and peaks are known in closed form."""
import subprocess
import sys

import numpy as np
import pytest
import scipy.optimize

from suspension_sim.spec import SofSpec
from suspension_sim.synthesis.problem import DesignProblem, GeneralizedPlant
from suspension_sim.synthesis.result import SynthesisResult
from suspension_sim.verification import (Verification, box_vertices, peak_output, verify_output_energy,
                                         verify_state_feedback, worst_cost)


def lag(a: float) -> GeneralizedPlant:
    """``x' = -a x + w + u``, ``z = x``: under ``u = k x`` the loop is ``1/(s + a - k)``."""
    one = np.ones((1, 1))
    return GeneralizedPlant(-a * one, one, one, one, np.zeros((1, 1)))


def problem(*vertices, nominal=None) -> DesignProblem:
    return DesignProblem("test", tuple(vertices), nominal or vertices[0])


def result(k: float, bound: float, norm: str = "h2", over_polytope: bool = True, **kw) -> SynthesisResult:
    return SynthesisResult(np.array([[k]]), bound, norm, over_polytope, None, **kw)


def test_norms_of_a_first_order_loop():
    # 1/(s + 2): H2 norm sqrt(1/(2*2)) = 1/2, H-infinity 1/2 at w = 0, pole at -2.
    v = verify_state_feedback(problem(lag(3.0)), result(1.0, 0.5 * (1 + 1e-9)))
    assert v.passed and v.stable_everywhere
    assert v.nominal["h2"] == pytest.approx(0.5, rel=1e-12)
    assert v.nominal["hinf"] == pytest.approx(0.5, rel=1e-6)
    assert v.worst_spectral_abscissa == pytest.approx(-2.0, rel=1e-12)
    assert v.bound_margin == pytest.approx(0.0, abs=1e-8)


def test_the_worst_vertex_sets_the_true_norm_and_a_low_bound_fails():
    # vertices 1/(s + 2) and 1/(s + 0.5): H2 norms 1/2 and 1; the bound 0.9 is broken by the second.
    p = problem(lag(3.0), lag(1.5), nominal=lag(3.0))
    v = verify_state_feedback(p, result(1.0, 0.9))
    assert not v.passed and v.worst_true_norm == pytest.approx(1.0, rel=1e-12)
    assert "exceeds the bound" in v.failures[0]
    assert [x["h2"] for x in v.vertex] == pytest.approx([0.5, 1.0], rel=1e-12)
    assert verify_state_feedback(p, result(1.0, 1.0 + 1e-6)).passed
    # a nominal-only bound is checked at nominal only
    assert verify_state_feedback(p, result(1.0, 0.5 + 1e-6, over_polytope=False)).passed


def test_instability_and_residuals_fail_with_the_numbers():
    v = verify_state_feedback(problem(lag(1.0)), result(2.0, 10.0))       # 1/(s - 1)
    assert not v.passed and not v.stable_everywhere
    assert "unstable at nominal (max Re = 1)" in v.failures[0]
    v = verify_state_feedback(problem(lag(3.0)), result(1.0, 1.0, residuals={"(3.88) vertex 1": -1e-3}))
    assert v.failures == ("LMI residual -0.001 below tolerance",)


def test_a_prescribed_hinf_bound_is_checked():
    v = verify_state_feedback(problem(lag(3.0)), result(1.0, 1.0, extra_bounds={"hinf": 0.4}))
    assert not v.passed and "prescribed 0.4" in v.failures[0]


def test_worst_cost_and_box_vertices():
    # x' = -a x, z = c x from x0: J = c^2 x0^2 / (2 a); the box's worst corner is |x0| = h.
    p = GeneralizedPlant(np.array([[-2.0]]), np.ones((1, 1)), np.ones((1, 1)), np.array([[3.0]]),
                         np.zeros((1, 1)), C1=np.ones((1, 1)))
    corners = box_vertices([0.5])
    assert [c.tolist() for c in corners] == [[-0.5], [0.5]]
    assert worst_cost(p, np.zeros((1, 1)), corners) == pytest.approx(9 * 0.25 / 4, rel=1e-12)
    assert worst_cost(p, np.array([[3.0]]), corners) == float("inf")          # pole at +1
    assert len(box_vertices([1.0, 2.0, 3.0])) == 8


def test_peak_output_of_a_damped_oscillator():
    # x1'' + 2 z x1' + x1 = 0 from (1, 0): x2 = -e^{-z t} sin(wd t) / wd, whose peak is found by scipy.
    z = 0.1
    wd = np.sqrt(1 - z ** 2)
    A = np.array([[0.0, 1.0], [-1.0, -2 * z]])
    p = GeneralizedPlant(A, np.zeros((2, 1)), np.zeros((2, 1)), np.eye(2), np.zeros((2, 1)), C1=np.eye(2))
    peak = peak_output(p, np.zeros((1, 2)), [np.array([1.0, 0.0])])
    x2 = lambda t: np.exp(-z * t) * np.sin(wd * t) / wd          # noqa: E731
    ref = -scipy.optimize.minimize_scalar(lambda t: -x2(t), bounds=(0.5, 2.5), method="bounded").fun
    assert peak[0] == pytest.approx(1.0, rel=1e-15)                # at t = 0
    assert peak[1] == pytest.approx(ref, rel=1e-6)


def test_output_energy_verification_against_beta_and_gamma():
    p = GeneralizedPlant(np.array([[-2.0]]), np.ones((1, 1)), np.ones((1, 1)), np.array([[3.0]]),
                         np.zeros((1, 1)), C1=np.ones((1, 1)))
    sof = SofSpec(rho=1.0, eta=1.0, initial_box=(0.5,), peak={"x": 0.5}, R=None, measured=("x",), controlled=("x",))
    J = 9 * 0.25 / 4
    ok = verify_output_energy(problem(p), result(0.0, J * (1 + 1e-9), "sof-cost", residuals={"X": 1.0}), sof)
    assert ok.passed and ok.evidence["peaks"]["x"] == pytest.approx(0.5, rel=1e-12)
    assert ok.vertex == ({"cost": pytest.approx(J, rel=1e-12)},)
    low = verify_output_energy(problem(p), result(0.0, 0.9 * J, "sof-cost", residuals={"X": 1.0}), sof)
    assert not low.passed and "exceeds beta" in low.failures[0]
    tight = SofSpec(1.0, 1.0, (0.5,), {"x": 0.4}, None, ("x",), ("x",))
    assert "simulated peak |x| 0.5 exceeds 0.4" in verify_output_energy(
        problem(p), result(0.0, J * 1.01, "sof-cost", residuals={"X": 1.0}), tight).failures[0]


def test_json_round_trip_and_flat_layout():
    v = verify_state_feedback(problem(lag(3.0), lag(1.5)), result(1.0, 2.0))
    body = v.to_json()
    assert body["passed"] and body["vertex"][1]["h2"] == pytest.approx(1.0)
    assert "hinf_methods_relative_difference" in body and "evidence" not in body
    assert Verification.from_json(body) == v
    with pytest.raises(ValueError, match="clash"):
        Verification(True, (), (), True, -1.0, 1.0, 0.0, 0.0, evidence={"passed": 1}).to_json()


def test_verification_and_artifacts_load_without_cvxpy():
    code = ("import sys; import suspension_sim.verification, suspension_sim.artifact, suspension_sim.synthesis; "
            "from suspension_sim.synthesis import SolveInfo; assert 'cvxpy' not in sys.modules, 'cvxpy loaded'")
    subprocess.run([sys.executable, "-c", code], check=True)


def test_shipped_artifacts_rewrite_byte_for_byte():
    """Loading an artifact and writing it again gives the same bytes (MCAP logs attach the re-written one)."""
    import json

    from suspension_sim import resources
    from suspension_sim.artifact import load_artifact

    paths = sorted(resources.folder("controllers").glob("*.json"))
    assert len(paths) >= 10
    for path in paths:
        assert json.dumps(load_artifact(path).to_json(), indent=1) + "\n" == path.read_text(), path.name
