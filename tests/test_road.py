"""Road profiles against hand-computed references, and their bad input."""
import json

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.signal import welch

from suspension_sim.config import Table
from suspension_sim.errors import SuspensionSimError
from suspension_sim.road import WheelGeometry, iso8608_gd0, parse_road

BENCH = WheelGeometry((0.0,), (0.0,), ("",))
HALF = WheelGeometry((1.1, -1.6), (0.0, 0.0), ("d", "t"))
FULL = WheelGeometry((1.1, 1.1, -1.8, -1.8), (0.75, -0.75, 0.75, -0.75), ("de", "dd", "te", "td"))
V70 = 70 / 3.6


def road(data, wheels=FULL, base_dir="."):
    return parse_road(Table(data, "road", "scenario.toml"), wheels, base_dir)


def error(data, wheels=FULL, base_dir="."):
    with pytest.raises(SuspensionSimError) as info:
        road(data, wheels, base_dir)
    assert "\n" not in str(info.value)
    return info.value


# --- every kind --------------------------------------------------------------

ALL_KINDS = [
    ({"kind": "none"}, FULL),
    ({"kind": "step", "amplitude": [1.0, 1.5], "delay_rear": True, "speed": 10.0}, HALF),
    ({"kind": "square"}, BENCH),
    ({"kind": "bump", "amplitude": 0.05, "speed_kmh": 70}, FULL),
    ({"kind": "iso8608", "class": "B", "speed": 20.0, "duration": 5.0}, FULL),
]


@pytest.mark.parametrize("data, wheels", ALL_KINDS)
def test_shape_any_order_and_json_summary(data, wheels):
    r = road(data, wheels)
    t = np.array([3.0, -1.0, 0.25, 0.0, 7.5, 0.25])
    h = r.heights(t)
    assert h.shape == (len(t), wheels.n)
    np.testing.assert_array_equal(h[2], h[5])
    sorted_h = r.heights(np.sort(t))
    np.testing.assert_array_equal(sorted_h[np.argsort(np.argsort(t))], h)
    assert json.loads(json.dumps(r.describe()))["kind"] == data["kind"]


def test_none_is_zero():
    assert not road({"kind": "none"}).heights(np.linspace(0, 10, 101)).any()


# --- step --------------------------------------------------------------------


def test_step_per_wheel_with_rear_delay():
    r = road({"kind": "step", "amplitude": [1.0, 1.5], "time": 0.5, "delay_rear": True,
              "speed": 10.0}, HALF)
    rear = 0.5 + 2.7 / 10.0           # wheelbase l_d + l_t = 2.7 m at 10 m/s
    assert r.describe()["onset"] == pytest.approx([0.5, rear])
    eps = 1e-9
    h = r.heights(np.array([0.0, 0.5 - eps, 0.5 + eps, rear - eps, rear + eps, 100.0]))
    np.testing.assert_array_equal(h, [[0, 0], [0, 0], [1, 0], [1, 0], [1, 1.5], [1, 1.5]])


def test_step_scalar_amplitude_without_delay_is_simultaneous():
    h = road({"kind": "step", "amplitude": 0.03}).heights(np.array([-0.1, 0.0, 2.0]))
    np.testing.assert_array_equal(h, [[0] * 4, [0.03] * 4, [0.03] * 4])


def test_step_speed_kmh():
    r = road({"kind": "step", "amplitude": 1, "delay_rear": True, "speed_kmh": 36}, HALF)
    assert r.describe()["onset"] == pytest.approx([0.0, 0.27])


@pytest.mark.parametrize("data, key", [
    ({"amplitude": [1.0, 1.5, 2.0]}, "road.amplitude"),
    ({"amplitude": [1.0, "x"]}, "road.amplitude"),
    ({"amplitude": "big"}, "road.amplitude"),
    ({}, "road.amplitude"),
    ({"amplitude": 1.0, "delay_rear": True}, "road.speed"),
    ({"amplitude": 1.0, "delay_rear": True, "speed": -3.0}, "road.speed"),
    ({"amplitude": 1.0, "delay_rear": True, "speed": 3.0, "speed_kmh": 10.0}, "road.speed_kmh"),
    ({"amplitude": 1.0, "speed": 3.0}, "road.speed"),
])
def test_step_bad_input(data, key):
    assert error({"kind": "step", **data}, HALF).key == key


# --- square ------------------------------------------------------------------


def test_square_defaults_are_the_papers():
    d = road({"kind": "square"}, BENCH).describe()
    assert (d["amplitude"], d["frequency"], d["symmetric"]) == (0.02, pytest.approx(1 / 3), False)
    assert d["lag"] == 0.01


@pytest.mark.parametrize("symmetric, low", [(False, 0.0), (True, -0.02)])
def test_ideal_square_levels_and_timing(symmetric, low):
    r = road({"kind": "square", "lag": 0, "time": 1.0, "symmetric": symmetric}, BENCH)
    # Period 3 s from t = 1: high on [1, 2.5), low on [2.5, 4), high again from 4.
    t = np.array([0.99, 1.0, 2.49, 2.51, 3.99, 4.01, 1.0 + 3 * 10 + 0.1, 1.0 + 3 * 10 + 1.6])
    expected = [0.0, 0.02, 0.02, low, low, 0.02, 0.02, low]
    np.testing.assert_allclose(r.heights(t)[:, 0], expected, atol=1e-15)


def _integrated_lag(t_eval, start, period, tau, high, low, t_end):
    """Integrate y' = (u - y)/tau numerically, one half period at a time."""
    edges = np.arange(start, t_end + period / 2, period / 2)
    y, out = 0.0, np.zeros_like(t_eval)
    out[t_eval < start] = 0.0
    for i, (a, b) in enumerate(zip(edges[:-1], edges[1:])):
        u = high if i % 2 == 0 else low
        inside = (t_eval >= a) & (t_eval < b)
        sol = solve_ivp(lambda _, x: (u - x) / tau, (a, b), [y], rtol=1e-11, atol=1e-14,
                        dense_output=True)
        if inside.any():
            out[inside] = sol.sol(t_eval[inside])[0]
        y = sol.y[0, -1]
    return out


@pytest.mark.parametrize("symmetric, tau", [(False, 0.01), (True, 0.01), (False, 0.4)])
def test_lagged_square_matches_numerical_integration(symmetric, tau):
    start, period = 0.7, 3.0
    r = road({"kind": "square", "lag": tau, "time": start, "symmetric": symmetric}, BENCH)
    rng = np.random.default_rng(3)
    t = np.concatenate([rng.uniform(-1, 8, 300), start + np.arange(5) * 1.5 + 0.005])
    expected = _integrated_lag(t, start, period, tau, 0.02, -0.02 if symmetric else 0.0, 9.0)
    np.testing.assert_allclose(r.heights(t)[:, 0], expected, rtol=0, atol=1e-9)


def test_lagged_square_is_continuous_and_bounded():
    r = road({"kind": "square", "symmetric": True}, BENCH)
    h = r.heights(np.linspace(0, 15, 150001))[:, 0]
    assert np.abs(np.diff(h)).max() < 0.04 * (1e-4 / 0.01)  # |y'| <= 2A / tau
    assert h.max() <= 0.02 and h.min() >= -0.02


@pytest.mark.parametrize("data, key", [
    ({"lag": -0.01}, "road.lag"),
    ({"frequency": 0}, "road.frequency"),
    ({"amplitude": -0.02}, "road.amplitude"),
    ({"symmetric": "yes"}, "road.symmetric"),
    ({"speed": 1.0}, "road.speed"),
])
def test_square_bad_input(data, key):
    assert error({"kind": "square", **data}, BENCH).key == key


# --- bump --------------------------------------------------------------------


def test_bump_peaks_under_the_left_wheels_at_the_right_time():
    a = 0.05
    r = road({"kind": "bump", "amplitude": a, "speed_kmh": 70}, FULL)
    front = (1.0 + 1.0) / V70          # default start 1 m, peak half-way along L = 2 m
    rear = front + 2.9 / V70           # wheelbase l_d + l_t
    h = r.heights(np.array([front, rear]))
    np.testing.assert_allclose(h, [[a, 0, 0, 0], [0, 0, a, 0]], atol=1e-12)
    t = np.linspace(0, 1, 20001)
    h = r.heights(t)
    assert not h[:, [1, 3]].any()      # right wheels beside the bump
    np.testing.assert_allclose(t[h.argmax(axis=0)[[0, 2]]], [front, rear], atol=1e-4)
    for col, arrive in ((0, 1.0 / V70), (2, 1.0 / V70 + 2.9 / V70)):
        on = (t > arrive + 1e-9) & (t < arrive + 2.0 / V70 - 1e-9)
        assert (h[on, col] > 0).all() and not h[~on, col].any()


def test_bump_one_minus_cosine_shape():
    r = road({"kind": "bump", "amplitude": 0.1, "speed": 10.0, "time": 2.0}, FULL)
    s = np.array([0.0, 0.5, 1.0, 1.5, 2.0])          # metres past the start
    h = r.heights(2.0 + s / 10.0)[:, 0]
    np.testing.assert_allclose(h, [0, 0.05, 0.1, 0.05, 0], atol=1e-12)


@pytest.mark.parametrize("side, under", [("right", [1, 3]), ("both", [0, 1, 2, 3])])
def test_bump_side(side, under):
    r = road({"kind": "bump", "amplitude": 1.0, "speed": 10.0, "side": side}, FULL)
    assert r.describe()["wheels_under"] == [FULL.names[i] for i in under]
    h = r.heights(np.linspace(0, 1, 1001)).max(axis=0)
    np.testing.assert_allclose(h, [1.0 if i in under else 0.0 for i in range(4)], atol=1e-3)


def test_bump_width_decides_which_wheels_are_under():
    wheels = WheelGeometry((1.0, 1.0, 1.0), (0.75, 0.55, 0.45), ("a", "b", "c"))
    r = road({"kind": "bump", "amplitude": 1.0, "speed": 10.0, "width": 0.5}, wheels)
    assert r.describe()["wheels_under"] == ["a", "b"]


def test_bump_single_track_every_wheel_with_rear_delay():
    r = road({"kind": "bump", "amplitude": 1.0, "speed": 10.0, "start": 0.0}, HALF)
    np.testing.assert_allclose(r.heights(np.array([0.1, 0.1 + 0.27])), [[1, 0], [0, 1]], atol=1e-12)


@pytest.mark.parametrize("data, key", [
    ({"speed": 10.0}, "road.amplitude"),
    ({"amplitude": 0.05}, "road.speed"),
    ({"amplitude": 0.05, "speed": 0.0}, "road.speed"),
    ({"amplitude": 0.05, "speed": 10.0, "speed_kmh": 36.0}, "road.speed_kmh"),
    ({"amplitude": 0.05, "speed": 10.0, "length": -2.0}, "road.length"),
    ({"amplitude": 0.05, "speed": 10.0, "width": 0.0}, "road.width"),
    ({"amplitude": 0.05, "speed": 10.0, "side": "middle"}, "road.side"),
    ({"amplitude": 0.05, "speed": 10.0, "start": 1.0, "time": 1.0}, "road.time"),
    ({"amplitude": 0.05, "speed": 10.0, "start": -1.0}, "road.start"),
])
def test_bump_bad_input(data, key):
    assert error({"kind": "bump", **data}).key == key


# --- ISO 8608 ----------------------------------------------------------------


def test_iso_class_levels():
    assert iso8608_gd0("A") == pytest.approx(16e-6)
    assert iso8608_gd0("B") == pytest.approx(64e-6)
    assert iso8608_gd0("H") == pytest.approx(16e-6 * 4 ** 7)


def test_iso_variance_and_psd_match_gd():
    speed, n_min, n_max = 20.0, 0.011, 2.83
    r = road({"kind": "iso8608", "class": "C", "speed": speed, "duration": 500.0, "seed": 7}, BENCH)
    gd0 = 256e-6
    dx = 0.05
    z = r.heights(np.arange(0, 500.0, dx / speed))[:, 0]
    analytic = gd0 * 0.1 ** 2 * (1 / n_min - 1 / n_max)       # integral of Gd over the band
    assert z.var() == pytest.approx(analytic, rel=0.10)
    n, psd = welch(z, fs=1 / dx, nperseg=2 ** 13)               # one-sided, m^3
    for lo in (0.05, 0.1, 0.2, 0.4, 0.8, 1.4):                 # octave bands below n_max
        band = (n >= lo) & (n < 2 * lo)
        expected = gd0 * (0.1 / n[band]) ** 2
        assert psd[band].mean() == pytest.approx(expected.mean(), rel=0.10), lo
    assert psd[n > 4].mean() < 1e-3 * gd0 * (0.1 / 2.83) ** 2   # nothing above n_max


def test_iso_is_deterministic_per_seed():
    data = {"kind": "iso8608", "class": "D", "speed": 15.0, "duration": 20.0, "seed": 3}
    t = np.linspace(0, 20, 4001)
    h1, h2 = road(data).heights(t), road(data).heights(t)
    np.testing.assert_array_equal(h1, h2)
    assert not np.allclose(road({**data, "seed": 4}).heights(t), h1)
    np.testing.assert_allclose(road({**data, "class": "E"}).heights(t), 2 * h1, rtol=1e-12)


def test_iso_tracks_independent_and_rear_follows_front():
    r = road({"kind": "iso8608", "class": "C", "speed": 20.0, "duration": 60.0}, FULL)
    t = np.linspace(0, 50, 50001)
    h = r.heights(t)
    assert abs(np.corrcoef(h[:, 0], h[:, 1])[0, 1]) < 0.3        # left vs right
    delay = 2.9 / 20.0
    np.testing.assert_allclose(r.heights(t + delay)[:, 2:], h[:, :2], atol=1e-12)


@pytest.mark.parametrize("data, key", [
    ({"class": "Z", "speed": 20.0, "duration": 10.0}, "road.class"),
    ({"speed": 20.0, "duration": 10.0}, "road.class"),
    ({"class": "A", "duration": 10.0}, "road.speed"),
    ({"class": "A", "speed": 20.0}, "road.duration"),
    ({"class": "A", "speed": 20.0, "duration": 10.0, "seed": -1}, "road.seed"),
    ({"class": "A", "speed": 20.0, "duration": 10.0, "seed": 1.5}, "road.seed"),
    ({"class": "A", "speed": 20.0, "duration": 10.0, "n_min": 3.0}, "road.n_max"),
])
def test_iso_bad_input(data, key):
    assert error({"kind": "iso8608", **data}).key == key


# --- CSV ---------------------------------------------------------------------


def test_csv_per_wheel_columns_in_any_order(tmp_path):
    (tmp_path / "roads").mkdir()
    (tmp_path / "roads" / "r.csv").write_text(
        "t,td,de,te,dd\n0,4,1,3,2\n1.0,8,2,6,4\n3.0,0,0,0,0\n")
    r = road({"kind": "csv", "path": "roads/r.csv"}, FULL, tmp_path)
    h = r.heights(np.array([-1.0, 0.5, 1.0, 2.0, 10.0]))
    np.testing.assert_allclose(h, [[1, 2, 3, 4], [1.5, 3, 4.5, 6], [2, 4, 6, 8], [1, 2, 3, 4], [0, 0, 0, 0]])


def test_csv_single_column_applies_to_every_wheel(tmp_path):
    (tmp_path / "r.csv").write_text("t,z\n0,0\n2,0.04\n")
    h = road({"kind": "csv", "path": "r.csv"}, HALF, tmp_path).heights(np.array([1.0, 5.0]))
    np.testing.assert_allclose(h, [[0.02, 0.02], [0.04, 0.04]])


def test_csv_round_trip(tmp_path):
    t = np.linspace(0, 2, 41)
    values = np.column_stack([np.sin(t), np.cos(t)])
    # The half car's rear wheel is called "t", like the time column.
    lines = ["t,t,d"] + [f"{a!r},{c!r},{b!r}" for a, b, c in zip(t.tolist(), *values.T.tolist())]
    (tmp_path / "r.csv").write_text("\n".join(lines) + "\n")
    r = road({"kind": "csv", "path": "r.csv"}, HALF, tmp_path)
    np.testing.assert_array_equal(r.heights(t), values)


@pytest.mark.parametrize("text, message", [
    ("", "empty file"),
    ("time,z\n0,0\n", "first column must be 't'"),
    ("t,de,dd\n0,0,0\n", "one per wheel"),
    ("t\n0\n", "one per wheel"),
    ("t,z\n", "no data rows"),
    ("t,z\n0,0\n1,zero\n", "line 3: not a number: 'zero'"),
    ("t,z\n0,0\n1,nan\n", "line 3: values must be finite"),
    ("t,z\n0,0\n1\n", "line 3: expected 2 values, got 1"),
    ("t,z\n0,0\n1,0\n1,0\n", "line 4: time 1 does not increase"),
    ("t,z\n0,0\n2,0\n1,0\n", "line 4: time 1 does not increase"),
])
def test_csv_errors_name_the_file(tmp_path, text, message):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    exc = error({"kind": "csv", "path": "bad.csv"}, FULL, tmp_path)
    assert exc.file == str(path)
    assert message in exc.message


def test_csv_missing_file(tmp_path):
    exc = error({"kind": "csv", "path": "nowhere.csv"}, FULL, tmp_path)
    assert (exc.file, exc.key, exc.message) == (str(tmp_path / "nowhere.csv"), "road.path", "file not found")


def test_csv_path_required():
    assert error({"kind": "csv"}).key == "road.path"


# --- the table ---------------------------------------------------------------


def test_unknown_key_is_an_error():
    exc = error({"kind": "step", "amplitude": 1.0, "colour": "red"})
    assert (exc.file, exc.key, exc.message) == ("scenario.toml", "road.colour", "unknown key")


def test_key_of_another_kind_is_unknown():
    assert error({"kind": "none", "amplitude": 1.0}).key == "road.amplitude"


@pytest.mark.parametrize("data", [{"kind": "gravel"}, {}])
def test_kind_is_required_and_checked(data):
    assert error(data).key == "road.kind"


def test_a_cleat_is_a_rectangle_under_each_wheel_in_turn_and_a_pothole_its_negative():
    r = road({"kind": "cleat", "height": 0.02, "length": 0.1, "speed": 10.0, "start": 1.0})
    t = np.arange(0.0, 0.6, 1e-4)
    h = r.heights(t)
    on = [t[h[:, j] != 0] for j in range(4)]
    for j, arrival in enumerate((0.1, 0.1, 0.39, 0.39)):   # front at 1 m / 10 m/s, rear 2.9 m later
        assert on[j].min() == pytest.approx(arrival, abs=1e-4)
        assert on[j].max() - on[j].min() == pytest.approx(0.01, abs=1.5e-4)   # 0.1 m at 10 m/s, on a 0.1 ms grid
    assert set(np.unique(h)) == {0.0, 0.02} and r.describe()["kind"] == "cleat"
    p = road({"kind": "pothole", "depth": 0.03, "length": 0.2, "speed": 10.0, "side": "left"})
    assert set(np.unique(p.heights(t)[:, 0])) == {-0.03, 0.0} and (p.heights(t)[:, [1, 3]] == 0).all()
    assert p.describe()["kind"] == "pothole"
    same = road({"kind": "cleat", "height": -0.03, "length": 0.2, "speed": 10.0, "side": "left"})
    assert np.array_equal(same.heights(t), p.heights(t))


@pytest.mark.parametrize("data,key", [
    ({"kind": "cleat", "height": 0.0, "speed": 10.0}, "road.height"),
    ({"kind": "pothole", "depth": -0.01, "speed": 10.0}, "road.depth"),
    ({"kind": "cleat", "height": 0.01}, "road.speed"),
    ({"kind": "cleat", "height": 0.01, "speed": 10.0, "length": 0.0}, "road.length"),
    ({"kind": "pothole", "depth": 0.01, "speed": 10.0, "height": 0.01}, "road.height"),
])
def test_a_wrong_cleat_or_pothole_names_its_key(data, key):
    with pytest.raises(SuspensionSimError) as info:
        road(data)
    assert info.value.key == key or key in str(info.value)
