"""The one exception type for expected errors (bad input, infeasible designs).

The CLI turns it into a one-line ``error: ...`` message and exit code 2.
Anything else escaping is a bug.
"""
from __future__ import annotations

import contextlib
import os
import sys
import tempfile
from typing import Iterator


class SuspensionSimError(Exception):
    """An expected error, carrying where it happened.

    Parameters
    ----------
    message : str
        One line saying what is wrong.
    file : str, optional
        The file the error is about.
    key : str, optional
        The dotted key (``design.weights.rho``) or value the error is about.
    """

    def __init__(self, message: str, *, file: str | None = None, key: str | None = None):
        super().__init__(message)
        self.message = message
        self.file = file
        self.key = key

    def __str__(self) -> str:
        where = ": ".join(str(p) for p in (self.file, self.key) if p)
        return f"{where}: {self.message}" if where else self.message

    def __reduce__(self):
        """Pickled whole (file and key too): a campaign worker's error reaches the parent as raised."""
        return _rebuild, (type(self), self.message, self.file, self.key)


def _rebuild(kind, message, file, key):
    return kind(message, file=file, key=key)


class InfeasibleDesign(SuspensionSimError):
    """The LMI solver found no solution, or a solution that failed verification."""


@contextlib.contextmanager
def native_output_captured() -> Iterator[list[str]]:
    """Send what native code writes to stderr (fd 2) into a buffer for the block's duration.

    Solvers written in Rust (Clarabel) print a panic message, and a backtrace
    when ``RUST_BACKTRACE`` is set in the user's environment, before Python
    sees the exception; an expected error must stay one line.  Inside the
    block ``RUST_BACKTRACE`` is 0 and fd 2 goes to a temporary file; the
    yielded list receives the captured lines when the block ends, so a
    caller may quote them.  Python's own ``sys.stderr`` writes are flushed
    first and captured likewise.
    """
    lines: list[str] = []
    try:
        sys.stderr.flush()
    except (OSError, ValueError):
        pass
    saved = os.dup(2)
    backtrace = os.environ.get("RUST_BACKTRACE")
    with tempfile.TemporaryFile() as sink:
        os.dup2(sink.fileno(), 2)
        os.environ["RUST_BACKTRACE"] = "0"
        try:
            yield lines
        finally:
            try:
                sys.stderr.flush()
            except (OSError, ValueError):
                pass
            os.dup2(saved, 2)
            os.close(saved)
            if backtrace is None:
                os.environ.pop("RUST_BACKTRACE", None)
            else:
                os.environ["RUST_BACKTRACE"] = backtrace
            sink.seek(0)
            lines.extend(sink.read().decode("utf-8", "replace").splitlines())
