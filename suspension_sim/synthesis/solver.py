"""Clarabel, configured in one place: the settings of every design solve and the retry policy.

Every LMI in this package is solved by Clarabel, either through cvxpy (the
literal formulations) or directly on conic data (``conic``).  Both paths take
their settings and their retries from here.

Settings are per problem family, not per call site:

* ``LMI``: the H2, H-infinity and mixed LMIs.  Static regularization is kept
  small because the LMIs carry an explicit margin that it would otherwise
  blur; tolerances ``TOLERANCES``.
* ``THEOREM1`` and ``THEOREM1_DIRECT``: the paper's Theorem 1 (static output
  feedback), literal and direct.  Regularization 1e-7 and 200 iterations;
  the literal form keeps Clarabel's default tolerances (1e-8), which the
  shipped SOF design was made with, the direct one ``TOLERANCES``.

Retry policy: a solve that neither succeeds nor is certified infeasible is
tried once more with the next entry of an attempt list, which toggles
Clarabel's own equilibration (``EQUILIBRATE_THEN_NOT`` by default;
``NOT_THEN_EQUILIBRATE`` where the data are already equilibrated by hand).
A Rust panic inside Clarabel surfaces as ``BaseException`` and counts as a
failed attempt; ``KeyboardInterrupt`` still propagates.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Sequence

from ..errors import native_output_captured

TOLERANCES = dict(tol_gap_abs=1e-7, tol_gap_rel=1e-7, tol_feas=1e-7)

LMI = dict(static_regularization_constant=1e-8, max_iter=400, **TOLERANCES)
THEOREM1 = dict(static_regularization_constant=1e-7, max_iter=200)
THEOREM1_DIRECT = dict(static_regularization_constant=1e-7, max_iter=200, **TOLERANCES)

#: Direct solves only: one thread inside Clarabel (its PSD cones are small; see ``conic.serial_blas``).
DIRECT = dict(max_threads=1)

EQUILIBRATE_THEN_NOT: tuple[dict, ...] = ({}, {"equilibrate_enable": False})
NOT_THEN_EQUILIBRATE: tuple[dict, ...] = ({"equilibrate_enable": False}, {})


@dataclass(frozen=True)
class SolveInfo:
    """How a design was solved: solver name, its final status, wall time and iterations."""

    name: str
    status: str
    seconds: float
    iterations: int | None

    def to_json(self) -> dict:
        return {"name": self.name, "status": self.status, "seconds": self.seconds, "iterations": self.iterations}


def with_retries(solve_once: Callable[[dict], str], attempts: Sequence[dict],
                 final: Callable[[str], bool]) -> tuple[str, int]:
    """``(status, tries)``: ``solve_once(extra_settings)`` over ``attempts`` until ``final(status)``.

    ``solve_once`` returns the solver's status; an exception other than
    ``KeyboardInterrupt`` (a solver error, a Rust panic) is a failed attempt
    whose status names the exception.
    """
    status, tries = "not solved", 0
    for extra in attempts:
        tries += 1
        try:
            with native_output_captured():   # a Rust panic's message (and backtrace) stays off stderr
                status = solve_once(extra)
        except BaseException as exc:    # noqa: BLE001 - pyo3 PanicException derives from BaseException
            if isinstance(exc, (KeyboardInterrupt, SystemExit)):
                raise
            status = f"solver error ({type(exc).__name__}: {exc})".splitlines()[0]
            continue
        if final(status):
            break
    return status, tries
