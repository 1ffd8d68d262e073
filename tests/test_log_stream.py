"""The log written while the run runs (``log.StreamedLog``, as ``suspension-sim run`` writes it) is, byte for
byte, what ``write_run`` writes after the run: on the bench, a thesis-car sweep and the ring tier (batch
engine), whole or interrupted; left unfinished it leaves no file, and a full disk is one line.  Real runs,
real MCAP files."""
from __future__ import annotations

import os
import subprocess
import sys
import threading
from pathlib import Path

import pytest

from scenario_files import REPO, lift_off
from suspension_sim import metrics
from suspension_sim.cli import main
from suspension_sim.errors import SuspensionSimError
from suspension_sim.log import StreamedLog, read_log, write_run
from suspension_sim.model import probes
from suspension_sim.scenario import build_run, load_scenario, run


def _shipped(name: str, tmp_path: Path, duration: float | None = None) -> Path:
    """A shipped scenario, its controller path made absolute, optionally shortened."""
    text = (REPO / "scenarios" / f"{name}.toml").read_text()
    text = text.replace('path = "../controllers/', f'path = "{REPO}/controllers/')
    if duration is not None:
        lines = [f"duration = {duration}" if line.startswith("duration = ") else line for line in text.splitlines()]
        text = "\n".join(lines) + "\n"
    path = tmp_path / f"{name}.toml"
    path.write_text(text)
    return path


def _leftovers(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.name.endswith(".tmp"))


@pytest.mark.parametrize("name, duration, engine", [("bench_sof_15s", None, "compiled"),
                                                    ("quarter_step_lqr_20", 0.5, "compiled"),
                                                    ("quarter_cleat_ring_rolling", 0.12, "batch")])
def test_the_cli_streams_write_runs_bytes(name, duration, engine, tmp_path, capsys):
    path = _shipped(name, tmp_path, duration)
    streamed = tmp_path / "streamed.mcap"
    interval = sys.getswitchinterval()
    assert main(["run", str(path), "-q", "-o", str(streamed)]) in (0, 1)
    assert sys.getswitchinterval() == interval   # the streamed log's, restored
    assert f"wrote {streamed} (logging " in capsys.readouterr().out
    s = load_scenario(path)
    r, tr = run(s)
    assert tr.engine == engine
    after = write_run(tmp_path / "after.mcap", s, r, tr, metrics.compute(tr, [probes(m) for m in r.models]))
    assert streamed.read_bytes() == after.read_bytes()
    assert _leftovers(tmp_path) == []


@pytest.mark.parametrize("engine", ["compiled", "batch"])
def test_an_interrupted_run_streams_what_was_simulated(engine, tmp_path):
    """Ctrl-C in the run (here: raised by the hook at its 4th chunk): the runner keeps what was simulated,
    and the streamed log is write_run's of that."""
    (tmp_path / "s.toml").write_text(lift_off("streamed", fault_time=0.1, duration=0.3))
    s = load_scenario(tmp_path / "s.toml")
    r = build_run(s)
    calls = []
    with StreamedLog(tmp_path / "streamed.mcap", s, r) as streamed:
        def hook(trajectories) -> None:
            streamed(trajectories)
            calls.append(trajectories.command.shape[1])
            if len(calls) == 4:
                raise KeyboardInterrupt
        tr = r.simulate(engine=engine, on_chunk=hook, chunk=0.02)
        streamed.finish(tr)
    assert tr.interrupted and 0 < tr.command.shape[1] < 300 and tr.engine == engine
    assert tr.command.shape[1] >= calls[-1]     # every chunk the log was given is in the run
    after = write_run(tmp_path / "after.mcap", s, r, tr)
    assert (tmp_path / "streamed.mcap").read_bytes() == after.read_bytes()
    log = read_log(tmp_path / "streamed.mcap")
    assert log.trajectories.interrupted and log.trajectories.command.shape[1] == tr.command.shape[1]


def test_an_unfinished_stream_leaves_the_previous_file_and_no_thread(tmp_path):
    (tmp_path / "s.toml").write_text(lift_off("streamed", fault_time=0.1, duration=0.2))
    s = load_scenario(tmp_path / "s.toml")
    r = build_run(s)
    out = tmp_path / "run.mcap"
    out.write_bytes(b"previous")
    before, interval = set(threading.enumerate()), sys.getswitchinterval()
    with pytest.raises(RuntimeError, match="boom"):
        with StreamedLog(out, s, r) as streamed:
            r.simulate(on_chunk=streamed, chunk=0.02)
            raise RuntimeError("boom")   # e.g. the metrics failed: no log
    assert out.read_bytes() == b"previous" and _leftovers(tmp_path) == []
    assert set(threading.enumerate()) <= before and sys.getswitchinterval() == interval


def test_a_full_disk_while_streaming_is_one_line_and_nothing_on_stderr(tmp_path, capfd):
    where = tmp_path / "tiny"
    where.mkdir()
    if os.geteuid() != 0 or subprocess.run(["mount", "-t", "tmpfs", "-o", "size=64k", "tmpfs", str(where)],
                                           capture_output=True).returncode != 0:
        pytest.skip("cannot mount a tmpfs here (not root)")
    try:
        (tmp_path / "s.toml").write_text(lift_off("streamed", fault_time=0.1, duration=0.3))
        s = load_scenario(tmp_path / "s.toml")
        r = build_run(s)
        out = where / "run.mcap"
        with pytest.raises(SuspensionSimError) as info:
            with StreamedLog(out, s, r) as streamed:
                tr = r.simulate(on_chunk=streamed, chunk=0.02)
                streamed.finish(tr)
        assert str(info.value) == f"{out}: cannot write (No space left on device)"
        assert capfd.readouterr().err == ""    # the SDK never reported the failed writes itself
        assert list(where.iterdir()) == []
    finally:
        subprocess.run(["umount", str(where)], check=True)
