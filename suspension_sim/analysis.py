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

from .lti import StateSpace


def spectral_abscissa(A: np.ndarray) -> float:
    """Largest real part of the eigenvalues of ``A``."""
    return float(np.linalg.eigvals(A).real.max())


def is_hurwitz(A: np.ndarray) -> bool:
    return spectral_abscissa(A) < 0


def h2_norm(G: StateSpace) -> float:
    """``sqrt(Tr B' W B)`` with ``A'W + WA + C'C = 0``; inf if ``A`` is not Hurwitz or ``D != 0``."""
    if not is_hurwitz(G.A) or np.any(G.D != 0):
        return float("inf")
    W = sla.solve_continuous_lyapunov(G.A.T, -G.C.T @ G.C)
    return float(np.sqrt(max(np.trace(G.B.T @ W @ G.B), 0.0)))


def _control(G: StateSpace):
    import control

    return control.ss(G.A, G.B, G.C, G.D)


def h2_norm_control(G: StateSpace) -> float:
    """The same norm by python-control (controllability-gramian route)."""
    import control

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return float(control.system_norm(_control(G), p=2, method="scipy"))


def hinf_norm_control(G: StateSpace, tol: float = 1e-8) -> float:
    import control

    if not is_hurwitz(G.A):
        return float("inf")
    # python-control 0.10.2's scipy H-infinity path mis-shapes non-square
    # systems; zero-padding to square leaves the norm unchanged.
    size = max(G.B.shape[1], G.C.shape[0])
    B = np.hstack([G.B, np.zeros((G.B.shape[0], size - G.B.shape[1]))])
    C = np.vstack([G.C, np.zeros((size - G.C.shape[0], G.C.shape[1]))])
    D = np.zeros((size, size))
    D[:G.D.shape[0], :G.D.shape[1]] = G.D
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return float(control.system_norm(_control(StateSpace(G.A, B, C, D)), p="inf", tol=tol, method="scipy"))


def _sigma_max(G: StateSpace, w: float, feedthrough: bool) -> float:
    n = G.A.shape[0]
    H = G.C @ np.linalg.solve(1j * w * np.eye(n) - G.A, G.B)
    if feedthrough:
        H = G.D + H
    return float(np.linalg.svd(H, compute_uv=False)[0])


def _crosses(G: StateSpace, gamma: float, feedthrough: bool) -> bool:
    """Hamiltonian test: for ``gamma > sigma_max(D)``, ``||G||_inf >= gamma`` iff
    ``[[A + B R^-1 D'C, B R^-1 B'], [-C'(I + D R^-1 D')C, -(A + B R^-1 D'C)']]``
    (``R = gamma^2 I - D'D``) has an eigenvalue on the imaginary axis; with
    ``D = 0`` it is ``[[A, B B'/gamma^2], [-C'C, -A']]``."""
    A, B, C, D = G.A, G.B, G.C, G.D
    if feedthrough:
        Ri = np.linalg.inv(gamma ** 2 * np.eye(D.shape[1]) - D.T @ D)
        Ah = A + B @ Ri @ D.T @ C
        H = np.block([[Ah, B @ Ri @ B.T], [-C.T @ (np.eye(D.shape[0]) + D @ Ri @ D.T) @ C, -Ah.T]])
    else:
        H = np.block([[A, B @ B.T / gamma ** 2], [-C.T @ C, -A.T]])
    eig = np.linalg.eigvals(H)
    scale = max(1.0, np.abs(eig).max())
    return bool(np.any(np.abs(eig.real) < 1e-9 * scale))


def hinf_norm(G: StateSpace, rtol: float = 1e-7) -> float:
    """H-infinity norm by bisection on the Hamiltonian test (an upper bound to ``rtol``); inf if unstable.

    The bracket starts from the largest singular value on a log grid around
    the poles (and at 0 and infinity), a lower bound.
    """
    if not is_hurwitz(G.A):
        return float("inf")
    feedthrough = bool(np.any(G.D != 0))
    poles = np.abs(np.linalg.eigvals(G.A))
    grid = np.concatenate([[0.0], np.logspace(np.log10(poles.min() / 100 + 1e-12), np.log10(poles.max() * 100), 400),
                           poles])
    low = max(_sigma_max(G, w, feedthrough) for w in grid)
    if feedthrough:
        low = max(low, float(np.linalg.svd(G.D, compute_uv=False)[0]))
    high = 2 * low + 1e-300
    while _crosses(G, high, feedthrough):
        high *= 2
    while high - low > rtol * high:
        mid = 0.5 * (low + high)
        if _crosses(G, mid, feedthrough):
            low = mid
        else:
            high = mid
    return high


def hinf_norm_sweep(G: StateSpace, points: int = 2000) -> float:
    """H-infinity norm by a log-frequency sweep refined around its peak (a lower bound)."""
    from scipy.optimize import minimize_scalar

    if not is_hurwitz(G.A):
        return float("inf")
    feedthrough = bool(np.any(G.D != 0))
    poles = np.abs(np.linalg.eigvals(G.A))
    lo, hi = np.log10(max(poles.min(), 1e-9) / 100), np.log10(poles.max() * 100)
    logw = np.linspace(lo, hi, points)
    vals = [_sigma_max(G, 10 ** x, feedthrough) for x in logw]
    best = max(_sigma_max(G, 0.0, feedthrough), max(vals))
    if feedthrough:
        best = max(best, float(np.linalg.svd(G.D, compute_uv=False)[0]))
    i = int(np.argmax(vals))
    step = logw[1] - logw[0]
    res = minimize_scalar(lambda x: -_sigma_max(G, 10 ** x, feedthrough), bounds=(logw[i] - step, logw[i] + step),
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
