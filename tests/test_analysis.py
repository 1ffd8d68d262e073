"""Norm computations against independent references."""
import numpy as np
import pytest

from suspension_sim import analysis
from suspension_sim.lti import StateSpace


def _random_stable(rng, n=6, m=2, p=3, feedthrough=False):
    A = rng.normal(size=(n, n))
    A -= (np.linalg.eigvals(A).real.max() + 0.5) * np.eye(n)
    D = rng.normal(size=(p, m)) if feedthrough else np.zeros((p, m))
    return StateSpace(A, rng.normal(size=(n, m)), rng.normal(size=(p, n)), D)


@pytest.mark.parametrize("seed", range(5))
def test_h2_gramian_matches_python_control(seed):
    G = _random_stable(np.random.default_rng(seed))
    assert analysis.h2_norm(G) == pytest.approx(analysis.h2_norm_control(G), rel=1e-9)


@pytest.mark.parametrize("feedthrough", [False, True])
@pytest.mark.parametrize("seed", range(5))
def test_hinf_three_ways(seed, feedthrough):
    G = _random_stable(np.random.default_rng(seed), feedthrough=feedthrough)
    bis = analysis.hinf_norm(G, rtol=1e-9)
    sweep = analysis.hinf_norm_sweep(G)
    ctl = analysis.hinf_norm_control(G, tol=1e-10)
    assert sweep <= bis * (1 + 1e-9)
    assert bis == pytest.approx(sweep, rel=1e-6)
    assert bis == pytest.approx(ctl, rel=1e-6)


def test_first_order_hinf_known_value():
    # G(s) = 1/(s + 2): ||G||_inf = 1/2 at w = 0, ||G||_2 = 1/2.
    G = StateSpace.strictly_proper(np.array([[-2.0]]), np.array([[1.0]]), np.array([[1.0]]))
    assert analysis.hinf_norm(G) == pytest.approx(0.5, rel=1e-6)
    assert analysis.h2_norm(G) == pytest.approx(0.5, rel=1e-12)


def test_feedthrough_hinf_known_values():
    # G(s) = 2 + 1/(s + 1): |G| falls from 3 at w = 0 to 2 at infinity, so ||G||_inf = 3.
    G = StateSpace(np.array([[-1.0]]), np.array([[1.0]]), np.array([[1.0]]), np.array([[2.0]]))
    assert analysis.hinf_norm(G) == pytest.approx(3.0, rel=1e-6)
    # G(s) = 2 - 1/(s + 1) = (2s + 1)/(s + 1): 1 at w = 0, 2 at infinity, the supremum.
    G = StateSpace(np.array([[-1.0]]), np.array([[1.0]]), np.array([[-1.0]]), np.array([[2.0]]))
    assert analysis.hinf_norm(G) == pytest.approx(2.0, rel=1e-6)
    assert analysis.h2_norm(G) == float("inf")          # not strictly proper


def test_unstable_is_infinite():
    G = StateSpace.strictly_proper(np.array([[1.0]]), np.array([[1.0]]), np.array([[1.0]]))
    assert analysis.h2_norm(G) == float("inf")
    assert analysis.hinf_norm(G) == float("inf")
