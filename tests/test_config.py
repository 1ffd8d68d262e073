"""config: every value checked as it is read, one SuspensionSimError naming file and key."""
import math

import numpy as np
import pytest

from suspension_sim.config import (MAX_COUNT, Table, check_array, check_count, check_number,
                                   check_positive_definite, load_toml, read_text)
from suspension_sim.errors import SuspensionSimError


def table(**data):
    return Table(data, "timing", "s.toml")


def message(fn):
    with pytest.raises(SuspensionSimError) as info:
        fn()
    text = str(info.value)
    assert "\n" not in text
    return text


@pytest.mark.parametrize("bad", [math.inf, -math.inf, math.nan])
def test_non_finite_numbers_are_refused_everywhere(bad):
    assert "must be finite" in message(lambda: table(duration=bad).number("duration"))
    assert "must be finite" in message(lambda: table(duration=bad).positive("duration"))
    assert "must be finite" in message(lambda: table(step=[1.0, bad]).numbers("step"))
    assert "must be finite" in message(lambda: check_number(bad, key="K"))


def test_ranges_name_the_file_key_bound_and_value():
    text = message(lambda: table(duration=-1.0).positive("duration"))
    assert text == "s.toml: timing.duration: must be > 0, got -1"
    assert "must be >= 0" in message(lambda: table(noise=-0.1).nonnegative("noise"))
    assert "must be <= 1" in message(lambda: table(efficiency=5.0).fraction("efficiency"))
    assert "must be <= 10" in message(lambda: table(x=11).number("x", at_most=10))
    assert "must be < 2" in message(lambda: table(x=2).number("x", below=2))
    assert table(x=0).nonnegative("x") == 0.0
    assert table(efficiency=1).fraction("efficiency") == 1.0
    assert table(x=3).positive("x") == 3.0 and isinstance(table(x=3).positive("x"), float)


def test_defaults_missing_and_wrong_types():
    assert table().positive("duration", 2.0) == 2.0
    assert table().positive("duration", None) is None
    assert "missing required key" in message(lambda: table().positive("duration"))
    assert "expected a number, got 'abc'" in message(lambda: table(x="abc").number("x"))
    assert "expected a number, got True" in message(lambda: table(x=True).number("x"))


def test_a_huge_integer_is_an_error_not_an_overflow():
    assert "out of range" in message(lambda: table(x=10 ** 400).number("x"))
    assert "out of range" in message(lambda: table(x=10 ** 400).get("x", float))
    assert "must be <= 3600" in message(lambda: table(x=9223372036854775807).positive("x", at_most=3600))


def test_counts_are_integers_with_upper_bounds():
    assert table(n=5).count("n") == 5
    assert "must be >= 0, got -1" in message(lambda: table(n=-1).count("n"))
    assert f"must be <= {MAX_COUNT}" in message(lambda: table(n=10 ** 9).count("n"))
    assert "must be <= 100" in message(lambda: table(n=101).count("n", maximum=100))
    assert "must be >= 1" in message(lambda: table(n=0).count("n", minimum=1))
    assert "expected an integer, got 1000000000.0" in message(lambda: table(n=1e9).count("n"))
    assert "expected an integer, got 2.5" in message(lambda: table(n=2.5).count("n"))
    assert "expected an integer" in message(lambda: check_count(True))


def test_lists_of_numbers_and_names():
    assert table(step=[1, 2.5]).numbers("step", length=2) == (1.0, 2.5)
    assert "needs 2 values, got 1" in message(lambda: table(step=[1]).numbers("step", length=2))
    assert "expected a number, got 'zz'" in message(lambda: table(step=["zz"]).numbers("step"))
    assert "expected a list" in message(lambda: table(step=1.0).numbers("step"))
    assert "must be > 0" in message(lambda: table(step=[1, 0]).numbers("step", above=0))
    assert table(m=["x1"]).names("m", ("x1", "x2")) == ("x1",)
    assert "unknown state 'zz'; known: x1, x2" in message(
        lambda: table(m=["zz"]).names("m", ("x1", "x2"), what="state"))
    assert "expected a list of strings" in message(lambda: table(m=[1]).names("m", ("x1",)))


def test_matrices_shape_finiteness_and_definiteness():
    assert check_array([[1, 2], [3, 4]], shape=(2, 2)).tolist() == [[1, 2], [3, 4]]
    assert "must be 2x2, got shape 2x3" in message(lambda: check_array([[1, 2, 3], [3, 4, 5]], shape=(2, 2)))
    assert "rows of different lengths" in message(lambda: check_array([[1, 2], [3]]))
    assert "must be finite" in message(lambda: check_array([[1, math.nan]]))
    assert "expected a number, got 'abc'" in message(lambda: check_array([["abc"]], key="K"))
    R = table(R=[[2.0, 0.5], [0.5, 1.0]]).matrix("R", shape=(2, 2), positive_definite=True)
    assert np.allclose(R, [[2.0, 0.5], [0.5, 1.0]])
    assert "positive definite (smallest eigenvalue -1)" in message(
        lambda: check_positive_definite([[1.0, 0.0], [0.0, -1.0]]))
    assert "positive definite" in message(lambda: check_positive_definite([[1.0, 0.0], [0.0, 0.0]]))
    assert check_positive_definite([[1.0, 0.0], [0.0, 0.0]], semi=True).shape == (2, 2)
    assert "must be symmetric" in message(lambda: check_positive_definite([[1.0, 1.0], [0.0, 1.0]]))
    assert "must be 3x3" in message(lambda: check_positive_definite(np.eye(2).tolist(), size=3))


@pytest.mark.parametrize("data", [b"\xff\xfe\x00\x00", "duration = 1.0\n".encode("utf-16"), b"x = '\xe9'\n",
                                  bytes(range(256))])
def test_a_file_that_is_not_utf8_is_one_line(tmp_path, data):
    path = tmp_path / "bad.toml"
    path.write_bytes(data)
    text = message(lambda: load_toml(path))
    assert text.startswith(f"{path}: not UTF-8 text (byte 0x")
    assert "not UTF-8" in message(lambda: read_text(path))


def test_unreadable_missing_folder_and_malformed_files(tmp_path):
    assert "file not found" in message(lambda: load_toml(tmp_path / "nope.toml"))
    assert "is a directory" in message(lambda: load_toml(tmp_path))
    (tmp_path / "m.toml").write_text("x = [1,\n")
    assert "malformed TOML" in message(lambda: load_toml(tmp_path / "m.toml"))
    (tmp_path / "deep.toml").write_text("x = " + "[" * 5000 + "]" * 5000 + "\n")
    assert "malformed TOML" in message(lambda: load_toml(tmp_path / "deep.toml"))
    assert load_toml(_write(tmp_path / "ok.toml", "x = 1\n")) == {"x": 1}


def _write(path, text):
    path.write_text(text)
    return path


def test_unknown_keys_are_still_reported():
    t = table(duration=1.0, durration=2.0)
    t.positive("duration")
    assert "timing.durration: unknown key" in message(t.done)
