"""The log's writer (``log.LogWriter``, through ``foxglove-sdk``): a full disk is one line, nothing from the
SDK on stderr, and no file left; the CLI's log is ``write_run``'s, byte for byte.  A real run, a real MCAP writer, a real tmpfs."""
from __future__ import annotations

import os
import subprocess
from pathlib import Path

import pytest

from scenario_files import REPO, lift_off
from suspension_sim.errors import SuspensionSimError
from suspension_sim import metrics
from suspension_sim.cli import main
from suspension_sim.log import write_run
from suspension_sim.model import probes
from suspension_sim.scenario import load_scenario, run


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
                                                    ("quarter_cleat_ring_rolling", 0.12, "compiled")])
def test_the_cli_writes_write_runs_bytes(name, duration, engine, tmp_path, capsys):
    path = _shipped(name, tmp_path, duration)
    cli = tmp_path / "cli.mcap"
    assert main(["run", str(path), "-q", "-o", str(cli)]) in (0, 1)
    assert f"wrote {cli} (logging " in capsys.readouterr().out
    s = load_scenario(path)
    r, tr = run(s)
    assert tr.engine == engine
    after = write_run(tmp_path / "after.mcap", s, r, tr, metrics.compute(tr, [probes(m) for m in r.models]))
    assert cli.read_bytes() == after.read_bytes()   # deterministic: nothing but the run in the file
    assert _leftovers(tmp_path) == []


def test_a_full_disk_is_one_line_and_nothing_on_stderr(tmp_path, capfd):
    where = tmp_path / "tiny"
    where.mkdir()
    if os.geteuid() != 0 or subprocess.run(["mount", "-t", "tmpfs", "-o", "size=64k", "tmpfs", str(where)],
                                           capture_output=True).returncode != 0:
        pytest.skip("cannot mount a tmpfs here (not root)")
    try:
        (tmp_path / "s.toml").write_text(lift_off("full disk", fault_time=0.1, duration=0.3))
        s = load_scenario(tmp_path / "s.toml")
        r, tr = run(s)
        out = where / "run.mcap"
        with pytest.raises(SuspensionSimError) as info:
            write_run(out, s, r, tr)
        assert str(info.value) == f"{out}: cannot write (No space left on device)"
        assert capfd.readouterr().err == ""    # the SDK never reported the failed writes itself
        assert list(where.iterdir()) == []
    finally:
        subprocess.run(["umount", str(where)], check=True)
