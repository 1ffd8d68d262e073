"""Campaigns at the edges (#12): every bad value is one line naming file, key and value, with exit code 2;
every count is bounded and a batch's size is estimated before anything is allocated.

Each case is the tiny quarter-car campaign below with one change, run through the command line.
"""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from campaign_files import quarter_campaign
from suspension_sim import budget
from suspension_sim.cli import main

REPO = Path(__file__).resolve().parents[1]
LQR = REPO / "controllers" / "thesis_quarter_lqr.json"

BASE = quarter_campaign([str(LQR)], 0.2, "uncertainty = {M_s = 0.2}\ninterior = 2")


def campaign(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "c.toml"
    path.write_text(text)
    return path


def one_line_error(capsys, path: Path, *options: str) -> str:
    """Run the campaign; it must fail with exit 2 and exactly one ``error:`` line on stderr."""
    code = main([*options, "campaign", str(path), "-q", "--workers", "1", "--no-plots",
                 "-o", str(path.parent / "out")])
    err = capsys.readouterr().err
    assert code == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), err
    assert not (path.parent / "out" / "results.csv").exists()
    return lines[0]


def test_an_inline_model_without_a_name_is_one_line(tmp_path, capsys):
    path = campaign(tmp_path, BASE.replace('name = "thesis-quarter"\n', ""))
    assert one_line_error(capsys, path) == f"error: {path}: model.name: missing required key"


def test_a_model_name_that_is_not_a_string_is_one_line(tmp_path, capsys):
    path = campaign(tmp_path, BASE.replace('name = "thesis-quarter"', "name = 3"))
    assert one_line_error(capsys, path) == f"error: {path}: model.name: expected a string (a model name), got 3"


def test_a_base_scenario_without_a_model_is_one_line_naming_it(tmp_path, capsys):
    scenario = tmp_path / "s.toml"
    scenario.write_text('description = "no model"\n[road]\nkind = "none"\n[timing]\nduration = 0.1\n')
    path = campaign(tmp_path, f'scenario = "s.toml"\ncontrollers = ["{LQR}"]\n')
    assert one_line_error(capsys, path) == (f"error: {scenario}: model: missing required table [model] "
                                            f"(in the base scenario, or inline in the campaign)")


def test_a_table_that_is_a_number_is_one_line(tmp_path, capsys):
    path = campaign(tmp_path, "controller = 1e9\n" + BASE)
    assert one_line_error(capsys, path) == f"error: {path}: controller: must be a table, got float"


@pytest.mark.parametrize("old, new, key, message", [
    ("interior = 2", "interior = 1000000000", "points.interior", "must be <= 1000000, got 1000000000"),
    ("interior = 2", "interior = 1e9", "points.interior", "expected an integer, got 1000000000.0"),
    ("interior = 2", "interior = -1", "points.interior", "must be >= 0, got -1"),
    ("baselines = false", "baselines = false\nworst_logs = 1000000000", "worst_logs",
     "must be <= 1000, got 1000000000"),
    ("baselines = false", "baselines = false\nseed = -3", "seed", "must be >= 0, got -3"),
    ("interior = 2", "scale = [nan]", "points.scale", "must be finite, got nan"),
    ("interior = 2", "scale = [1e300]", "points.scale", "must be <= 1e+06, got 1e+300"),
    ("interior = 2", "scale = [0.0]", "points.scale", "must be > 0, got 0"),
    ("interior = 2", "beyond = {M_s = [inf]}", "points.beyond.M_s", "must be finite, got inf"),
    ("interior = 2", "beyond = {M_s = [-2.0]}", "points.beyond.M_s", "must be > 0, got -2"),
    ("interior = 2", "beyond = {M_s = [1e-7]}", "points.beyond.M_s",
     "M_s = 2.858e-06: 2.858e-06 is more than 1e+06 times away from the nominal 28.58 kg"),
])
def test_bad_counts_and_factors_are_one_line(tmp_path, capsys, old, new, key, message):
    path = campaign(tmp_path, BASE.replace(old, new))
    assert one_line_error(capsys, path) == f"error: {path}: {key}: {message}"


@pytest.mark.parametrize("table, key, message", [
    ("efficiency = [nan]", "faults.efficiency", "must be finite, got nan"),
    ("efficiency = [5.0]", "faults.efficiency", "must be <= 1, got 5"),
    ("efficiency = [-0.5]", "faults.efficiency", "must be >= 0, got -0.5"),
    ("time = [inf]", "faults.time", "must be finite, got inf"),
    ("time = [1e300]", "faults.time", "must be <= 1e+06, got 1e+300"),
    ("time = [-1.0]", "faults.time", "must be >= 0, got -1"),
    ("time = []", "faults.time", "empty sweep"),
])
def test_bad_fault_levels_are_one_line(tmp_path, capsys, table, key, message):
    path = campaign(tmp_path, BASE + f"[faults]\n{table}\n")
    assert one_line_error(capsys, path) == f"error: {path}: {key}: {message}"


def test_a_batch_past_the_size_limit_is_refused_before_its_points_are_drawn(tmp_path, capsys, monkeypatch):
    monkeypatch.delenv(budget.ENVIRONMENT, raising=False)   # --max-values sets it: undone after the test
    path = campaign(tmp_path, BASE.replace("interior = 2", "interior = 100000"))
    line = one_line_error(capsys, path)
    assert line == (f"error: {path}: points: each batch of the campaign (100003 parameter point(s)) would hold "
                    f"201 samples x 24 signals x 1e+05 simulation(s) = 4.82e+08 values, past the limit of 2e+08; "
                    f"raise it with --max-values N (or SUSPENSION_SIM_MAX_VALUES)")
    # the same option as run's lowers (or raises) the limit
    monkeypatch.setenv(budget.ENVIRONMENT, str(budget.DEFAULT_LIMIT))
    line = one_line_error(capsys, campaign(tmp_path, BASE), "--max-values", "1000")
    assert "= 2.41e+04 values, past the limit of 1e+03; raise it with --max-values N" in line


def test_a_sweep_past_the_simulation_limit_is_refused_before_it_is_expanded(tmp_path, capsys):
    sweep = "[0.01, 0.02, 0.03, 0.04, 0.05, 0.06, 0.07, 0.08, 0.09, 0.1]"
    path = campaign(tmp_path, BASE + "[roads]\n" + "".join(f"{k} = {sweep}\n" for k in
                                                           ("amplitude", "a", "b", "c", "d", "e", "f")))
    assert one_line_error(capsys, path) == (f"error: {path}: roads: 10000000 road/fault/physics combinations, "
                                            f"past the limit of 1000000")


def test_a_controller_with_a_nan_gain_is_refused_not_run_to_divergence(tmp_path, capsys):
    art = json.loads(LQR.read_text())
    art["K"][0][0] = float("nan")
    (tmp_path / "nan.json").write_text(json.dumps(art))
    path = campaign(tmp_path, BASE.replace(str(LQR), str(tmp_path / "nan.json")))
    assert one_line_error(capsys, path) == f"error: {tmp_path / 'nan.json'}: K: must be finite, got nan"


# ---------------------------------------------------------------- atomic outputs, a full disk, resume

def _mount(path: Path, options: str) -> bool:
    path.mkdir(parents=True, exist_ok=True)
    return subprocess.run(["mount", "-t", "tmpfs", "-o", options, "tmpfs", str(path)],
                          capture_output=True).returncode == 0


@pytest.fixture
def small_fs(tmp_path):
    """A 256 KiB tmpfs: a disk that fills up for real (root only)."""
    where = tmp_path / "small"
    if os.geteuid() != 0 or not _mount(where, "size=256k"):
        pytest.skip("cannot mount a tmpfs here (not root)")
    yield where
    subprocess.run(["umount", str(where)], check=True)


SWEEP = BASE + "[roads]\namplitude = [0.01, 0.015, 0.02, 0.025, 0.03, 0.035]\n"


def _lines(path: Path) -> list[bytes]:
    return path.read_bytes().splitlines(keepends=True)


def test_a_full_disk_mid_campaign_is_one_line_keeps_whole_rows_and_resume_is_exact(tmp_path, small_fs, capsys):
    """The campaign runs on a disk that fills up after about half of its rows: one line, exit 2, only whole
    rows in results.csv, each as the campaign writes it; with space again, the rerun resumes and the
    file equals an uninterrupted campaign's, byte for byte (0 rows lost, 0 duplicated)."""
    ref = campaign(tmp_path, SWEEP)
    assert main(["campaign", str(ref), "-q", "--workers", "1", "--no-plots", "-o", str(tmp_path / "ref")]) == 0
    capsys.readouterr()
    reference = (tmp_path / "ref" / "results.csv").read_bytes()
    n_rows = len(reference.splitlines()) - 1
    assert n_rows == 6 * 5
    path = small_fs / "c.toml"
    path.write_text(SWEEP)
    out = small_fs / "out"
    free = os.statvfs(small_fs).f_bavail * os.statvfs(small_fs).f_frsize
    (small_fs / "filler").write_bytes(b"x" * (free - len(reference) // 2))
    code = main(["campaign", str(path), "-q", "--workers", "1", "--no-plots", "-o", str(out)])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and err == [f"error: {out / 'results.csv'}: cannot write (No space left on device)"]
    partial = _lines(out / "results.csv")
    assert 1 < len(partial) < n_rows + 1                 # some batches were written, not all
    assert partial[0] == reference.splitlines(keepends=True)[0]
    assert set(partial) <= set(reference.splitlines(keepends=True))   # whole rows, as written, none torn
    assert not [p for p in out.iterdir() if p.name.endswith(".tmp")]
    (small_fs / "filler").unlink()
    assert main(["campaign", str(path), "-q", "--workers", "1", "--no-plots", "-o", str(out)]) == 0
    done = len(partial) - 1
    assert f"{n_rows - done} simulation(s) run, {done} resumed" in capsys.readouterr().out
    assert (out / "results.csv").read_bytes() == reference


def test_a_failed_append_is_cut_off_and_a_torn_line_never_joins_new_rows(tmp_path):
    """Under a file-size limit (the kernel's RLIMIT_FSIZE, in a child) an append that does not fit is
    undone; a torn last line (a process killed mid-append) is cut off before the next rows."""
    from suspension_sim.campaign.results import append_rows, read_results
    header = ["job", "value"]
    path = tmp_path / "results.csv"
    append_rows(path, header, [{"job": "a", "value": 1.5}, {"job": "b", "value": 2.5}])
    before = path.read_bytes()
    code = textwrap.dedent(f"""
        import resource, signal
        from pathlib import Path
        from suspension_sim.campaign.results import append_rows
        from suspension_sim.errors import SuspensionSimError
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, ({len(before) + 10}, {len(before) + 10}))
        try:
            append_rows(Path({str(path)!r}), ["job", "value"], [{{"job": "c" * 40, "value": 3.5}}])
        except SuspensionSimError as exc:
            print(exc)
    """)
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert proc.stdout.strip() == f"{path}: cannot write (File too large)" and proc.stderr == ""
    assert path.read_bytes() == before
    with path.open("ab") as f:
        f.write(b"d,4.2")                     # a row torn after its last comma: its cells look complete
    assert list(read_results(path, header)) == ["a", "b"]
    append_rows(path, header, [{"job": "e", "value": 5.5}])
    assert path.read_bytes() == before + b"e,5.5\n"


def test_a_results_file_that_is_not_text_is_one_line(tmp_path, capsys):
    path = campaign(tmp_path, BASE)
    (tmp_path / "out").mkdir()
    (tmp_path / "out" / "results.csv").write_bytes(b"\xff\xfe\x00garbage\n")
    code = main(["campaign", str(path), "-q", "--workers", "1", "--no-plots", "-o", str(tmp_path / "out")])
    assert code == 2
    assert capsys.readouterr().err.strip() == (f"error: {tmp_path / 'out' / 'results.csv'}: not UTF-8 text "
                                               f"(byte 0xff at offset 0)")


# ---------------------------------------------------------------- Ctrl-C with worker processes

def test_ctrl_c_on_a_pool_is_one_line_exit_130_no_worker_traceback_and_resume_is_exact(tmp_path):
    """SIGINT to the whole process group, as a terminal's Ctrl-C sends it, once some batches are in: the
    workers ignore it, the parent ends with one line and exit 130; the rerun finishes and its file equals
    an uninterrupted campaign's (0 rows lost, 0 duplicated)."""
    path = campaign(tmp_path, SWEEP.replace("duration = 0.2", "duration = 1.0"))
    env = dict(os.environ, PYTHONPATH=str(REPO))
    argv = [sys.executable, "-m", "suspension_sim", "campaign", str(path), "-q", "--workers", "2", "--no-plots"]
    ref = subprocess.run(argv + ["-o", str(tmp_path / "ref")], env=env, capture_output=True, text=True)
    assert ref.returncode == 0, ref.stderr
    reference = (tmp_path / "ref" / "results.csv").read_bytes()
    out = tmp_path / "out"
    proc = subprocess.Popen(argv + ["-o", str(out)], env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            text=True, start_new_session=True)
    results = out / "results.csv"
    for _ in range(6000):   # until the first batch is in (at most 10 min), or the campaign is over
        if proc.poll() is not None or (results.is_file() and results.read_bytes().count(b"\n") > 1):
            break
        time.sleep(0.1)
    os.killpg(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    if proc.returncode == 0:
        pytest.skip("the campaign finished before the signal")   # not seen: the first batch is 1/6 of it
    assert proc.returncode == 130 and err == "error: interrupted\n"
    kept = results.read_bytes().splitlines(keepends=True)
    assert set(kept) <= set(reference.splitlines(keepends=True)) and len(kept) < len(reference.splitlines())
    again = subprocess.run(argv + ["-o", str(out)], env=env, capture_output=True, text=True)
    assert again.returncode == 0, again.stderr
    assert f"{len(kept) - 1} resumed" in again.stdout
    assert results.read_bytes() == reference


@pytest.mark.parametrize("flag, value, message", [
    ("--workers", "0", "--workers must be in [1, 256], got 0"),
    ("--workers", "100000", "--workers must be in [1, 256], got 100000"),
    ("--worst", "100000", "--worst: must be <= 1000, got 100000"),
])
def test_bad_counts_on_the_command_line_are_one_line(tmp_path, capsys, flag, value, message):
    path = campaign(tmp_path, BASE)
    code = main(["campaign", str(path), "-q", "--no-plots", flag, value, "-o", str(tmp_path / "out")])
    assert code == 2 and capsys.readouterr().err.strip() == f"error: {message}"
