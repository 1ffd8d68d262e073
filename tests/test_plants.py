"""Plants against the thesis's scalar equations of motion, written out term by term."""
import numpy as np
import pytest

from suspension_sim.plants import build_plant, nominal_values


def _rhs(plant, x, w, u):
    return plant.A @ x + plant.B1 @ w + plant.B2 @ u


@pytest.fixture
def rng():
    return np.random.default_rng(1)


def test_quarter_active_matches_4_4(rng):
    p = build_plant("thesis-quarter")
    v = p.parameters
    x, w, u = rng.normal(size=4), rng.normal(size=1), rng.normal(size=1)
    ys, yc, dys, dyc = x
    expected = [dys, dyc, -v["K_p"] / v["M_s"] * (ys - w[0]) - u[0] / v["M_s"], u[0] / v["M_c"]]
    np.testing.assert_allclose(_rhs(p, x, w, u), expected, rtol=1e-12)


def test_quarter_passive_matches_4_1(rng):
    p = build_plant("thesis-quarter", passive=True)
    v = p.parameters
    x, w = rng.normal(size=4), rng.normal(size=1)
    ys, yc, dys, dyc = x
    Ms, Mc, Ks, Cs, Kp = v["M_s"], v["M_c"], v["K_s"], v["C_s"], v["K_p"]
    expected = [dys, dyc,
                -Cs / Ms * (dys - dyc) - Ks / Ms * (ys - yc) - Kp / Ms * (ys - w[0]),
                Cs / Mc * (dys - dyc) + Ks / Mc * (ys - yc)]
    np.testing.assert_allclose(_rhs(p, x, w, np.zeros(1)), expected, rtol=1e-12)


def test_half_active_matches_4_13(rng):
    p = build_plant("thesis-half")
    v = p.parameters
    x, w, u = rng.normal(size=8), rng.normal(size=2), rng.normal(size=2)
    ysd, yst, yc, psi = x[:4]
    expected = list(x[4:]) + [
        -v["K_p"] / v["M_sd"] * (ysd - w[0]) - u[0] / v["M_sd"],
        -v["K_p"] / v["M_st"] * (yst - w[1]) - u[1] / v["M_st"],
        (u[0] + u[1]) / v["M_c"],
        -(v["l_d"] * u[0] - v["l_t"] * u[1]) / v["I_xx"],
    ]
    np.testing.assert_allclose(_rhs(p, x, w, u), expected, rtol=1e-12)


def test_half_passive_matches_4_6_to_4_9(rng):
    p = build_plant("thesis-half", passive=True)
    v = p.parameters
    x, w = rng.normal(size=8), rng.normal(size=2)
    ysd, yst, yc, psi, dysd, dyst, dyc, dpsi = x
    ld, lt, Kp = v["l_d"], v["l_t"], v["K_p"]
    fd = v["K_sd"] * (ysd - yc + ld * psi) + v["C_sd"] * (dysd - dyc + ld * dpsi)
    ft = v["K_st"] * (yst - yc - lt * psi) + v["C_st"] * (dyst - dyc - lt * dpsi)
    expected = [dysd, dyst, dyc, dpsi,
                (-fd - Kp * (ysd - w[0])) / v["M_sd"], (-ft - Kp * (yst - w[1])) / v["M_st"],
                (fd + ft) / v["M_c"], (-ld * fd + lt * ft) / v["I_xx"]]
    np.testing.assert_allclose(_rhs(p, x, w, np.zeros(2)), expected, rtol=1e-12)


def _full_overrides():
    return {"K_bd": 3.0e4, "K_bt": 1.5e4}  # non-zero so the anti-roll terms are exercised


def test_full_active_matches_A45_to_A50(rng):
    p = build_plant("thesis-full", _full_overrides())
    v = p.parameters
    x, w, u = rng.normal(size=14), rng.normal(size=4), rng.normal(size=4)
    yde, ydd, yte, ytd, yc, th, psi = x[:7]
    bc, ld, lt, Kp = v["b_c"], v["l_d"], v["l_t"], v["K_p"]
    kbd, kbt = v["K_bd"] / (4 * bc ** 2), v["K_bt"] / (4 * bc ** 2)
    ude, udd, ute, utd = u
    expected = list(x[7:]) + [
        (Kp * (w[0] - yde) + kbd * (ydd - yde + 2 * bc * th) - ude) / v["M_de"],          # (A.45)
        (Kp * (w[1] - ydd) + kbd * (yde - ydd - 2 * bc * th) - udd) / v["M_dd"],          # (A.46)
        (Kp * (w[2] - yte) + kbt * (ytd - yte + 2 * bc * th) - ute) / v["M_te"],          # (A.47)
        (Kp * (w[3] - ytd) + kbt * (yte - ytd - 2 * bc * th) - utd) / v["M_td"],          # (A.48)
        (ude + udd + ute + utd) / v["M_c"],                                               # (A.49)
        (v["K_bd"] / (2 * bc) * (yde - ydd - 2 * bc * th) + v["K_bt"] / (2 * bc) * (yte - ytd - 2 * bc * th)
         + bc * (ude - udd + ute - utd)) / v["I_zz"],                                     # (A.50)
        (lt * (ute + utd) - ld * (ude + udd)) / v["I_xx"],                                # (A.51), corrected
    ]
    np.testing.assert_allclose(_rhs(p, x, w, u), expected, rtol=1e-10, atol=1e-9)


def test_full_passive_matches_A31_to_A37(rng):
    p = build_plant("thesis-full", _full_overrides(), passive=True)
    v = p.parameters
    x, w = rng.normal(size=14), rng.normal(size=4)
    yde, ydd, yte, ytd, yc, th, psi = x[:7]
    d = x[7:]
    bc, ld, lt, Kp = v["b_c"], v["l_d"], v["l_t"], v["K_p"]
    Ksd, Kst, Csd, Cst = v["K_sd"], v["K_st"], v["C_sd"], v["C_st"]
    kbd, kbt = v["K_bd"] / (4 * bc ** 2), v["K_bt"] / (4 * bc ** 2)
    # (A.33)-(A.34) with the damper term's sign corrected to y_c' - y_te' (see thesis_full.py).
    expected = list(d) + [
        (Kp * (w[0] - yde) + kbd * (ydd - yde + 2 * bc * th) + Ksd * (yc - yde + bc * th - ld * psi)
         + Csd * (d[4] - d[0] + bc * d[5] - ld * d[6])) / v["M_de"],
        (Kp * (w[1] - ydd) + kbd * (yde - ydd - 2 * bc * th) + Ksd * (yc - ydd - bc * th - ld * psi)
         + Csd * (d[4] - d[1] - bc * d[5] - ld * d[6])) / v["M_dd"],
        (Kp * (w[2] - yte) + kbt * (ytd - yte + 2 * bc * th) + Kst * (yc - yte + bc * th + lt * psi)
         + Cst * (d[4] - d[2] + bc * d[5] + lt * d[6])) / v["M_te"],
        (Kp * (w[3] - ytd) + kbt * (yte - ytd - 2 * bc * th) + Kst * (yc - ytd - bc * th + lt * psi)
         + Cst * (d[4] - d[3] - bc * d[5] + lt * d[6])) / v["M_td"],
        (Ksd * (yde + ydd - 2 * yc + 2 * ld * psi) + Kst * (yte + ytd - 2 * yc - 2 * lt * psi)
         + Csd * (d[0] + d[1] - 2 * d[4] + 2 * ld * d[6]) + Cst * (d[2] + d[3] - 2 * d[4] - 2 * lt * d[6])) / v["M_c"],
        (bc * Ksd * (yde - ydd - 2 * bc * th) + bc * Kst * (yte - ytd - 2 * bc * th)
         + v["K_bd"] / (2 * bc) * (yde - ydd - 2 * bc * th) + v["K_bt"] / (2 * bc) * (yte - ytd - 2 * bc * th)
         + bc * Csd * (d[0] - d[1] - 2 * bc * d[5]) + bc * Cst * (d[2] - d[3] - 2 * bc * d[5])) / v["I_zz"],
        (ld * Ksd * (2 * yc - yde - ydd - 2 * ld * psi) + lt * Kst * (yte + ytd - 2 * yc - 2 * lt * psi)
         + ld * Csd * (2 * d[4] - d[0] - d[1] - 2 * ld * d[6]) + lt * Cst * (d[2] + d[3] - 2 * d[4] - 2 * lt * d[6])) / v["I_xx"],
    ]
    np.testing.assert_allclose(_rhs(p, x, w, np.zeros(4)), expected, rtol=1e-10, atol=1e-9)


def test_quanser_matches_printed_38():
    p = build_plant("quanser-bench", {"M_s": 2.45})
    Ms, Mus, Bs, Bus, ks, kus = 2.45, 1.0, 7.5, 5.0, 900.0, 2500.0
    A = [[0, 1, 0, -1], [-ks / Ms, -Bs / Ms, 0, Bs / Ms], [0, 0, 0, 1],
         [ks / Mus, Bs / Mus, -kus / Mus, -(Bs + Bus) / Mus]]
    np.testing.assert_allclose(p.A, A, rtol=1e-14)
    np.testing.assert_allclose(p.B2.ravel(), [0, 1 / Ms, 0, -1 / Mus], rtol=1e-14)


def test_efficiency_scales_and_fails_columns():
    healthy = build_plant("thesis-full")
    derated = build_plant("thesis-full", {"actuator_efficiency": 0.5, "efficiency_td": 0.0})
    np.testing.assert_allclose(derated.B2[:, :3], 0.5 * healthy.B2[:, :3])
    assert not derated.B2[:, 3].any()
    np.testing.assert_array_equal(derated.A, healthy.A)


def test_step_change_of_variables_reproduces_5_15():
    p = build_plant("thesis-half")
    x0 = -p.road_offset @ np.array([1.0, 1.5])
    np.testing.assert_allclose(x0[:4], [-1, -1.5, -1.2037, -0.1852], atol=5e-5)


def test_nominal_quarter_car_values():
    p = build_plant("thesis-quarter")
    assert p.B1.shape == (4, 1) and p.B2.shape == (4, 1) and p.n_states == 4
    assert nominal_values("thesis-quarter")["M_c"] == 288.90
