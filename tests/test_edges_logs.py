"""#12's honest readers: ``inspect``, ``replay`` and ``report`` check every byte of a log.

A log with flipped header bytes (8-72, which a seeking MCAP reader never reads), a damaged chunk,
a damaged summary, a wrong footer CRC or a truncated end is one line, ``error: FILE: corrupt MCAP
log (...)``, exit code 2, from each reader; ``inspect --quick`` skips the check.  Real logs, written
by a real run.
"""
from __future__ import annotations

import pytest

from scenario_files import artifact, quarter_step
from suspension_sim.cli import main
from suspension_sim.errors import SuspensionSimError
from suspension_sim.log import read_log, verify_log


@pytest.fixture(scope="module")
def log(tmp_path_factory):
    folder = tmp_path_factory.mktemp("log")
    scenario = folder / "tiny.toml"
    scenario.write_text(quarter_step(artifact("thesis_quarter_lqr"), 0.05, "[model.uncertainty]\nM_s = 0.2"))
    out = folder / "tiny.mcap"
    assert main(["run", str(scenario), "-q", "-o", str(out)]) == 0
    return out


def _flip(data: bytes, *where: int) -> bytes:
    b = bytearray(data)
    for i in where:
        b[i] ^= 0xFF
    return bytes(b)


def _summary_start(data: bytes) -> int:
    return int.from_bytes(data[-37 + 9:-37 + 17], "little")   # the footer: opcode, length, summary_start...


DAMAGE = {
    "header bytes 8-72 flipped": lambda d: _flip(d, *range(8, 72)),
    "one header byte": lambda d: bytes(d[:40]) + bytes([d[40] ^ 0x01]) + d[41:],
    "a chunk byte": lambda d: _flip(d, len(d) // 3),
    "a summary byte": lambda d: _flip(d, (_summary_start(d) + len(d)) // 2),
    "the footer's summary CRC": lambda d: _flip(d, len(d) - 12),
    "truncated": lambda d: d[: len(d) * 2 // 3],
}


@pytest.mark.parametrize("damage", list(DAMAGE))
def test_a_damaged_log_is_one_line_exit_2_from_inspect(log, damage, tmp_path, capsys):
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(DAMAGE[damage](log.read_bytes()))
    assert main(["inspect", str(bad)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"error: {bad}: corrupt MCAP log (") and err.endswith(")\n") and err.count("\n") == 1, err


def test_the_intact_log_passes_and_the_damaged_header_fails_each_reader(log, tmp_path, capsys):
    verify_log(log)
    assert main(["inspect", str(log)]) == 0
    capsys.readouterr()
    bad = tmp_path / "header.mcap"
    bad.write_bytes(DAMAGE["one header byte"](log.read_bytes()))
    want = f"error: {bad}: corrupt MCAP log (crc validation failed in DataEnd, expected: "
    for args in (["inspect", str(bad)], ["replay", str(bad)], ["report", str(bad), "-o", str(tmp_path / "r")]):
        assert main(args) == 2, args
        err = capsys.readouterr().err
        assert err.startswith(want) and err.count("\n") == 1, (args, err)
    assert not (tmp_path / "r").exists()
    with pytest.raises(SuspensionSimError, match="corrupt MCAP log"):
        read_log(bad)


def test_inspect_quick_reads_only_the_summary(log, tmp_path, capsys):
    """--quick skips the check: a header the seeking reader never reads goes unnoticed, as documented."""
    bad = tmp_path / "header.mcap"
    bad.write_bytes(DAMAGE["one header byte"](log.read_bytes()))
    assert main(["inspect", "--quick", str(bad)]) == 0
    assert "/signals" in capsys.readouterr().out
    assert main(["inspect", str(bad)]) == 2
