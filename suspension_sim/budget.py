"""Bounded work: a run's size is estimated before anything is allocated.

A run records ``samples x signals x simulations`` numbers (8 bytes each),
and MuJoCo takes ``physics steps x simulations`` steps.  Past the limit,
:data:`DEFAULT_LIMIT` (2e8) of either, the run is refused with a one-line
error that gives the estimate and how to raise the limit:
``suspension-sim --max-values N`` on the command line, or the environment
variable ``SUSPENSION_SIM_MAX_VALUES`` (which campaign workers inherit).
2e8 values are 1.6 GB for one copy of the records, about a 3-hour quarter-car
run at a 1 ms control step over 9 simulations; 2e8 physics steps are about
47 minutes of MuJoCo on this project's 2-core machine (14 us per quarter-car
step).  The shipped scenarios use under 1% of either.
"""
from __future__ import annotations

import os

from .errors import SuspensionSimError

DEFAULT_LIMIT = 200_000_000
ENVIRONMENT = "SUSPENSION_SIM_MAX_VALUES"
OPTION = "--max-values"


def limit() -> int:
    """The limit in force: ``$SUSPENSION_SIM_MAX_VALUES`` if set, else :data:`DEFAULT_LIMIT`."""
    text = os.environ.get(ENVIRONMENT)
    if not text:
        return DEFAULT_LIMIT
    try:
        value = int(float(text))
    except (ValueError, OverflowError):
        raise SuspensionSimError(f"must be a positive number of values, got {text!r}", key=ENVIRONMENT) from None
    if value < 1:
        raise SuspensionSimError(f"must be a positive number of values, got {text!r}", key=ENVIRONMENT)
    return value


def check(samples: float, signals: float, simulations: float = 1, *, what: str = "the run",
          file: str | None = None, key: str | None = None) -> int:
    """``samples * signals * simulations``, or a one-line error if it is past :func:`limit`.

    Arguments may be floats (an estimate from a duration), so an absurd
    duration is caught before it becomes an integer too large for numpy.
    """
    estimate = float(samples) * float(signals) * float(simulations)
    cap = limit()
    if not estimate <= cap:   # also catches nan
        raise SuspensionSimError(
            f"{what} would hold {samples:.4g} samples x {signals:.4g} signals x {simulations:.4g} simulation(s) "
            f"= {estimate:.3g} values, past the limit of {cap:.3g}; raise it with {OPTION} N "
            f"(or {ENVIRONMENT})", file=file, key=key)
    return int(estimate)


def check_steps(steps: float, simulations: float = 1, *, what: str = "the run", file: str | None = None,
                key: str | None = None) -> int:
    """``steps * simulations`` MuJoCo steps, or a one-line error past :func:`limit`."""
    estimate = float(steps) * float(simulations)
    cap = limit()
    if not estimate <= cap:
        raise SuspensionSimError(
            f"{what} would take {steps:.4g} physics steps x {simulations:.4g} simulation(s) = {estimate:.3g} "
            f"MuJoCo steps, past the limit of {cap:.3g}; raise it with {OPTION} N (or {ENVIRONMENT})",
            file=file, key=key)
    return int(estimate)


def signals(compiled) -> int:
    """How many numbers per sample a simulation of ``compiled`` records (the runner's and log's arrays;
    a contact tier's every sensor too, kept each step until its tyres are read)."""
    m = compiled.model
    sensors = m.nsensordata if compiled.options.tyre != "point" else 0
    return 2 * (m.nq + m.nv + m.na) + len(compiled.states) + 6 * m.nu + sensors
