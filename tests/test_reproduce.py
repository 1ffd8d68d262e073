"""The reproduction table is itself a test.

Rows the issue says must reproduce are asserted to; rows known not to
reproduce are asserted to stay that way, with the evidence that they cannot.
"""
import numpy as np
import pytest

from suspension_sim.comparison import (BEATS, DIFFERS, OURS_ONLY, REPRODUCES, WITHIN, Printed, compare_bound,
                                       compare_gain, decimals_of)
from suspension_sim.plants import build_plant
from suspension_sim.published import THESIS
from suspension_sim.reproduce import (Section, failure_rows, format_markdown, format_table, printed_full_gain,
                                      quarter_rows, quarter_rules)
from suspension_sim.sof_reproduce import paper_rows


@pytest.fixture(scope="module")
def quarter():
    return {r.item: r for r in quarter_rows(progress=lambda m: None)}


def test_quarter_h2_bounds_gains_and_tables_reproduce(quarter):
    must = [k for k in quarter if k.startswith(("H2 guaranteed-cost bound", "table 5.1", "table 5.2"))]
    assert len(must) == 2 + 2 * 2 * 9
    failing = [k for k in must if quarter[k].verdict != REPRODUCES]
    assert not failing, failing
    gains = [k for k in quarter if "gain" in k]
    assert len(gains) == 3 and all(quarter[k].verdict in (REPRODUCES, WITHIN) for k in gains)


def test_quarter_bounds_are_rounded_tables_cut(quarter):
    assert round(quarter["H2 guaranteed-cost bound ±20%"].ours, 4) == 0.7945
    assert round(quarter["H2 guaranteed-cost bound ±50%"].ours, 4) == 1.9208
    rules = quarter_rules(list(quarter.values()))
    assert "cutting matches 36/36" in rules[0] and "rounding matches 2/2" in rules[0]


def test_lqr_hinf_norms_within_the_seeds_own_spread(quarter):
    # 6.30835 against 6.32 (table 5.3) and 6.31 (5.4): the thesis prints this one norm both ways.
    assert quarter["table 5.3 LQR Hinf nominal"].verdict == WITHIN
    assert quarter["table 5.4 LQR Hinf nominal"].verdict == WITHIN
    assert abs(quarter["table 5.3 LQR Hinf nominal"].ours - 6.30835) < 1e-5


def test_published_hinf_nominal_is_below_the_exact_optimum(quarter):
    row = quarter["table 5.3 Hinf nominal"]
    assert row.verdict == DIFFERS
    optimum = float(row.note.split("below ")[1].split(";")[0])
    assert row.published < optimum          # 3.77 < 4.5358: no gain can do that
    assert row.ours >= optimum


def test_mixed_at_published_gamma_is_infeasible(quarter):
    assert quarter["mixed H2/Hinf bound (gamma = 6.9)"].ours == "infeasible"


def test_paper_beta_is_beaten_and_certified():
    rows = {r.item: r for r in paper_rows(progress=lambda m: None, tune=False)}
    beta = rows["beta at rho=9e-4, eta=3.6e-3"]
    assert beta.verdict == BEATS and beta.ours < beta.published
    assert rows["true worst-case cost of our K"].ours <= beta.ours
    assert rows["simulated peak |x1| of our K"].ours <= 0.035
    assert rows["K (u = K y)"].published == "[-2500.80 -87.57]"        # the paper's u = -K y, in ours


def test_printed_categories_on_known_numbers():
    cut = Printed("cut", 2, tolerance=0.02)
    assert cut.verdict(0.57933, 0.57) == REPRODUCES             # cut, not rounded
    assert cut.verdict(6.30835, 6.32) == WITHIN
    assert cut.verdict(6.3, 6.39) == DIFFERS
    assert Printed("round", 0).verdict(0.794469, 0.7945) == REPRODUCES
    assert decimals_of(62.15) == 2 and decimals_of(2.60) == 1 and decimals_of(2.3241e-4) == 8
    assert compare_bound("b", 31.23, 29.011, Printed("round", 0)).verdict == BEATS
    assert compare_bound("b", 6.39, 7.2448, Printed("round", 0)).verdict == DIFFERS
    assert compare_gain("K", [[-57234, 35355]], [[-57234.2, 35355.4]], 1.0).verdict == REPRODUCES
    assert compare_gain("K", [[-57234, 35355]], [[-57240.0, 35355.0]], 1.0).verdict == WITHIN
    assert compare_gain("K", [[-2500.8, -87.57]], [[-2066.18, -77.62]], 0.01).verdict == DIFFERS


def test_td_failure_printed_h2_gain_leaves_the_td_wheel_on_the_imaginary_axis():
    """Independent check: eigenvalues of the printed gain's loop, with td's actuator column zero."""
    plant = build_plant("thesis-full", {"efficiency_td": 0.0})
    p = THESIS["full"]["h2_td_failed"]
    K = printed_full_gain(p["K"], p["scale"], p["sign"])
    eig = np.linalg.eigvals(plant.A + plant.B2 @ K)
    axis = eig[np.abs(eig.real) < 1e-9]
    assert len(axis) == 2 and np.allclose(np.abs(axis.imag), 70.31, atol=5e-3)
    assert np.sort(eig.real)[-3] < -5                               # every other mode decays
    eig_other_sign = np.linalg.eigvals(plant.A - plant.B2 @ K)
    assert eig_other_sign.real.max() > 70                          # so the print is u = K x
    rows = {r.item: r for r in failure_rows(progress=lambda m: None)}
    assert rows["H2 design with td failed (Thm 3.5.2, no uncertainty)"].ours == "infeasible"
    assert rows["printed td-failed H2 gain, td failed: closed loop"].ours.startswith("marginal: ±70.31j")
    assert rows["our LQR gain (thesis_full_lqr), td failed: closed loop"].verdict == DIFFERS
    # the printed gain in MuJoCo (an imported static LTI controller), beside our H2 GC and LQR
    printed = rows["MuJoCo, td failed, printed td-failed H2 gain (imported LTI)"]
    assert printed.published.startswith("stable") and printed.ours == "bounded over 3 s", printed
    assert "full_bump_td_failed_printed_h2.toml" in printed.note and "peak body acceleration" in printed.note
    assert "not proven stable" in printed.note
    assert {"MuJoCo, td failed, our H2 guaranteed cost ±50%", "MuJoCo, td failed, our LQR"} <= set(rows)
    lqr = rows["MuJoCo, td failed, our LQR"]
    assert lqr.published.startswith("unstable") and (lqr.verdict == DIFFERS) == (lqr.ours == "bounded over 3 s")


def test_the_printed_td_failed_gain_ships_as_a_static_lti_controller():
    """controllers/thesis_full_h2_td_failed_printed.npz is the thesis's printed gain (published.py), D only,
    measuring the states by name, u = K x in N; the shipped scenario runs it with td failed."""
    import tomllib
    from suspension_sim import imported, resources
    c = imported.load(resources.folder("controllers") / "thesis_full_h2_td_failed_printed.npz")
    p = THESIS["full"]["h2_td_failed"]
    assert np.array_equal(c.D, printed_full_gain(p["K"], p["scale"], p["sign"]))
    assert c.A.shape == (0, 0) and c.unit == "N" and c.sign == 1
    assert c.inputs == ("y_de", "y_dd", "y_te", "y_td", "y_c", "theta", "psi",
                        "dy_de", "dy_dd", "dy_te", "dy_td", "dy_c", "dtheta", "dpsi")
    assert c.outputs == ("de", "dd", "te", "td") and not c.D[3].any()     # td's row printed as zeros
    s = tomllib.loads((resources.folder("scenarios") / "full_bump_td_failed_printed_h2.toml").read_text())
    assert s["controller"] == {"kind": "lti", "path": "../controllers/thesis_full_h2_td_failed_printed.npz"}
    assert s["fault"] == [{"actuator": "td", "time": 0.0, "efficiency": 0.0}]


def test_table_text_is_aligned_and_markdown_has_every_row():
    rows = paper_rows(progress=lambda m: None, tune=False)
    sections = {"paper": Section(rows, ["a rule"])}
    text = format_table(sections)
    assert "== paper: 2 compared: 0 reproduces to the printed digits, 0 within the seed's tolerance, " \
           "1 beats the published bound, 1 does not reproduce; 4 ours only" in text
    lines = text.splitlines()
    header = next(line for line in lines if line.startswith("item "))
    column = header.index("verdict")
    for r in rows:                                                      # one verdict column
        line = next(line for line in lines if line.startswith(r.item + " "))
        assert line.index(r.verdict, column - 1) == column, line
    md = format_markdown(sections)
    assert md.count("\n| ") >= len(rows) + 2 and "| beta at rho=9e-4, eta=3.6e-3 |" in md
    assert all(r.verdict in (REPRODUCES, WITHIN, BEATS, DIFFERS, OURS_ONLY) for r in rows)
