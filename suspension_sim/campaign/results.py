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

from ..errors import SuspensionSimError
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
    """Rows already in ``path`` (with the same columns), by job key; a torn last line is dropped."""
    if not path.is_file():
        return {}
    with path.open(newline="") as f:
        reader = csv.reader(f)
        head = next(reader, None)
        if head != header:
            raise SuspensionSimError("has other columns than this campaign's: use another output directory",
                                     file=str(path))
        rows = {}
        for rec in reader:
            if len(rec) == len(header):
                row = dict(zip(header, rec))
                rows[row["job"]] = typed_row(row)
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
    new = not path.is_file()
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=header, lineterminator="\n")
    if new:
        w.writeheader()
    for r in rows:
        w.writerow({k: _cell(r.get(k, "")) for k in header})
    with path.open("a", newline="") as f:
        f.write(buf.getvalue())
        f.flush()
        os.fsync(f.fileno())


def write_rows(path: Path, header: list[str], rows: list[dict]) -> None:
    tmp = path.with_suffix(".csv.tmp")
    with tmp.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=header, lineterminator="\n")
        w.writeheader()
        for r in rows:
            w.writerow({k: _cell(r.get(k, "")) for k in header})
    os.replace(tmp, path)


def _cell(v):
    if isinstance(v, float):
        return repr(v) if math.isfinite(v) else ("" if math.isnan(v) else str(v))
    if v is None:
        return ""
    return v
