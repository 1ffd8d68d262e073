"""Controller design specs (``controllers/*.toml``), parsed and validated.

Example::

    [plant]
    model = "thesis-quarter"
    [plant.parameters]        # optional overrides of nominal values
    M_c = 300.0
    [plant.uncertainty]       # relative half-range, or [low, high]
    M_s = 0.2
    [design]
    method = "h2-guaranteed-cost"
    disturbance = "step"      # thesis change of variables; "road": B1 = road input
    [design.weights]
    alpha = 10.0
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from .config import Table, check_number, load_toml
from .errors import SuspensionSimError
from .parameters import resolve
from .plants import get_model

MAX_WEIGHT = 1e12      # a design weight past this is a typo (the thesis's smallest is rho = 8e-10)
MAX_SAMPLES = 10_000   # interior samples checked per design
MAX_RITZ = 50          # Youla: Ritz basis functions
MAX_GRID = 100_000     # Youla: time and frequency grid points
MAX_HORIZON = 1e4      # s, Youla step-constraint horizon

METHODS = ("lqr", "h2", "h2-guaranteed-cost", "hinf", "hinf-guaranteed-cost", "mixed-h2-hinf",
           "sof-guaranteed-cost", "youla")


@dataclass(frozen=True)
class SofSpec:
    """Static output feedback options (paper, Theorem 1)."""

    rho: float | None            # None: tuned by differential evolution
    eta: float | None
    initial_box: tuple[float, ...]
    peak: Mapping[str, float]    # measured output name -> gamma^l
    R: tuple[tuple[float, ...], ...] | None
    measured: tuple[str, ...]
    controlled: tuple[str, ...]
    tuning: Mapping[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class YoulaOptions:
    """The ``[design.youla]`` table.

    Attributes
    ----------
    a, N : float, int
        Ritz basis ``Q_i = (a/(s+a))^i``, ``i = 1..N`` (3.145); thesis a = 15, N = 5.
    W1, W2, W3 : float
        Static weights on ``r - y_c`` (m/m), ``y_c - y_s`` (m/m), ``u`` (1/N).
    tracking_limit : float or None
        m per m of road step: ``y_c - r <= limit`` at all times (overshoot)
        and ``|y_c - r| <= limit`` from ``settle_time`` on.
    settle_time : float
        s, < ``horizon``.
    force_limit : float or None
        N per m of road step: ``|u(t)| <= limit``.
    horizon : float
        s, the step-response window the constraints are imposed on.
    time_points, freq_points : int
        Constraint time grid (uniform on [0, horizon]) and objective
        frequency grid (logarithmic on ``freq_range``, rad/s).
    nominal : str
        ``"poles"`` (thesis §5.5 eigenvalues) or ``"lqr"`` (thesis LQR gain).
    observer : str
        ``"known-input"`` or ``"output-only"`` (see the module notes).
    dc_tracking : bool
        Require ``y_c / r = 1`` at zero frequency (no steady-state tracking
        error; an affine equality in the ``X_i``).  Without it the H-infinity
        objective, whose peak is elsewhere, leaves a static error.
    """

    a: float = 15.0
    N: int = 5
    W1: float = 1.0
    W2: float = 1.0
    W3: float = 8e-6
    tracking_limit: float | None = None
    settle_time: float = 1.0
    force_limit: float | None = None
    horizon: float = 3.0
    time_points: int = 1501
    freq_points: int = 400
    freq_range: tuple[float, float] = (0.1, 1e4)
    nominal: str = "poles"
    observer: str = "known-input"
    dc_tracking: bool = True
    lqr_weights: dict = field(default_factory=lambda: {"alpha": 10.0, "beta": 1.0, "rho": 8e-10})


def check_options(o: YoulaOptions, design: str = "design") -> None:
    """One-line errors for a non-proper basis or inconsistent units."""
    def bad(key, msg):
        return SuspensionSimError(f"design {design!r}: {msg}", key=f"design.youla.{key}")
    if not (np.isfinite(o.a) and o.a > 0):
        raise bad("a", f"Ritz basis (a/(s+a))^i needs a > 0 to be stable and proper, got {o.a:g}")
    if int(o.N) != o.N or o.N < 1:
        raise bad("N", f"Ritz basis needs N >= 1 elements, got {o.N}")
    for k in ("W1", "W2", "W3"):
        if getattr(o, k) < 0:
            raise bad(f"weights.{k}", f"must be >= 0, got {getattr(o, k):g}")
    if o.W1 == 0 and o.W2 == 0 and o.W3 == 0:
        raise bad("weights", "all weights are zero")
    if not o.horizon > 0:
        raise bad("horizon", f"step horizon must be > 0 s, got {o.horizon:g}")
    if not 0 <= o.settle_time < o.horizon:
        raise bad("settle_time", f"must lie in [0, horizon = {o.horizon:g} s), got {o.settle_time:g} s")
    if o.tracking_limit is not None and not o.tracking_limit > 0:
        raise bad("tracking_limit", f"must be > 0 (m per m of step), got {o.tracking_limit:g}")
    if o.force_limit is not None and not o.force_limit > 0:
        raise bad("force_limit", f"must be > 0 (N per m of step), got {o.force_limit:g}")
    if o.time_points < 10:
        raise bad("time_points", f"need >= 10, got {o.time_points}")
    if o.freq_points < 20:
        raise bad("freq_points", f"need >= 20, got {o.freq_points}")
    lo, hi = o.freq_range
    if not 0 < lo < hi:
        raise bad("freq_range", f"need 0 < low < high (rad/s), got [{lo:g}, {hi:g}]")
    if o.nominal not in ("poles", "lqr"):
        raise bad("nominal", f"must be \"poles\" or \"lqr\", got {o.nominal!r}")
    if o.observer not in ("known-input", "output-only"):
        raise bad("observer", f"must be \"known-input\" or \"output-only\", got {o.observer!r}")


@dataclass(frozen=True)
class DesignSpec:
    name: str
    model: str
    passive: bool
    parameters: Mapping[str, float]
    uncertainty: Mapping[str, Any]
    method: str
    disturbance: str
    step: tuple[float, ...] | None
    uncertain_disturbance: bool
    weights: Mapping[str, float]
    gamma: float | None
    samples: int
    seed: int
    sof: SofSpec | None
    source: Mapping[str, Any]
    file: str | None = None
    youla: YoulaOptions | None = None     # method = "youla" only


def load_spec(path: str | Path) -> DesignSpec:
    return parse_spec(load_toml(path), name=Path(path).stem, file=str(path))


def parse_spec(data: Mapping[str, Any], name: str = "design", file: str | None = None) -> DesignSpec:
    top = Table(data, "", file)
    plant = top.table("plant")
    model_name = plant.get("model", str)
    try:
        model = get_model(model_name)
    except SuspensionSimError as exc:
        raise SuspensionSimError(exc.message, file=file, key="plant.model") from None
    variant = plant.get("variant", str, "active", choices=("active", "passive"))
    params = plant.table("parameters")
    overrides = {k: params.raw(k) for k in list(params.data)}
    params.done()
    try:
        resolve(model_name, overrides, model.actuators)
    except SuspensionSimError as exc:
        raise SuspensionSimError(exc.message, file=file, key=exc.key) from None
    unc = plant.table("uncertainty")
    uncertainty = {k: unc.raw(k) for k in list(unc.data)}
    unc.done()
    plant.done()

    design = top.table("design")
    method = design.get("method", str, choices=METHODS)
    default_dist = "road" if model.step == () or method == "youla" else "step"
    disturbance = design.get("disturbance", str, default_dist, choices=("step", "road"))
    if method == "youla" and disturbance != "road":
        raise design.error("disturbance", "a youla design's exogenous input is the road height (thesis §5.5): "
                                          "use \"road\"")
    step = design.numbers("step", None, length=len(model.disturbances))
    wt = design.table("weights")
    weights = dict(model.weights)
    for k in list(wt.data):
        if k not in model.weights:
            raise wt.error(k, f"unknown weight for {model_name}; known: {', '.join(model.weights)}")
        weights[k] = wt.nonnegative(k, at_most=MAX_WEIGHT)
    wt.done()
    gamma = design.positive("gamma", None)
    if method == "mixed-h2-hinf" and gamma is None:
        raise design.error("gamma", "mixed-h2-hinf needs the prescribed H-infinity bound gamma")
    sof = _parse_sof(design, model) if method == "sof-guaranteed-cost" else None
    youla = _parse_youla(design, name) if method == "youla" else None
    if method != "youla" and design.has("youla"):
        raise design.error("youla", "only for method = \"youla\"")
    spec = DesignSpec(
        name=name, model=model_name, passive=variant == "passive", parameters=overrides,
        uncertainty=uncertainty, method=method, disturbance=disturbance, step=step,
        uncertain_disturbance=design.get("uncertain_disturbance", bool, False),
        weights=weights, gamma=gamma,
        samples=design.count("samples", 20, maximum=MAX_SAMPLES), seed=design.count("seed", 0, maximum=2 ** 32 - 1),
        sof=sof, source=dict(data), file=file, youla=youla)
    design.done()
    top.done()
    return spec


def _list(table: Table, key: str, values, length: int | None) -> list:
    if not isinstance(values, list):
        raise table.error(key, f"expected a list, got {values!r}")
    if length is not None and len(values) != length:
        raise table.error(key, f"needs {length} values, got {len(values)}")
    return values


QUANSER_SOF_DEFAULTS = dict(initial_box=(0.02, 0.15, 0.02, 0.15), peak={"x1": 0.035},
                            measured=("x1", "x2"), controlled=("x1", "x3"))


def _parse_sof(design: Table, model) -> SofSpec:
    defaults = QUANSER_SOF_DEFAULTS if model.name == "quanser-bench" else {}
    def names(key):
        return design.names(key, model.states, tuple(defaults[key]) if key in defaults else ..., what="state",
                            min_length=1)
    measured, controlled = names("measured"), names("controlled")
    box = design.get("initial_box", list, list(defaults.get("initial_box", ())) or ...)
    box = tuple(check_number(v, file=design.file, key=design.key("initial_box"), at_least=0.0)
                for v in _list(design, "initial_box", box, len(model.states)))
    peak_tab = design.table("peak")
    peak = {k: peak_tab.positive(k) for k in list(peak_tab.data)} if peak_tab.data else dict(defaults.get("peak", {}))
    for k in peak:
        if k not in measured:
            raise peak_tab.error(k, f"peak limits apply to measured outputs {', '.join(measured)}")
    peak_tab.done()
    R = design.matrix("R", None, shape=(len(controlled), len(controlled)), positive_definite=True)
    if R is not None:
        R = tuple(tuple(float(v) for v in row) for row in R)
    rho, eta = (_tunable(design, k) for k in ("rho", "eta"))
    tuning = design.table("tuning")
    tune = {k: tuning.raw(k) for k in list(tuning.data)}
    for k in tune:
        if k not in ("bounds", "popsize", "maxiter", "seed", "tol"):
            raise tuning.error(k, "unknown key")
    tuning.done()
    return SofSpec(rho, eta, box, peak, R, measured, controlled, tune)


def _tunable(design: Table, key: str) -> float | None:
    if isinstance(design.raw(key, "tune"), str):
        if design.get(key, str, "tune") != "tune":
            raise design.error(key, f"must be a number or \"tune\", got {design.raw(key)!r}")
        return None
    return design.positive(key)


def _parse_youla(design: Table, name: str):
    """``[design.youla]`` (thesis §5.5): Ritz basis, weights, step constraints, grids."""
    tab = design.table("youla")
    d = YoulaOptions()
    wt = tab.table("weights")
    weights = {k: wt.nonnegative(k, getattr(d, k), at_most=MAX_WEIGHT) for k in ("W1", "W2", "W3")}
    wt.done()
    rng = tab.get("freq_range", list, list(d.freq_range))
    rng = tuple(check_number(v, file=tab.file, key=tab.key("freq_range"), above=0.0, at_most=1e9)
                for v in _list(tab, "freq_range", rng, 2))
    opts = YoulaOptions(
        a=tab.positive("a", d.a), N=tab.count("N", d.N, minimum=1, maximum=MAX_RITZ), **weights,
        tracking_limit=tab.positive("tracking_limit", None), settle_time=tab.nonnegative("settle_time", d.settle_time),
        force_limit=tab.positive("force_limit", None), horizon=tab.positive("horizon", d.horizon, at_most=MAX_HORIZON),
        time_points=tab.count("time_points", d.time_points, minimum=2, maximum=MAX_GRID),
        freq_points=tab.count("freq_points", d.freq_points, minimum=2, maximum=MAX_GRID),
        freq_range=rng, nominal=tab.get("nominal", str, d.nominal, choices=("poles", "lqr")),
        observer=tab.get("observer", str, d.observer, choices=("known-input", "output-only")),
        dc_tracking=tab.get("dc_tracking", bool, d.dc_tracking))
    tab.done()
    try:
        check_options(opts, name)
    except SuspensionSimError as exc:
        raise SuspensionSimError(exc.message, file=design.file, key=exc.key) from None
    return opts
