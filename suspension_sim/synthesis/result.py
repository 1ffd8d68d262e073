"""What a synthesis method returns, before verification (no solver imported here)."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .solver import SolveInfo


@dataclass(frozen=True)
class SynthesisResult:
    """A controller and its certificate.

    Attributes
    ----------
    K : ndarray
        ``u = K x`` (``u = K y`` for static output feedback), unscaled; the
        feedthrough ``D`` of a dynamic controller.
    bound : float
        The guaranteed value as the seeds print it: ``sqrt(Tr Z)`` for H2,
        ``gamma`` for H-infinity, ``beta`` for SOF; for Youla the solver's
        frequency-gridded H-infinity cost.
    norm : str
        Which norm ``bound`` bounds: ``"h2"``, ``"hinf"`` or ``"sof-cost"``.
    over_polytope : bool
        True if the bound is guaranteed on the whole polytope (guaranteed
        cost), False if it holds at the nominal point only.
    solver : SolveInfo or None
    residuals : dict
        Minimum eigenvalue of each LMI's "positive" side at the solution;
        negative beyond solver tolerance means the certificate is violated.
    extra_bounds : dict
        Other guaranteed values, e.g. the prescribed ``hinf`` of a mixed design.
    details : dict
        Method-specific, JSON-able (the SOF's ``rho``, ``eta``; a dynamic
        controller's realization).
    weights : dict or None
        The performance weights the method used, where they are not the
        spec's ``[design.weights]`` (Youla's ``W1``-``W3``).
    certificate : object or None
        What the method's verification needs beyond the above and is not
        written to the artifact (Youla: its ``YoulaResult``).
    """

    K: np.ndarray
    bound: float
    norm: str
    over_polytope: bool
    solver: SolveInfo | None
    residuals: dict = field(default_factory=dict)
    extra_bounds: dict = field(default_factory=dict)
    details: dict = field(default_factory=dict)
    weights: dict | None = None
    certificate: object | None = None
