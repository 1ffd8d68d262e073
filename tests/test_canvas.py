"""The library's figures leave the caller's matplotlib session as it was (``suspension_sim.canvas``).

A user who calls the report, the campaign plots or the Youla figures from a notebook or a script keeps
their backend, their rcParams and their own open figures; the library's figures look the same whatever
the caller's rcParams are.
"""
from __future__ import annotations

from pathlib import Path

import matplotlib
import matplotlib.pyplot as plt
import pytest

from suspension_sim import canvas
from suspension_sim.report import write_report

FIXTURE = Path(__file__).resolve().parent / "fixtures" / "format2_quarter.mcap"


@pytest.fixture
def user_session():
    """A caller's session: its own figure open and its own rcParams; restored afterwards."""
    with matplotlib.rc_context({"font.size": 13.0, "axes.grid": False, "lines.linewidth": 2.5}):
        fig = plt.figure()
        before = (matplotlib.get_backend(), dict(matplotlib.rcParams), plt.get_fignums())
        yield before
        plt.close(fig)


def _unchanged(before) -> None:
    backend, rc, nums = before
    assert matplotlib.get_backend() == backend
    assert plt.get_fignums() == nums   # the caller's figure still open, none of the library's registered
    changed = {k for k in rc if matplotlib.rcParams[k] != rc[k]}
    assert not changed, changed


def test_report_leaves_the_session_and_draws_in_its_own_style(user_session, tmp_path):
    files = write_report(FIXTURE, tmp_path / "a")
    _unchanged(user_session)
    with matplotlib.rc_context({"font.size": 8.5, "axes.grid": True}):   # another caller's rcParams
        write_report(FIXTURE, tmp_path / "b")
    pngs = sorted(p.name for p in files if p.suffix == ".png")
    assert pngs
    for name in pngs:   # the same figure whoever draws it
        assert (tmp_path / "a" / name).read_bytes() == (tmp_path / "b" / name).read_bytes(), name


def test_figures_are_styled_and_unregistered(user_session):
    with canvas.style():
        fig, ax = canvas.subplots(1, 2, figsize=(4.0, 2.0), squeeze=False)
        assert matplotlib.rcParams["font.family"] == ["serif"]
        line, = ax[0][0].plot([0, 1], [0, 1])
    assert line.get_linewidth() == canvas.STYLE["lines.linewidth"]
    assert canvas.saved(fig).startswith(b"\x89PNG")
    with canvas.style(house=False):
        assert matplotlib.rcParams["font.size"] == matplotlib.rcParamsDefault["font.size"]
    _unchanged(user_session)
