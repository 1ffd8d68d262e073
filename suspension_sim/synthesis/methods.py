"""The registry of synthesis methods: each one a ``synthesize`` and a ``verify`` behind one name.

A method takes the design problem (vertices, nominal point, samples) and the
spec it came from, and returns a :class:`SynthesisResult`; its verification
takes the same and the result and returns a :class:`Verification`.
``design.run_design`` calls only ``synthesize`` and ``verify`` here.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

from ..errors import SuspensionSimError
from ..spec import DesignSpec
from ..verification import Verification, verify_output_energy, verify_state_feedback
from . import h2, hinf, lqr, sof, youla
from .problem import DesignProblem
from .result import SynthesisResult


@dataclass(frozen=True)
class Method:
    """One synthesis method.

    Attributes
    ----------
    name : str
        The spec's ``design.method``.
    source : str
        Where the method is stated.
    synthesize : callable
        ``synthesize(problem, spec) -> SynthesisResult``.
    verify : callable
        ``verify(problem, spec, result) -> Verification``, independent of the solver.
    """

    name: str
    source: str
    synthesize: Callable[[DesignProblem, DesignSpec], SynthesisResult]
    verify: Callable[[DesignProblem, DesignSpec, SynthesisResult], Verification]


def _state_feedback(problem: DesignProblem, spec: DesignSpec, result: SynthesisResult) -> Verification:
    return verify_state_feedback(problem, result)


def _output_energy(problem: DesignProblem, spec: DesignSpec, result: SynthesisResult) -> Verification:
    return verify_output_energy(problem, result, spec.sof)


def _youla(problem: DesignProblem, spec: DesignSpec, result: SynthesisResult) -> Verification:
    return youla.verify(result.certificate)


METHODS: dict[str, Method] = {m.name: m for m in (
    Method("lqr", "thesis §3.3, (3.13)", lambda p, s: lqr.synthesize(p), _state_feedback),
    Method("h2", "thesis Thm 3.5.1", lambda p, s: h2.optimal(p), _state_feedback),
    Method("h2-guaranteed-cost", "thesis Thm 3.5.2", lambda p, s: h2.guaranteed_cost(p), _state_feedback),
    Method("hinf", "thesis Thm 3.6.2", lambda p, s: hinf.optimal(p), _state_feedback),
    Method("hinf-guaranteed-cost", "thesis Thm 3.6.3", lambda p, s: hinf.guaranteed_cost(p), _state_feedback),
    Method("mixed-h2-hinf", "thesis Thm 3.6.1 at every vertex", lambda p, s: hinf.mixed(p, s.gamma), _state_feedback),
    Method("sof-guaranteed-cost", "paper Theorem 1", lambda p, s: sof.synthesize(p, s.sof), _output_energy),
    Method("youla", "thesis §3.7, §5.5", lambda p, s: youla.synthesize_spec(s), _youla),
)}


def method(name: str) -> Method:
    try:
        return METHODS[name]
    except KeyError:
        raise SuspensionSimError(f"unknown method {name!r}; known: {', '.join(METHODS)}", key="design.method") from None


def synthesize(problem: DesignProblem, spec: DesignSpec) -> SynthesisResult:
    """Run ``spec.method`` on ``problem``."""
    return method(spec.method).synthesize(problem, spec)


def verify(problem: DesignProblem, spec: DesignSpec, result: SynthesisResult) -> Verification:
    """Check ``result`` independently of the solver that produced it."""
    return method(spec.method).verify(problem, spec, result)
