"""Polytopes over named parameters, against vertex lists and bounds written out by hand."""
import numpy as np
import pytest

from suspension_sim.errors import SuspensionSimError
from suspension_sim.plants import nominal_values
from suspension_sim.uncertainty import polytope

NOMINAL = nominal_values("thesis-quarter")        # M_s 28.58, M_c 288.9, K_p 155900


def test_relative_half_range_and_absolute_bounds():
    poly = polytope("thesis-quarter", NOMINAL, {"M_s": 0.2, "K_p": [1.0e5, 2.0e5]})
    assert poly.names == ("M_s", "K_p")
    assert poly.bounds["M_s"] == pytest.approx((28.58 * 0.8, 28.58 * 1.2), rel=1e-15)
    assert poly.bounds["K_p"] == (1.0e5, 2.0e5)
    assert poly.to_json() == {"M_s": [poly.bounds["M_s"][0], poly.bounds["M_s"][1]], "K_p": [1.0e5, 2.0e5]}
    assert poly.nominal == NOMINAL


def test_vertices_first_parameter_slowest_low_before_high():
    poly = polytope("thesis-quarter", NOMINAL, {"M_s": [20.0, 30.0], "M_c": [250.0, 300.0], "K_p": [1e5, 2e5]})
    corners = [(v["M_s"], v["M_c"], v["K_p"]) for v in poly.vertices()]
    assert corners == [(20.0, 250.0, 1e5), (20.0, 250.0, 2e5), (20.0, 300.0, 1e5), (20.0, 300.0, 2e5),
                       (30.0, 250.0, 1e5), (30.0, 250.0, 2e5), (30.0, 300.0, 1e5), (30.0, 300.0, 2e5)]
    for v in poly.vertices():                   # the other parameters stay nominal
        assert v["K_s"] == NOMINAL["K_s"] and v["C_s"] == NOMINAL["C_s"]


def test_no_uncertainty_is_the_nominal_point_alone():
    poly = polytope("thesis-quarter", NOMINAL, {})
    assert poly.bounds == {} and poly.vertices() == [NOMINAL] and poly.to_json() == {}


def test_samples_are_seeded_and_inside_the_box():
    poly = polytope("thesis-quarter", NOMINAL, {"M_s": 0.5, "K_p": 0.1})
    a, b, c = poly.samples(200, seed=3), poly.samples(200, seed=3), poly.samples(200, seed=4)
    assert a == b and a != c and len(a) == 200
    for name, (lo, hi) in poly.bounds.items():
        x = np.array([s[name] for s in a])
        assert lo <= x.min() and x.max() <= hi
        # 200 uniform draws cover the box: the extreme draws are within 5% of its ends
        assert x.min() - lo < 0.05 * (hi - lo) and hi - x.max() < 0.05 * (hi - lo)


@pytest.mark.parametrize("spec, key, words", [
    ({"M_x": 0.2}, "plant.uncertainty.M_x", "unknown parameter"),
    ({"M_s": [30.0, 20.0]}, "plant.uncertainty.M_s", "above high"),
    ({"M_s": [1.0, 2.0, 3.0]}, "plant.uncertainty.M_s", "half-range or [low, high]"),
    ({"M_s": 1.0}, "plant.uncertainty.M_s", "low vertex at 0"),
    ({"M_s": [-1.0, 2.0]}, "plant.uncertainty.M_s", "> 0"),
    ({"M_s": "a lot"}, "plant.uncertainty.M_s", "must be a number"),
])
def test_bad_bounds_are_one_line_errors_naming_the_key(spec, key, words):
    with pytest.raises(SuspensionSimError) as exc:
        polytope("thesis-quarter", NOMINAL, spec)
    assert exc.value.key == key and words in exc.value.message and "\n" not in exc.value.message
