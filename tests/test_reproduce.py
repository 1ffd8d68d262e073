"""The reproduction table is itself a test.

Rows the issue says must reproduce are asserted to; rows known not to
reproduce are asserted to stay that way, with the evidence that they cannot.
"""
import pytest

from suspension_sim.reproduce import quarter_rows
from suspension_sim.sof_reproduce import paper_rows


@pytest.fixture(scope="module")
def quarter():
    return {r.item: r for r in quarter_rows(progress=lambda m: None)}


def test_quarter_h2_bounds_gains_and_tables_reproduce(quarter):
    must = [k for k in quarter if k.startswith(("LQR gain", "H2 guaranteed-cost bound", "H2 gain",
                                                "table 5.1", "table 5.2"))]
    assert len(must) == 2 + 2 + 1 + 2 * 2 * 9
    failing = [k for k in must if quarter[k].verdict != "reproduces"]
    assert not failing, failing


def test_quarter_bounds_exact_values(quarter):
    assert quarter["H2 guaranteed-cost bound ±20%"].ours == 0.7945
    assert quarter["H2 guaranteed-cost bound ±50%"].ours == 1.9208


def test_published_hinf_nominal_is_below_the_exact_optimum(quarter):
    row = quarter["table 5.3 Hinf nominal"]
    assert row.verdict == "does not reproduce"
    optimum = float(row.note.split("below ")[1])
    assert row.published < optimum          # 3.77 < 4.5358: no gain can do that
    assert row.ours >= optimum


def test_mixed_at_published_gamma_is_infeasible(quarter):
    assert quarter["mixed H2/Hinf bound (gamma = 6.9)"].ours == "infeasible"


def test_paper_beta_is_beaten_and_certified():
    rows = {r.item: r for r in paper_rows(progress=lambda m: None, tune=False)}
    beta = rows["beta at rho=9e-4, eta=3.6e-3"]
    assert beta.verdict == "beats published"
    assert beta.ours < beta.published
    assert rows["true worst-case cost of our K"].ours <= beta.ours
    assert rows["simulated peak |x1| of our K"].ours <= 0.035
