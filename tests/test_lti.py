"""``lti``: ZOH and the state-space container against scipy and closed forms."""
import numpy as np
import pytest
import scipy.signal

from suspension_sim.lti import StateSpace, series, zoh


def test_zoh_matches_scipy_cont2discrete():
    rng = np.random.default_rng(0)
    A, B = rng.normal(size=(4, 4)), rng.normal(size=(4, 2))
    Ad, Bd = zoh(A, B, 0.01)
    ref = scipy.signal.cont2discrete((A, B, np.eye(4), np.zeros((4, 2))), 0.01, method="zoh")
    np.testing.assert_allclose(Ad, ref[0], rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(Bd, ref[1], rtol=1e-12, atol=1e-14)


def test_first_order_lag_frequency_and_step():
    G = StateSpace(np.array([[-2.0]]), np.array([[2.0]]), np.array([[1.0]]), np.array([[0.0]]))   # 2/(s+2)
    w = np.array([0.0, 1.0, 2.0, 100.0])
    np.testing.assert_allclose(G.freq(w)[:, 0, 0], 2 / (1j * w + 2), rtol=1e-14)
    t = np.linspace(0.0, 3.0, 301)
    np.testing.assert_allclose(G.step(t)[:, 0, 0], 1 - np.exp(-2 * t), atol=1e-13)


def test_series_is_the_product_of_transfer_functions():
    G1 = StateSpace(np.array([[-1.0]]), np.array([[1.0]]), np.array([[1.0]]), np.array([[0.5]]))
    G2 = StateSpace(np.array([[-3.0]]), np.array([[2.0]]), np.array([[1.0]]), np.array([[1.0]]))
    w = np.logspace(-2, 2, 9)
    np.testing.assert_allclose(series(G1, G2).freq(w), G2.freq(w) @ G1.freq(w), rtol=1e-13)


def test_step_of_a_static_gain_and_a_mimo_system():
    static = StateSpace(np.zeros((0, 0)), np.zeros((0, 2)), np.zeros((1, 0)), np.array([[1.0, -2.0]]))
    assert static.freq([0.0, 5.0]).shape == (2, 1, 2)
    np.testing.assert_array_equal(static.freq([3.0])[0], [[1.0, -2.0]])
    rng = np.random.default_rng(1)
    A = rng.normal(size=(3, 3)) - 3 * np.eye(3)
    G = StateSpace(A, rng.normal(size=(3, 2)), rng.normal(size=(2, 3)), rng.normal(size=(2, 2)))
    t = np.linspace(0.0, 2.0, 201)
    for j in range(2):
        _, y = scipy.signal.step((G.A, G.B[:, [j]], G.C, G.D[:, [j]]), T=t)
        np.testing.assert_allclose(G.step(t)[:, :, j], y, atol=1e-6)
