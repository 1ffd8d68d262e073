"""Closed-loop analysis independent of any LMI solver.

H2 norms from the observability gramian (Lyapunov equation), cross-checked
with python-control.  H-infinity norms two ways: bisection on the
Hamiltonian's imaginary-axis eigenvalues (an upper bound to ``rtol``), and a
frequency sweep refined by local maximization (a lower bound); they must
agree.  python-control's own scipy H-infinity path is not used for
verification: on the stiff high-gain loops the thesis's H-infinity designs
produce (closed-loop poles near -1e6) it returned 1.78 where both methods
here, and a 20,000-point grid, give 4.63.

``hinf_state_feedback_infimum`` gives the best H-infinity norm any static
state feedback can reach, from the H-infinity Riccati equation alone, so a
published closed-loop norm below it is impossible.
"""
from __future__ import annotations

import warnings

import numpy as np
import scipy.linalg as sla


def spectral_abscissa(A: np.ndarray) -> float:
    """Largest real part of the eigenvalues of ``A``."""
    return float(np.linalg.eigvals(A).real.max())


def is_hurwitz(A: np.ndarray) -> bool:
    return spectral_abscissa(A) < 0


def h2_norm(A: np.ndarray, B: np.ndarray, C: np.ndarray) -> float:
    """``sqrt(Tr B' W B)`` with ``A'W + WA + C'C = 0``; inf if ``A`` is not Hurwitz."""
    if not is_hurwitz(A):
        return float("inf")
    W = sla.solve_continuous_lyapunov(A.T, -C.T @ C)
    return float(np.sqrt(max(np.trace(B.T @ W @ B), 0.0)))


def h2_norm_control(A, B, C) -> float:
    """The same norm by python-control (controllability-gramian route)."""
    import control

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return float(control.system_norm(control.ss(A, B, C, 0), p=2, method="scipy"))


def hinf_norm_control(A, B, C, tol: float = 1e-8) -> float:
    import control

    if not is_hurwitz(A):
        return float("inf")
    # python-control 0.10.2's scipy H-infinity path mis-shapes non-square
    # systems; zero-padding to square leaves the norm unchanged.
    size = max(B.shape[1], C.shape[0])
    B = np.hstack([B, np.zeros((B.shape[0], size - B.shape[1]))])
    C = np.vstack([C, np.zeros((size - C.shape[0], C.shape[1]))])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return float(control.system_norm(control.ss(A, B, C, 0), p="inf", tol=tol, method="scipy"))


def _sigma_max(A, B, C, w: float) -> float:
    n = A.shape[0]
    G = C @ np.linalg.solve(1j * w * np.eye(n) - A, B)
    return float(np.linalg.svd(G, compute_uv=False)[0])


def _has_axis_eigs(A, B, C, gamma: float) -> bool:
    """Hamiltonian test: ``||G||_inf >= gamma`` iff H has imaginary-axis eigenvalues (D = 0)."""
    H = np.block([[A, B @ B.T / gamma ** 2], [-C.T @ C, -A.T]])
    eig = np.linalg.eigvals(H)
    scale = max(1.0, np.abs(eig).max())
    return bool(np.any(np.abs(eig.real) < 1e-9 * scale))


def hinf_norm_bisection(A, B, C, rtol: float = 1e-7) -> float:
    """H-infinity norm by bisection on the Hamiltonian test."""
    if not is_hurwitz(A):
        return float("inf")
    poles = np.abs(np.linalg.eigvals(A))
    grid = np.concatenate([[0.0], np.logspace(np.log10(poles.min() / 100 + 1e-12), np.log10(poles.max() * 100), 400), poles])
    low = max(_sigma_max(A, B, C, w) for w in grid)
    high = 2 * low + 1e-300
    while _has_axis_eigs(A, B, C, high):
        high *= 2
    while high - low > rtol * high:
        mid = 0.5 * (low + high)
        if _has_axis_eigs(A, B, C, mid):
            low = mid
        else:
            high = mid
    return high


def hinf_norm_sweep(A, B, C, points: int = 2000) -> float:
    """H-infinity norm by a log-frequency sweep refined around its peak (a lower bound)."""
    from scipy.optimize import minimize_scalar

    if not is_hurwitz(A):
        return float("inf")
    poles = np.abs(np.linalg.eigvals(A))
    lo, hi = np.log10(max(poles.min(), 1e-9) / 100), np.log10(poles.max() * 100)
    logw = np.linspace(lo, hi, points)
    vals = [_sigma_max(A, B, C, 10 ** x) for x in logw]
    best = max(_sigma_max(A, B, C, 0.0), max(vals))
    i = int(np.argmax(vals))
    step = logw[1] - logw[0]
    res = minimize_scalar(lambda x: -_sigma_max(A, B, C, 10 ** x), bounds=(logw[i] - step, logw[i] + step),
                          method="bounded", options={"xatol": 1e-10})
    return max(best, -res.fun)


def _hinf_riccati_ok(A, B1, B2, C, D, gamma: float) -> bool:
    """True if the state-feedback H-infinity Riccati equation at ``gamma`` has a
    stabilizing solution ``P >= 0`` (Doyle, Glover, Khargonekar & Francis 1989)."""
    R = D.T @ D
    Rinv = np.linalg.inv(R)
    Ct = C - D @ Rinv @ D.T @ C          # remove the cross term C'D
    At = A - B2 @ Rinv @ D.T @ C
    Q = Ct.T @ Ct
    H = np.block([[At, B1 @ B1.T / gamma ** 2 - B2 @ Rinv @ B2.T], [-Q, -At.T]])
    eig, vec = sla.eig(H)
    scale = max(1.0, np.abs(eig).max())
    if np.any(np.abs(eig.real) < 1e-10 * scale):
        return False
    n = A.shape[0]
    stable = vec[:, eig.real < 0]
    if stable.shape[1] != n:
        return False
    X1, X2 = stable[:n], stable[n:]
    if np.linalg.cond(X1) > 1e12:
        return False
    P = np.real(X2 @ np.linalg.inv(X1))
    P = (P + P.T) / 2
    return bool(np.linalg.eigvalsh(P).min() >= -1e-9 * max(1.0, np.abs(P).max()))


def hinf_state_feedback_infimum(A, B1, B2, C, D, rtol: float = 1e-6) -> float:
    """The infimum over static state feedback ``u = K x`` of ``||(C + DK)(sI - A - B2K)^-1 B1||_inf``.

    Bisection on ``gamma`` with the Riccati test above; independent of any LMI.
    """
    high = 1.0
    while not _hinf_riccati_ok(A, B1, B2, C, D, high):
        high *= 2
        if high > 1e12:
            return float("inf")
    low = high / 2
    while low > 1e-12 and _hinf_riccati_ok(A, B1, B2, C, D, low):
        low /= 2
    while high - low > rtol * high:
        mid = 0.5 * (low + high)
        if _hinf_riccati_ok(A, B1, B2, C, D, mid):
            high = mid
        else:
            low = mid
    return high
