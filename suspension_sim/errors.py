"""The one exception type for expected errors (bad input, infeasible designs).

The CLI turns it into a one-line ``error: ...`` message and exit code 2.
Anything else escaping is a bug.
"""
from __future__ import annotations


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


class InfeasibleDesign(SuspensionSimError):
    """The LMI solver found no solution, or a solution that failed verification."""
