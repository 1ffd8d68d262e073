"""The physics step of a batch, chosen by accuracy and stability (issue #16).

A scenario that sets ``[physics] timestep`` runs at that step.  One that
does not gets it here, per batch:

* the **default** is the model's largest step that keeps every metric of
  every shipped scenario within 1e-4 of a converged reference
  (:data:`DEFAULT_STEP`, measured by ``benchmarks/accuracy.py``: RK4 at
  1 ms for all four models, 5.6e-5 worst), measured with the point tyre.
  The other integrators meet 1e-4 at no step down to 0.1 ms, and the
  contact and ring tyre tiers were measured at 0.2 ms only (the ring's own
  mode needs <= 0.2 ms, ``model.RING_MAX_STEP``): they keep the step they
  had before, :data:`OTHER_STEP`;
* it is **reduced** to keep the batch's stiffest point stable with a
  margin.  Between control samples MuJoCo integrates the plant with the
  command held, so the mode that must stay stable is the fastest
  eigenvalue ``λ`` of each point's *open-loop* linear plant (the
  suspension and tyre, the passive elements where the model has them, and
  the actuator lag).  RK4 is stable where its amplification
  ``R(z) = 1 + z + z²/2 + z³/6 + z⁴/24`` has ``|R(z)| <= 1`` (``|z| <= 2.785``
  on the real axis, ``2.828`` on the imaginary one); the step must put
  ``MARGIN · λ h`` inside that region for every ``λ`` of every point
  (``|λ| h <= 0.35`` on the real axis), where RK4's local error on the
  fastest mode, ``|R(λh) - e^{λh}|``, is below 5e-5.  The other
  integrators use the disc ``|λ| h <= 2 / MARGIN`` (explicit Euler's
  real-axis limit is 2);
* the step is the largest of the **ladder** ``control_step / n``
  (``n = 1, 2, ...``, so the control step stays a whole multiple of it)
  that is at most the default and meets the margin.

The margin is measured (``benchmarks/accuracy.py``'s far points): the
passive quarter car at ``M_s x0.05`` (``λ = -1207 /s``) is 1.8e-2 off at
1 ms, 1.0e-3 at 0.5 ms, 8.6e-5 at 0.25 ms; at ``M_s x0.01`` (``λ = -6422 /s``)
it diverges at 1 and 0.5 ms and is 1.5e-4 off at 0.2 ms.  A margin of 2
(stability alone) would leave the first at 1 ms, 1.8% off; :data:`MARGIN`
= 8 gives 0.25 ms (8.6e-5) and 1/19 ms (2e-7).  Every shipped scenario's
fastest mode is at most 128 rad/s, ``|λ| h = 0.13`` at 1 ms, so the margin
leaves them at the default.

The **ring tyre's contact** is stiffer than the plant: ``n`` contacts at once
on a ring of mass ``m_t``, each of stiffness ``K_c`` and damping ``B_c``, are
the oscillator ``x'' + c x' + w2 x = 0`` with ``w2 = n K_c / m_t``,
``c = n B_c / m_t`` (:func:`suspension_sim.tyres.ring_mode`; ``n`` is the most
its road admits at once, :func:`suspension_sim.tyres.ring_contacts`).  Every
integrator takes MuJoCo's constraint forces explicitly (the implicit ones
differentiate only passive and actuator forces), so its step is chosen for
stability alone, without the margin (the contact's own motion is no
metric), by :func:`contact_step`: RK4, the edge of its region along each
root's ray; Euler, implicit and implicitfast, MuJoCo's semi-implicit Euler
(``v += h a``, then ``x += h v``), whose map on the oscillator has trace
``2 - c h - w2 h²`` and determinant ``1 - c h``, stable (Jury) iff
``w2 h² + 2 c h < 4``.  Measured (``tests/test_timestep.py``): on an ISO
class B road at 20 m/s (its start 6-7 mm high, where the rings start that
deep: 16 contacts admitted on the quarter car, 18 on the full car)
implicitfast at 0.2 ms diverges; the rule gives 1/9 and 1/10 ms on the
ladder, where both run (sufficient, not tight: the quarter car also ran at
1/8 and 1/6 ms); RK4's edge there is past 0.2 ms, which it keeps.  A ring
that starts 2 cm deep (a step under it at t = 0: 24 contacts) gets 1/6 ms
under RK4 too.

Bump stops (MuJoCo soft limits, ``solref`` 0.02 s: about 50 rad/s) and
tyre lift-off (no tyre force) are not stiffer than the plant.  A log
records the step and why (:meth:`StepChoice.to_json`); ``replay`` pins the
logged step instead of choosing again.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Mapping, Sequence

import numpy as np

#: model -> the largest RK4 step (s) keeping every metric of every shipped scenario within 1e-4
#: (``benchmarks/accuracy.py``: worst 3.8e-6 quarter h2gc_20 ... 5.6e-5 full_bump_50)
DEFAULT_STEP = {"thesis-quarter": 1e-3, "quanser-bench": 1e-3, "thesis-half": 1e-3, "thesis-full": 1e-3}
#: Euler, implicit, implicitfast (first order, 8e-4 to 5e-3 off at 0.1 ms) and the contact and ring tyres
#: (measured at 0.2 ms; the ring needs it): the step they ran at before #16
OTHER_STEP = 2e-4
#: ``MARGIN · λ h`` must lie in the integrator's stability region (see the module docstring)
MARGIN = 8.0
#: the finest step of the ladder: a point that needs more substeps is an error, not hours of MuJoCo
MAX_SUBSTEPS = 10_000

_RK4_GRID = np.linspace(0.0, 3.0, 30001)[1:]   # |z| along a ray, past RK4's region (|z| < 2.9)


@dataclass(frozen=True)
class StepChoice:
    """The physics step of a batch and why.

    Attributes
    ----------
    step : float
        Seconds.
    source : str
        ``"scenario"`` (``physics.timestep`` set), ``"automatic"`` (chosen here) or ``"log"``
        (pinned by ``replay`` to the logged step).
    default : float
        The model's default (the cap of an automatic choice).
    fastest : float
        ``|λ|`` (rad/s) of the batch's fastest open-loop mode (automatic only; else nan).
    point : str
        The simulation it belongs to.
    contact : float
        ``sqrt(w2)`` (rad/s) of the ring tyre's contact mode, where it bounds the step (else nan).
    """

    step: float
    source: str
    default: float = math.nan
    fastest: float = math.nan
    point: str = ""
    contact: float = math.nan

    @property
    def reduced(self) -> bool:
        return self.source == "automatic" and self.step < self.default * (1 - 1e-9)

    def describe(self) -> str:
        """One line for ``run``: the step and why."""
        ms = f"{self.step * 1e3:.4g} ms"
        if self.source == "scenario":
            return f"{ms} (physics.timestep, set by the scenario)"
        if self.source == "log":
            return f"{ms} (the logged step, pinned)"
        if self.reduced and not math.isnan(self.contact):
            return (f"{ms} (automatic: reduced from the default {self.default * 1e3:g} ms: the ring tyre's contact "
                    f"mode, {self.contact:.4g} rad/s with as many contacts as its road admits at once, must be "
                    f"stable under the integrator)")
        why = (f"reduced from the default {self.default * 1e3:g} ms: the fastest mode, {self.fastest:.4g} rad/s "
               f"at {self.point}, needs {MARGIN:g} x |lambda| h inside the integrator's stability region"
               if self.reduced else
               f"the model's default; fastest mode {self.fastest:.4g} rad/s at {self.point}, within the "
               f"stability margin {MARGIN:g}")
        return f"{ms} (automatic: {why})"

    def to_json(self) -> dict:
        out = {"step": self.step, "source": self.source, "default": self.default, "fastest": self.fastest,
               "point": self.point, "margin": MARGIN, "reason": self.describe()}
        if not math.isnan(self.contact):
            out["contact"] = self.contact
        return out


def default_step(model: str, integrator: str, tyre: str = "point") -> float:
    """The model's default physics step for ``integrator`` and ``tyre`` (s), before any reduction."""
    return DEFAULT_STEP.get(model, OTHER_STEP) if (integrator, tyre) == ("RK4", "point") else OTHER_STEP


def ladder_step(control_step: float, limit: float) -> float:
    """The largest ``control_step / n`` (``n >= 1`` whole) at most ``limit``."""
    n = max(1, math.ceil(control_step / limit * (1 - 1e-12)))
    return control_step / n


def open_loop_eigenvalues(model: str, values: Mapping[str, float], passive: bool,
                          lag: float | None) -> np.ndarray:
    """Eigenvalues of the linear plant MuJoCo integrates between control samples (command held):
    the plant at ``values`` (passive elements if ``passive``), with a first-order ``lag`` per actuator."""
    from .plants import build_plant

    p = build_plant(model, values, passive=passive)
    A = p.A
    if lag is not None:
        n, nu = A.shape[0], p.B2.shape[1]
        A = np.block([[A, p.B2], [np.zeros((nu, n)), -np.eye(nu) / lag]])
    return np.linalg.eigvals(A)


def rk4_amplification(z: np.ndarray) -> np.ndarray:
    """RK4's ``R(z)``: one step of ``x' = λ x`` multiplies ``x`` by ``R(λ h)``."""
    return 1 + z * (1 + z / 2 * (1 + z / 3 * (1 + z / 4)))


def stable_step(lam: complex, integrator: str) -> float:
    """The largest ``h`` with ``MARGIN · λ h'`` in the stability region for every ``h' <= h`` (inf for λ = 0).

    RK4: the first ``|z|`` along ``λ``'s ray where ``|R(z)|`` exceeds ``max(1, |e^z|)`` (a growing mode
    may grow, not faster than it does); the others: ``|z| <= 2``.
    """
    r = abs(lam)
    if r == 0:
        return math.inf
    if integrator != "RK4":
        return 2.0 / (MARGIN * r)
    return _rk4_edge(lam) / (MARGIN * r)


def _rk4_edge(lam: complex) -> float:
    """The first ``|z|`` along ``λ``'s ray where RK4's ``|R(z)|`` exceeds ``max(1, |e^z|)``."""
    z = _RK4_GRID * (lam / abs(lam))
    bad = np.abs(rk4_amplification(z)) > np.maximum(1.0, np.abs(np.exp(z))) * (1 + 1e-12)
    return float(_RK4_GRID[np.argmax(bad)] if bad.any() else _RK4_GRID[-1])


def contact_step(w2: float, c: float, integrator: str) -> float:
    """The largest step (s) at which MuJoCo keeps a contact mode ``x'' + c x' + w2 x = 0`` stable (its force
    explicit in every integrator): RK4, the edge of its region along each root's ray; the others, the
    semi-implicit Euler's ``w2 h² + 2 c h < 4`` (see the module docstring).  No accuracy margin."""
    if integrator == "RK4":
        roots = np.roots([1.0, c, w2]).astype(complex)
        return min(_rk4_edge(complex(lam)) / abs(lam) for lam in roots)
    return (math.sqrt(c * c + 4.0 * w2) - c) / w2


def choose(model: str, points: Sequence[tuple[str, Mapping[str, float]]], integrator: str, passive: bool,
           lag: float | None, control_step: float, tyre: str = "point",
           contact: tuple[float, float] | None = None) -> StepChoice:
    """The automatic step of a batch of ``points`` (``(label, values)``): see the module docstring.
    ``contact``: the ring tyre's contact mode ``(w2, c)``, the stiffest of the batch (:func:`contact_step`).

    Raises
    ------
    SuspensionSimError
        If a point needs more than :data:`MAX_SUBSTEPS` physics steps per control step.
    """
    from .errors import SuspensionSimError

    default = ladder_step(control_step, default_step(model, integrator, tyre))
    limit, fastest, where = math.inf, 0.0, points[0][0] if points else ""
    for label, values in points:   # the point and mode that bind (the fastest, on the shipped models)
        for lam in open_loop_eigenvalues(model, values, passive, lag):
            h = stable_step(complex(lam), integrator)
            if h < limit or (math.isinf(limit) and abs(lam) > fastest):
                limit, fastest, where = h, float(abs(lam)), label
    ring = contact_step(*contact, integrator) if contact is not None else math.inf
    step = ladder_step(control_step, min(default, limit, ring))
    if control_step / step > MAX_SUBSTEPS * (1 + 1e-9):
        raise SuspensionSimError(f"the point {where} has a mode at {fastest:.4g} rad/s: a stable step would "
                                 f"be {step:.3g} s, more than {MAX_SUBSTEPS} physics steps per control step; "
                                 f"set it explicitly if that is meant", key="physics.timestep")
    return StepChoice(step, "automatic", default, fastest, where,
                      math.sqrt(contact[0]) if ring < min(default, limit) else math.nan)
