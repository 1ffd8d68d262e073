"""Robustness campaigns: parsing and bad input, a tiny campaign end to end, resume, determinism,
Dask on a loopback LocalCluster, and an unreachable scheduler.

Tiny: the quarter car, 0.2 s runs, a handful of points.
"""
from __future__ import annotations

import copy
import socket
from pathlib import Path

import pytest

from campaign_files import quarter_campaign, read
from suspension_sim import campaign as cp
from suspension_sim.cli import main
from suspension_sim.errors import SuspensionSimError

REPO = Path(__file__).resolve().parents[1]
H2GC = str(REPO / "controllers" / "thesis_quarter_h2gc_20.json")

TINY = {
    "controllers": [H2GC],
    "model": {"name": "thesis-quarter"},
    "road": {"kind": "step", "amplitude": 0.02},
    "timing": {"control_step": 1e-3, "duration": 0.2},
    "points": {"uncertainty": {"M_s": 0.2, "K_p": 0.2}, "vertices": True, "interior": 2,
               "beyond": {"M_s": [2.5]}},
    "roads": {"amplitude": [0.01, 0.02]},
    "seed": 3,
}
N_POINTS = 1 + 4 + 2 + 1                  # nominal, vertices, interior, beyond
N_SIMS = 3 * 2 * N_POINTS                 # (h2gc, passive, lqr) x 2 roads x points


def tiny(**changes) -> dict:
    data = copy.deepcopy(TINY)
    for k, v in changes.items():
        if v is None:
            data.pop(k, None)
        else:
            data[k] = v
    return data


def test_expansion_counts_baselines_and_points():
    c = cp.parse_campaign(tiny())
    assert [x.name for x in c.controllers] == ["thesis_quarter_h2gc_20", "passive", "thesis_quarter_lqr"]
    assert len(c.points) == N_POINTS and len(c.variants) == 2 and c.n_simulations == N_SIMS
    assert c.parameters == ("M_s", "K_p")
    assert {p.kind for p in c.points} == {"nominal", "vertex", "interior", "beyond"}
    beyond = [p for p in c.points if p.kind == "beyond"][0]
    assert beyond.distance == pytest.approx(1.5)
    # the faults sweep: every actuator x level, and the base case when asked
    c = cp.parse_campaign(tiny(faults={"efficiency": [0.5, 0.0], "include_none": True}, baselines=False))
    assert len(c.variants) == 2 * 3 and len(c.controllers) == 1


def test_a_point_that_coincides_with_another_is_one_simulation():
    """The bench's M_s range starts at its nominal: vertex 1 is the nominal, one point and one job key."""
    c = cp.parse_campaign(tiny(model={"name": "quanser-bench"}, controllers=["passive"], baselines=False,
                               road={"kind": "step", "amplitude": 0.01},
                               points={"uncertainty": {"M_s": [1.455, 2.45]}, "vertices": True,
                                       "beyond": {"M_s": [1.0]}}, roads=None))
    assert [p.label for p in c.points] == ["nominal = vertex 1 (M_s=1.455) = beyond M_s x1 (M_s=1.455)",
                                           "vertex 2 (M_s=2.45)"]
    assert [p.kind for p in c.points] == ["nominal", "vertex"]
    keys = cp.jobs(c)[0].keys
    assert len(set(keys)) == len(keys) == 2


@pytest.mark.parametrize("changes, key", [
    ({"bogus": 1}, "bogus"),
    ({"points": {"vertices": True, "colour": 1}}, "points.colour"),
    ({"roads": {"amplitude": []}}, "roads.amplitude"),
    ({"points": {"nominal": False, "vertices": False}}, "points"),
    ({"controllers": [], "baselines": False}, "controllers"),
    ({"roads": {"spede": [1.0]}}, "roads.spede"),
    ({"faults": {"actuator": ["nope"]}}, "faults.actuator"),
    ({"points": {"beyond": {"M_x": [2.0]}}}, "points.beyond.M_x"),
    ({"physics": {"timestep": [1e-4, 2e-4]}}, "physics.timestep"),
])
def test_bad_input_is_one_error_naming_the_key(changes, key):
    with pytest.raises(SuspensionSimError) as err:
        cp.parse_campaign(tiny(**changes), file="c.toml")
    assert err.value.key == key
    assert "\n" not in str(err.value)


def counted():
    """A job runner that records the rows of every batch it runs (run_campaign's ``run`` seam)."""
    ran: list[dict] = []

    def run(job):
        rows = cp.run_job(job)
        ran.extend(rows)
        return rows
    return ran, run


def test_tiny_campaign_runs_resumes_and_is_deterministic(tmp_path):
    c = cp.parse_campaign(tiny())
    ran, run = counted()
    first = cp.run_campaign(c, tmp_path / "a", workers=1, run=run)
    assert len(ran) == N_SIMS and first.ran == N_SIMS
    rows = read(tmp_path / "a" / "results.csv")
    assert len(rows) == N_SIMS
    assert len({r["job"] for r in rows}) == N_SIMS
    for col in cp.COLUMNS + ("param_M_s", "param_K_p", "road_amplitude"):
        assert col in rows[0]
    assert all(r["stable"] == "True" for r in rows)
    h2 = [r for r in rows if r["controller"] == "thesis_quarter_h2gc_20"]
    assert all(float(r["measured_cost"]) <= float(r["bound"]) and r["bound_held"] == "True" for r in h2)
    assert all(r["bound"] == "" and r["measured_cost"] == "" for r in rows if r["controller"] == "passive")
    assert all(float(r["iso_wk_rms"]) > 0 for r in rows)
    assert (tmp_path / "a" / "summary.json").is_file() and (tmp_path / "a" / "plots" / "passfail_M_s_K_p.png").is_file()
    assert first.summaries["thesis_quarter_h2gc_20"]["bound_held_fraction"] == 1.0

    # resume: a rerun simulates nothing
    ran, run = counted()
    again = cp.run_campaign(c, tmp_path / "a", workers=1, plots=False, run=run)
    assert ran == [] and again.ran == 0 and again.skipped == N_SIMS
    assert read(tmp_path / "a" / "results.csv") == rows

    # an interrupted run (the file holds some batches and a torn line) redoes only the rest
    lines = (tmp_path / "a" / "results.csv").read_text().splitlines(keepends=True)
    (tmp_path / "b").mkdir()
    (tmp_path / "b" / "results.csv").write_text("".join(lines[:1 + 2 * N_POINTS]) + lines[-1][:20])
    ran, run = counted()
    resumed = cp.run_campaign(c, tmp_path / "b", workers=1, plots=False, run=run)
    assert len(ran) == resumed.ran == N_SIMS - 2 * N_POINTS
    assert {r["job"] for r in ran}.isdisjoint(r["job"] for r in rows[:2 * N_POINTS])   # nothing run twice
    # determinism: same seed, same results, however the work was split
    assert read(tmp_path / "b" / "results.csv") == rows
    # another seed draws other interior points
    other = cp.parse_campaign(tiny(seed=4))
    assert [p.values for p in other.points if p.kind == "interior"] != \
        [p.values for p in c.points if p.kind == "interior"]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_unreachable_scheduler_is_one_line_error(tmp_path, capsys):
    path = tmp_path / "c.toml"
    path.write_text(f'controllers = []\nbaselines = false\n[model]\nname = "thesis-quarter"\n'
                    f'[points]\nvertices = false\n[timing]\nduration = 0.01\ncontrol_step = 1e-3\n')
    with pytest.raises(SuspensionSimError):
        cp.load_campaign(path)       # no controller
    path.write_text(path.read_text().replace("baselines = false", "baselines = true"))
    code = main(["campaign", str(path), "-o", str(tmp_path / "out"), "-q", "--no-plots",
                 "--scheduler", f"tcp://127.0.0.1:{_free_port()}"])
    err = capsys.readouterr().err.strip()
    assert code == 2 and err.startswith("error: cannot reach the Dask scheduler") and "\n" not in err


@pytest.mark.slow
def test_dask_local_cluster_gives_the_local_results(tmp_path):
    distributed = pytest.importorskip("distributed")
    data = tiny(roads={"amplitude": [0.02]}, points={"uncertainty": {"M_s": 0.2}, "interior": 1})
    c = cp.parse_campaign(data)
    local = cp.run_campaign(c, tmp_path / "local", workers=1, plots=False)
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True, host="127.0.0.1",
                                  dashboard_address=None) as cluster:
        remote = cp.run_campaign(c, tmp_path / "dask", scheduler=cluster.scheduler_address, plots=False)
    assert remote.ran == local.ran == c.n_simulations
    assert read(tmp_path / "dask" / "results.csv") == read(tmp_path / "local" / "results.csv")


def test_cli_runs_a_campaign_file(tmp_path, capsys):
    path = tmp_path / "c.toml"
    path.write_text(quarter_campaign([H2GC], 0.1, "uncertainty = {M_s = 0.2}"))
    code = main(["campaign", str(path), "-o", str(tmp_path / "out"), "-q", "--no-plots", "--workers", "1"])
    out = capsys.readouterr().out
    assert code == 0 and "3 simulation(s) run" in out and "thesis_quarter_h2gc_20" in out
    assert len(read(tmp_path / "out" / "results.csv")) == 3
    assert main(["campaign", str(tmp_path / "missing.toml")]) == 2


@pytest.mark.slow
def test_local_process_pool_gives_the_in_process_results(tmp_path):
    c = cp.parse_campaign(tiny(points={"uncertainty": {"M_s": 0.2}}))
    cp.run_campaign(c, tmp_path / "one", workers=1, plots=False)
    pooled = cp.run_campaign(c, tmp_path / "two", workers=2, plots=False)
    assert pooled.ran == c.n_simulations
    assert read(tmp_path / "two" / "results.csv") == read(tmp_path / "one" / "results.csv")
