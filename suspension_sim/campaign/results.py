"""A campaign's results file, ``DIR/results.csv``: one row per simulation, appended batch by batch.

Each row holds its ``job`` key, so a rerun into the same directory skips every batch whose rows are all
there (resume): rows are appended and fsynced as each batch finishes, a torn last line is dropped on
reading, and the file is rewritten in job order at the end.
"""
from __future__ import annotations

import csv
import io
import math
import os
from pathlib import Path
from typing import Sequence

from ..config import read_text
from ..errors import SuspensionSimError
from ..files import atomic_open, cannot_write, signals_held
from .jobs import COLUMNS, Job
from .parse import Campaign


def header(c: Campaign) -> list[str]:
    """The columns of ``c``'s results: :data:`COLUMNS`, then the swept parameters and road keys."""
    return list(COLUMNS) + [f"param_{p}" for p in c.parameters] + [f"road_{k}" for k in c.road_keys]


class ResultsFile:
    """The rows of ``path`` by job key, kept in step with the file as batches finish."""

    def __init__(self, path: Path, columns: list[str]):
        self.path, self.columns = path, columns
        self.rows = read_results(path, columns)

    def finished(self, job: Job) -> bool:
        return all(k in self.rows for k in job.keys)

    def append(self, rows: list[dict]) -> None:
        append_rows(self.path, self.columns, rows)
        for r in rows:
            self.rows[r["job"]] = r

    def rewrite(self, jobs: Sequence[Job]) -> list[dict]:
        """Write the file again in job order; its rows as read back (one type per column)."""
        write_rows(self.path, self.columns, [self.rows[k] for j in jobs for k in j.keys])
        back = read_results(self.path, self.columns)
        return [back[k] for j in jobs for k in j.keys]


def read_results(path: Path, header: list[str]) -> dict[str, dict]:
    """Rows already in ``path`` (with the same columns), by job key; a torn last line is dropped (and a file
    without one whole line, a header torn by a kill, holds no rows)."""
    if not path.is_file():
        return {}
    text = read_text(path, "a results file (CSV)")
    if "\n" not in text:
        return {}
    try:   # only whole lines: a last one without its newline is torn, even where its cells look complete
        reader = csv.reader(io.StringIO(text[:text.rindex("\n") + 1], newline=""))
        head = next(reader, None)
        if head != header:
            raise SuspensionSimError("has other columns than this campaign's: use another output directory",
                                     file=str(path))
        rows = {}
        for rec in reader:
            if len(rec) == len(header):
                row = dict(zip(header, rec))
                rows[row["job"]] = typed_row(row)
    except csv.Error as exc:
        raise SuspensionSimError(f"malformed CSV ({exc}): use another output directory", file=str(path)) from None
    return rows


def typed_row(row: dict) -> dict:
    out = {}
    for k, v in row.items():
        if v in ("True", "False"):
            out[k] = v == "True"
        else:
            try:
                out[k] = float(v) if k not in ("job", "batch") else v
            except ValueError:
                out[k] = v
    return out


def append_rows(path: Path, header: list[str], rows: list[dict]) -> None:
    """Append ``rows`` (and the header, to a new file) and fsync: all of them, or none.

    A write that fails (a full disk, a file-size limit) is cut off again, so the rows already there stay
    exactly as they were and a rerun resumes from them; an interrupt waits until the rows are down.  A torn
    last line left by a process killed mid-append is cut off first, so it cannot join the new rows.
    """
    head, buf = io.StringIO(), io.StringIO()
    csv.DictWriter(head, fieldnames=header, lineterminator="\n").writeheader()
    w = csv.DictWriter(buf, fieldnames=header, lineterminator="\n")
    for r in rows:
        w.writerow({k: _cell(r.get(k, "")) for k in header})
    try:
        with signals_held():
            fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o666)
            try:
                _append(fd, head.getvalue(), buf.getvalue())
            finally:
                os.close(fd)
    except OSError as exc:
        raise cannot_write(path, exc) from None


def _append(fd: int, head: str, body: str) -> None:
    """Write ``body`` (after ``head`` if the file holds no whole line) at the end of ``fd``'s whole lines;
    on failure cut the file back to them.  Unbuffered, so nothing is left to flush after a failure."""
    keep = _whole_lines(fd, os.fstat(fd).st_size)
    data = memoryview(((head if keep == 0 else "") + body).encode("utf-8"))
    try:
        os.ftruncate(fd, keep)
        at = keep
        while data:
            n = os.pwrite(fd, data, at)
            data, at = data[n:], at + n
        os.fsync(fd)
    except OSError:
        os.ftruncate(fd, keep)   # the rows already there, as they were
        os.fsync(fd)
        raise


def _whole_lines(fd: int, size: int) -> int:
    """The length of the file's content up to and including its last newline."""
    step = 1 << 16
    end = size
    while end > 0:
        start = max(0, end - step)
        chunk = os.pread(fd, end - start, start)
        i = chunk.rfind(b"\n")
        if i >= 0:
            return start + i + 1
        end = start
    return 0


def write_rows(path: Path, header: list[str], rows: list[dict]) -> None:
    """The whole file, atomically (:mod:`suspension_sim.files`): the new rows, or the previous file."""
    with atomic_open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=header, lineterminator="\n")
        w.writeheader()
        for r in rows:
            w.writerow({k: _cell(r.get(k, "")) for k in header})


def _cell(v):
    if isinstance(v, float):
        return repr(v) if math.isfinite(v) else ("" if math.isnan(v) else str(v))
    if v is None:
        return ""
    return v
