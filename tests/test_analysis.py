"""Norm computations against independent references."""
import numpy as np
import pytest

from suspension_sim import analysis


def _random_stable(rng, n=6, m=2, p=3):
    A = rng.normal(size=(n, n))
    A -= (np.linalg.eigvals(A).real.max() + 0.5) * np.eye(n)
    return A, rng.normal(size=(n, m)), rng.normal(size=(p, n))


@pytest.mark.parametrize("seed", range(5))
def test_h2_gramian_matches_python_control(seed):
    A, B, C = _random_stable(np.random.default_rng(seed))
    assert analysis.h2_norm(A, B, C) == pytest.approx(analysis.h2_norm_control(A, B, C), rel=1e-9)


@pytest.mark.parametrize("seed", range(5))
def test_hinf_three_ways(seed):
    A, B, C = _random_stable(np.random.default_rng(seed))
    bis = analysis.hinf_norm_bisection(A, B, C, rtol=1e-9)
    sweep = analysis.hinf_norm_sweep(A, B, C)
    ctl = analysis.hinf_norm_control(A, B, C, tol=1e-10)
    assert sweep <= bis * (1 + 1e-9)
    assert bis == pytest.approx(sweep, rel=1e-6)
    assert bis == pytest.approx(ctl, rel=1e-6)


def test_first_order_hinf_known_value():
    # G(s) = 1/(s + 2): ||G||_inf = 1/2 at w = 0, ||G||_2 = 1/2.
    A, B, C = np.array([[-2.0]]), np.array([[1.0]]), np.array([[1.0]])
    assert analysis.hinf_norm_bisection(A, B, C) == pytest.approx(0.5, rel=1e-6)
    assert analysis.h2_norm(A, B, C) == pytest.approx(0.5, rel=1e-12)


def test_unstable_is_infinite():
    A, B, C = np.array([[1.0]]), np.array([[1.0]]), np.array([[1.0]])
    assert analysis.h2_norm(A, B, C) == float("inf")
    assert analysis.hinf_norm_bisection(A, B, C) == float("inf")
