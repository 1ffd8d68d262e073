"""Youla (Q) parametrized dynamic output feedback for the quarter car (thesis §3.7, §5.5).

The thesis's third method.  The quarter car in standard form (fig. 5.55,
(5.26)-(5.28)): exogenous input ``w = r`` (road height, m), control ``u``
(N), measurements ``y = (r, y_c, y_s)`` and controlled outputs::

    z = [W1 (r - y_c),  W2 (y_c - y_s),  W3 u]                        (§5.5)

All stabilizing controllers are ``K = F_l(J, Q)``, ``Q`` in RH-infinity
(Theorem 3.7.1, (3.137)), built here from the state-space doubly coprime
factorization of an observer-based nominal controller (state feedback
``F``, observer gain ``L``; Zhou et al. 1996, which the thesis cites for
Lemma 3.7.1).  The closed loop is affine in ``Q`` (Theorem 3.7.3, (3.140)-
(3.141))::

    H = T1 + T2 Q T3

(the thesis writes ``T1 - T2 Q T3``; the sign is absorbed in ``Q``).  The
Ritz approximation (3.143)-(3.146) restricts ``Q = sum_i X_i Q_i``,
``Q_i = (a/(s+a))^i``, ``i = 1..N``, ``X_i`` a 1x3 row (one entry per
measurement).  The problem is then finite dimensional and convex in the
``X_i`` (Boyd & Barratt 1991): the H-infinity objective is sampled on a
logarithmic frequency grid (an epigraph ``||H(j w_l)|| <= t``, one second-
order cone per frequency; ``w`` is scalar so ``H`` is a column and its
largest singular value its Euclidean norm), and step-response constraints
(tracking of ``y_c``, force) are affine in the ``X_i`` on a time grid.
Both are semi-infinite constraints: after each solve the points of 10x
finer frequency and time grids where the solution exceeds are added and the
problem re-solved (an exchange method), so the gridded bound ends within
~1e-6 of the true norm.

Nominal controller.  The thesis gives only the eigenvalues of ``T1``
(§5.5: -49.68 +- 102.93j, -49.68 +- 102.93j, -3.98 +- 11.41j).  By default
``F`` places ``A + B2 F`` at {-49.68 +- 102.93j, -3.98 +- 11.41j} and ``L``
places ``A + L C2`` at the same four values; ``nominal = "lqr"`` takes
``F`` from the thesis LQR instead.  The road height is measured, so the
default observer (``observer = "known-input"``) takes it as a known input
(the first column of ``L`` is ``-B1``): the estimation error is then not
excited by ``r``, ``T3 = [1, 0, 0]'`` is constant, and only the first entry
of each ``X_i`` changes ``H`` (the other two change only the loop's
response to initial estimation errors and are fixed at zero).  With
``observer = "output-only"`` the observer ignores ``r`` and all three
entries enter.

Everything is re-checked independently of the solver: closed-loop
eigenvalues of the LFT of plant and final controller realization, its
H-infinity norm by Hamiltonian bisection (with feedthrough: ``z1`` has
``D = W1``) cross-checked by a dense sweep, and the step constraints by
simulating that realization on a grid 20x finer than the design's.

``observer = "output-only"`` is numerically fragile: the three innovation
channels are nearly dependent, the optimal ``X_i`` grow to ~1e18 and the
realization's closed loop computes as unstable; verification rejects it.
"""
from __future__ import annotations

from dataclasses import dataclass

import cvxpy as cp
import numpy as np
import scipy.signal

from .. import analysis
from ..errors import SuspensionSimError
from ..lti import StateSpace, series
from ..plants import get_model, nominal_values
from ..spec import YoulaOptions, check_options
from ..verification import Verification
from .lmi import solve
from .result import SynthesisResult
from .solver import SolveInfo

INPUTS = ("r", "y_c", "y_s")
OUTPUTS = ("u",)
THESIS_POLES = (complex(-49.68, 102.93), complex(-3.98, 11.41))


# ---------------------------------------------------------------- state-space helpers

def ritz_basis(a: float, N: int) -> list[StateSpace]:
    """``Q_i = (a/(s+a))^i``, ``i = 1..N`` (3.145), each stable and strictly proper.

    ``Q_i`` is realized as the i-th state of the chain ``xi_1' = -a xi_1 + a v``,
    ``xi_k' = -a xi_k + a xi_{k-1}``.
    """
    if not (np.isfinite(a) and a > 0):
        raise SuspensionSimError(f"Ritz basis (a/(s+a))^i needs a > 0 to be stable and proper, got {a:g}")
    if int(N) != N or N < 1:
        raise SuspensionSimError(f"Ritz basis needs N >= 1 elements, got {N}")
    A, B = _chain(a, N)
    return [StateSpace(A[:i, :i], B[:i], np.eye(N)[i - 1:i, :i], np.zeros((1, 1))) for i in range(1, N + 1)]


def _chain(a: float, N: int):
    A = -a * np.eye(N) + a * np.eye(N, k=-1)
    B = np.zeros((N, 1))
    B[0, 0] = a
    return A, B


# ---------------------------------------------------------------- the quarter car in standard form

@dataclass(frozen=True)
class StandardForm:
    """Plant ``x' = A x + B1 r + B2 u``; ``y = C2 x + D21 r``; ``o = Co x + Dou u`` with
    ``o = (y_s, y_c, u)``; ``z = Zo o + Zr r``."""

    A: np.ndarray
    B1: np.ndarray
    B2: np.ndarray
    C2: np.ndarray
    D21: np.ndarray
    Co: np.ndarray
    Dou: np.ndarray
    Zo: np.ndarray
    Zr: np.ndarray


def standard_form(plant, o: YoulaOptions) -> StandardForm:
    """(5.26)-(5.28) for the active thesis quarter car (states y_s, y_c, dy_s, dy_c)."""
    if tuple(plant.states) != ("y_s", "y_c", "dy_s", "dy_c"):
        raise SuspensionSimError(f"youla: written for the thesis quarter car, got states {plant.states}")
    C2 = np.array([[0.0, 0, 0, 0], [0, 1, 0, 0], [1, 0, 0, 0]])       # y = (r, y_c, y_s)
    D21 = np.array([[1.0], [0], [0]])
    Co = np.array([[1.0, 0, 0, 0], [0, 1, 0, 0], [0, 0, 0, 0]])       # o = (y_s, y_c, u)
    Dou = np.array([[0.0], [0], [1]])
    Zo = np.array([[0, -o.W1, 0], [-o.W2, o.W2, 0], [0, 0, o.W3]])
    Zr = np.array([[o.W1], [0], [0]])
    return StandardForm(plant.A, plant.B1, plant.B2, C2, D21, Co, Dou, Zo, Zr)


def _place(A, B, poles):
    res = scipy.signal.place_poles(A, B, np.asarray(poles), method="YT")
    return -res.gain_matrix


def nominal_gains(sf: StandardForm, o: YoulaOptions) -> tuple[np.ndarray, np.ndarray]:
    """``(F, L)`` with ``A + B2 F`` and ``A + L C2`` Hurwitz (see the module notes)."""
    poles = [p for q in THESIS_POLES for p in (q, q.conjugate())]
    if o.nominal == "lqr":
        from .lqr import riccati_gain
        w = o.lqr_weights
        C = np.array([[np.sqrt(w["alpha"]), 0, 0, 0], [np.sqrt(w["beta"]), -np.sqrt(w["beta"]), 0, 0], [0, 0, 0, 0]])
        D = np.array([[0.0], [0], [np.sqrt(w["rho"])]])
        F, _ = riccati_gain(sf.A, sf.B2, C, D)
    else:
        F = _place(sf.A, sf.B2, poles)
    Cm = sf.C2[1:]                                  # the measured plant outputs (y_c, y_s)
    Lm = _place(sf.A.T, Cm.T, poles).T
    Lr = -sf.B1 if o.observer == "known-input" else np.zeros_like(sf.B1)
    return F, np.hstack([Lr, Lm])


def factorization(sf: StandardForm, F, L) -> tuple[StateSpace, StateSpace, StateSpace]:
    """``(T1, T2, T3)`` of (3.140) on the outputs ``o`` (Zhou et al. 1996, Thm 12.16)."""
    AF, AL = sf.A + sf.B2 @ F, sf.A + L @ sf.C2
    n = sf.A.shape[0]
    T1 = StateSpace(np.block([[AF, -sf.B2 @ F], [np.zeros((n, n)), AL]]),
            np.vstack([sf.B1, sf.B1 + L @ sf.D21]),
            np.hstack([sf.Co + sf.Dou @ F, -sf.Dou @ F]), np.zeros((3, 1)))
    T2 = StateSpace(AF, sf.B2, sf.Co + sf.Dou @ F, sf.Dou)
    T3 = StateSpace(AL, sf.B1 + L @ sf.D21, sf.C2, sf.D21)
    return T1, T2, T3


def realization(sf: StandardForm, F, L, a: float, X: np.ndarray):
    """Controller ``(Ac, Bc, Cc, Dc)`` for input ``y = (r, y_c, y_s)``, output ``u``.

    ``K = F_l(J, Q)``: observer ``xh' = (A + B2 F + L C2) xh - L y + B2 v``,
    ``u = F xh + v``, ``v = Q (y - C2 xh)``, ``Q = sum_i X_i (a/(s+a))^i``
    realized as one chain of lags per measurement channel that has a non-zero
    column of ``X`` (``X`` is ``(N, 3)``, row ``i`` is ``X_{i+1}``).
    """
    N = X.shape[0]
    chans = [j for j in range(X.shape[1]) if np.any(X[:, j] != 0)]
    Ach, Bch = _chain(a, N)
    nq = N * len(chans)
    Aq = np.kron(np.eye(len(chans)), Ach)
    Bq = np.zeros((nq, 3))
    Cq = np.zeros((1, nq))
    for c, j in enumerate(chans):
        Bq[c * N:(c + 1) * N, j:j + 1] = Bch
        Cq[0, c * N:(c + 1) * N] = X[:, j]
    AK = sf.A + sf.B2 @ F + L @ sf.C2
    Ac = np.block([[AK, sf.B2 @ Cq], [-Bq @ sf.C2, Aq]])
    Bc = np.vstack([-L, Bq])
    Cc = np.hstack([F, Cq])
    return Ac, Bc, Cc, np.zeros((1, 3))


def closed_loop(sf: StandardForm, Ac, Bc, Cc, Dc) -> tuple[StateSpace, StateSpace]:
    """The LFT of plant and controller, from ``r`` to ``z`` and to ``o = (y_s, y_c, u)``."""
    if np.any(Dc != 0):
        Acl = np.block([[sf.A + sf.B2 @ Dc @ sf.C2, sf.B2 @ Cc], [Bc @ sf.C2, Ac]])
        Bcl = np.vstack([sf.B1 + sf.B2 @ Dc @ sf.D21, Bc @ sf.D21])
    else:
        Acl = np.block([[sf.A, sf.B2 @ Cc], [Bc @ sf.C2, Ac]])
        Bcl = np.vstack([sf.B1, Bc @ sf.D21])
    Co = np.hstack([sf.Co + sf.Dou @ Dc @ sf.C2, sf.Dou @ Cc])
    Do = sf.Dou @ Dc @ sf.D21
    out = StateSpace(Acl, Bcl, Co, Do)
    z = StateSpace(Acl, Bcl, sf.Zo @ Co, sf.Zo @ Do + sf.Zr)
    return z, out


# ---------------------------------------------------------------- the convex program

@dataclass(frozen=True)
class YoulaResult:
    """A solved Ritz problem and its controller (``verify`` checks it)."""

    X: np.ndarray                 # (N, 3): row i is X_{i+1} of (3.146)
    F: np.ndarray
    L: np.ndarray
    Ac: np.ndarray
    Bc: np.ndarray
    Cc: np.ndarray
    Dc: np.ndarray
    gridded_bound: float          # the solver's epigraph variable t
    solver: SolveInfo
    standard: StandardForm
    options: YoulaOptions
    frequencies: np.ndarray       # the frequency grid the final solve was bounded on (rad/s)
    exchange: dict                # rounds, frequencies and times of the exchange method


def _grids(o: YoulaOptions):
    w = np.logspace(np.log10(o.freq_range[0]), np.log10(o.freq_range[1]), o.freq_points)
    t = np.linspace(0.0, o.horizon, o.time_points)
    return w, t


def synthesize(plant, o: YoulaOptions, design: str = "design") -> YoulaResult:
    """Solve the gridded Ritz problem of §5.5 (``verify`` checks the controller it gives)."""
    check_options(o, design)
    sf = standard_form(plant, o)
    F, L = nominal_gains(sf, o)
    T1, T2, T3 = factorization(sf, F, L)
    w, t = _grids(o)
    basis = ritz_basis(o.a, o.N)
    refine = 10
    wf = np.logspace(np.log10(o.freq_range[0]), np.log10(o.freq_range[1]), refine * (o.freq_points - 1) + 1)
    tf = np.linspace(0.0, o.horizon, refine * (o.time_points - 1) + 1)

    # Affine maps theta -> z(j w) and step responses (y_c, u), theta = X[:, chans] flattened.
    T3w = T3.freq(wf)[:, :, 0]
    chans = [j for j in range(3) if np.abs(T3w[:, j]).max() > 1e-12 * np.abs(T3w).max()]
    keys = [(i, j) for i in range(o.N) for j in chans]
    G, g = _frequency_map(sf, T1, T2, T3, basis, chans, wf)     # (Lf, 6, p), (Lf, 6)
    T1t, At = _time_map(T1, T2, T3, basis, chans, tf)          # (Tf, 3), (Tf, 3, p)
    p = G.shape[2]
    # Well-posed variables: theta = Rinv phi with G = Qr R (QR of the stacked frequency map), so the
    # collinear basis columns (a/(s+a))^i become orthonormal; constraints are divided by their limits.
    _, R = np.linalg.qr(G[::refine].reshape(-1, p))
    Rinv = np.linalg.inv(R)
    Gs = np.einsum("lkp,pq->lkq", G, Rinv)
    Ats = np.einsum("tkp,pq->tkq", At, Rinv)
    dc_row = None
    if o.dc_tracking:
        dc = [T2.freq([0.0])[0, 1, 0] * T3.freq([0.0])[0, j, 0] for j in chans]    # q_i(0) = 1
        dc_row = (np.array([dc[c] for _ in range(o.N) for c in range(len(chans))]).real @ Rinv,
                  1 - T1.freq([0.0])[0, 1, 0].real)

    # Exchange method for the semi-infinite constraints (frequency and time): solve on the design
    # grids, then add the points of the 10x finer grids where the solution exceeds, and re-solve.
    fsel, tsel = set(range(0, len(wf), refine)), set(range(0, len(tf), refine))
    seconds, iters = 0.0, 0
    for _round in range(6):
        fi, ti = np.array(sorted(fsel)), np.array(sorted(tsel))
        phi, tau = cp.Variable(p), cp.Variable()
        resp = cp.reshape(Gs[fi].reshape(-1, p) @ phi + g[fi].reshape(-1), (len(fi), 6), order="C")
        cons = [cp.norm(resp, 2, axis=1) <= tau]
        if dc_row is not None:
            cons += [dc_row[0] @ phi == dc_row[1]]
        if o.tracking_limit is not None:
            e = (T1t[ti, 1] + Ats[ti, 1, :] @ phi - 1) / o.tracking_limit
            late = tf[ti] >= o.settle_time
            cons += [e <= 1, cp.abs(e[late]) <= 1]
        if o.force_limit is not None:
            cons += [cp.abs((T1t[ti, 2] + Ats[ti, 2, :] @ phi) / o.force_limit) <= 1]
        info = solve(cp.Problem(cp.Minimize(tau), cons), design)
        seconds += info.seconds
        iters += info.iterations or 0
        ph, ta = np.asarray(phi.value), float(tau.value)
        hz = np.linalg.norm(Gs @ ph + g, axis=1)
        new = set(np.flatnonzero(hz > ta * (1 + 1e-7)).tolist()) - fsel
        yc = T1t[:, 1] + Ats[:, 1, :] @ ph
        u = T1t[:, 2] + Ats[:, 2, :] @ ph
        viol = np.zeros(len(tf), bool)
        if o.tracking_limit is not None:
            viol |= (yc - 1 > o.tracking_limit * (1 + 1e-7))
            viol |= (tf >= o.settle_time) & (np.abs(yc - 1) > o.tracking_limit * (1 + 1e-7))
        if o.force_limit is not None:
            viol |= np.abs(u) > o.force_limit * (1 + 1e-7)
        tnew = set(np.flatnonzero(viol).tolist()) - tsel
        if not new and not tnew:
            break
        fsel |= new
        tsel |= tnew
    info = SolveInfo(info.name, info.status, seconds, iters)
    th = Rinv @ ph
    X = np.zeros((o.N, 3))
    for (i, j), v in zip(keys, th):
        X[i, j] = v
    Ac, Bc, Cc, Dc = realization(sf, F, L, o.a, X)
    wfinal = wf[np.array(sorted(fsel))]
    exchange = {"rounds": _round + 1, "frequencies": len(fsel), "times": len(tsel)}
    return YoulaResult(X, F, L, Ac, Bc, Cc, Dc, ta, info, sf, o, wfinal, exchange)


def _frequency_map(sf, T1, T2, T3, basis, chans, w):
    """``z(j w) = g + G theta`` stacked as real and imaginary parts: ``(L, 6, p)``, ``(L, 6)``."""
    T1w, T2w, T3w = T1.freq(w)[:, :, 0], T2.freq(w)[:, :, 0], T3.freq(w)[:, :, 0]
    cols = [T2w * (Qi.freq(w)[:, 0, 0] * T3w[:, j])[:, None] for Qi in basis for j in chans]
    Zw = np.einsum("ab,lbp->lap", sf.Zo, np.stack(cols, axis=2))
    bw = T1w @ sf.Zo.T + sf.Zr[:, 0]
    return np.concatenate([Zw.real, Zw.imag], axis=1), np.concatenate([bw.real, bw.imag], axis=1)


def _time_map(T1, T2, T3, basis, chans, t):
    """Unit road-step responses of ``o = (y_s, y_c, u)``: ``T1`` part and one column per ``(i, j)``."""
    cols = []
    for Qi in basis:
        for j in chans:
            T3j = StateSpace(T3.A, T3.B, T3.C[j:j + 1], T3.D[j:j + 1])
            cols.append(series(series(T3j, Qi), T2).step(t)[:, :, 0])
    return T1.step(t)[:, :, 0], np.stack(cols, axis=2)


def verify(res: YoulaResult, refine: int = 20) -> Verification:
    """Closed-loop eigenvalues, true vs gridded H-infinity norm, constraints on a finer grid."""
    sf, o, tau, w = res.standard, res.options, res.gridded_bound, res.frequencies
    z, out = closed_loop(sf, res.Ac, res.Bc, res.Cc, res.Dc)
    abscissa = analysis.spectral_abscissa(z.A)
    stable = abscissa < 0
    gridded = float(np.linalg.norm(z.freq(w), ord=2, axis=(1, 2)).max())
    bisect = analysis.hinf_norm(z, rtol=1e-8) if stable else float("inf")
    sweep = analysis.hinf_norm_sweep(z, points=20000) if stable else float("inf")
    true = max(bisect, sweep)
    tf = np.linspace(0.0, o.horizon, refine * (o.time_points - 1) + 1)
    s = out.step(tf)[:, :, 0]
    yc, u = s[:, 1], s[:, 2]
    late = tf >= o.settle_time
    failures = []
    margins = {}
    if o.tracking_limit is not None:
        margins["overshoot"] = float(o.tracking_limit - (yc - 1).max())
        margins["tracking_after_settle"] = float(o.tracking_limit - np.abs(yc[late] - 1).max())
    if o.force_limit is not None:
        margins["force"] = float(o.force_limit - np.abs(u).max())
    rel_tol = 1e-3       # the 20x grid may see peaks between the exchange's 10x samples
    for k, m in margins.items():
        lim = o.force_limit if k == "force" else o.tracking_limit
        if m < -rel_tol * lim:
            failures.append(f"{k} constraint violated by {-m:.4g} on the fine grid")
    dc_yc = float(out.freq([0.0])[0, 1, 0].real) if stable else float("nan")
    if o.dc_tracking and not abs(dc_yc - 1) <= 1e-6:
        failures.append(f"static gain y_c/r = {dc_yc:.8g}, required 1")
    if not stable:
        failures.append(f"closed loop unstable (max Re eig {abscissa:.4g})")
    if abs(gridded - tau) > 1e-5 * max(1.0, tau):
        failures.append(f"gridded norm of the realization {gridded:.6g} differs from the solver's bound {tau:.6g}")
    if stable and abs(bisect - sweep) > 1e-4 * true:
        failures.append(f"H-infinity bisection {bisect:.6g} and sweep {sweep:.6g} disagree")
    return Verification(
        passed=not failures, failures=tuple(failures),
        checked=("closed-loop eigenvalues of the LFT of plant and controller realization",
                 "gridded H-infinity norm of the realization against the solver's bound",
                 "true H-infinity norm by Hamiltonian bisection, cross-checked by a refined 20,000-point sweep",
                 f"step constraints and static tracking on a time grid {refine}x finer than the design's"),
        stable_everywhere=bool(stable), worst_spectral_abscissa=abscissa,
        worst_true_norm=true, bound_margin=None, min_lmi_residual=float("nan"),
        vertex=({"hinf": true},), nominal={"hinf": true},
        evidence={
            "closed_loop_order": int(z.A.shape[0]),
            "hinf_gridded": gridded, "hinf_true": true, "hinf_bisection": bisect, "hinf_sweep": sweep,
            "hinf_true_over_gridded": true / gridded if stable else float("inf"),
            "constraint_margins": margins, "dc_gain_y_c": dc_yc,
            "step_peaks": {"y_c_max": float(yc.max()), "u_abs_max": float(np.abs(u).max()),
                           "workspace_abs_max": float(np.abs(s[:, 1] - s[:, 0]).max())},
            "fine_time_points": int(len(tf)),
            "exchange": dict(res.exchange),
        })


# ---------------------------------------------------------------- spec -> synthesis result

def options_from_spec(spec) -> YoulaOptions:
    o = spec.youla if spec.youla is not None else YoulaOptions()
    return YoulaOptions(**{**o.__dict__, "lqr_weights": dict(spec.weights)})


def synthesize_spec(spec) -> SynthesisResult:
    """``method = "youla"``: the Ritz design of ``spec`` as a :class:`SynthesisResult`
    (``K`` is the controller's feedthrough; its realization is in ``details``)."""
    if spec.model != "thesis-quarter" or spec.passive:
        raise SuspensionSimError("youla designs are for the active thesis quarter car (thesis §5.5)",
                                 file=spec.file, key="plant.model")
    if spec.uncertainty:
        raise SuspensionSimError("youla designs are nominal (thesis §5.5); remove [plant.uncertainty]",
                                 file=spec.file, key="plant.uncertainty")
    o = options_from_spec(spec)
    plant = get_model(spec.model).build(nominal_values(spec.model, spec.parameters), False)
    try:
        res = synthesize(plant, o, spec.name)
    except SuspensionSimError as exc:
        raise type(exc)(exc.message, file=spec.file, key=exc.key) from None
    details = {"realization": {"A": res.Ac.tolist(), "B": res.Bc.tolist(), "C": res.Cc.tolist(),
                               "D": res.Dc.tolist(), "inputs": list(INPUTS), "outputs": list(OUTPUTS)},
               "ritz": {"a": o.a, "N": o.N, "X": res.X.tolist()},
               "nominal": {"F": res.F.tolist(), "L": res.L.tolist(), "kind": o.nominal, "observer": o.observer},
               "bound_is": "max over the frequency grid of sigma_max(H(jw)); verification.hinf_true is the true norm"}
    return SynthesisResult(res.Dc, res.gridded_bound, "hinf", False, res.solver, details=details,
                           weights={"W1": o.W1, "W2": o.W2, "W3": o.W3}, certificate=res)


__all__ = ["YoulaOptions", "YoulaResult", "ritz_basis", "synthesize", "verify", "synthesize_spec", "INPUTS"]
