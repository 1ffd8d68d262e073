"""One ``synthesize(problem, method)`` over interchangeable LMI/Riccati methods.

=======================  ==================================  ===========
method                   source                              bound
=======================  ==================================  ===========
``lqr``                  thesis §3.3, (3.13)                 H2, nominal
``h2``                   thesis Thm 3.5.1                    H2, nominal
``h2-guaranteed-cost``   thesis Thm 3.5.2                    H2, polytope
``hinf``                 thesis Thm 3.6.2                    Hinf, nominal
``hinf-guaranteed-cost`` thesis Thm 3.6.3                    Hinf, polytope
``mixed-h2-hinf``        thesis Thm 3.6.1 at every vertex    H2 with Hinf <= gamma
``sof-guaranteed-cost``  paper Theorem 1                     output energy, polytope
=======================  ==================================  ===========
"""
from __future__ import annotations

from . import h2, hinf, lqr, sof
from .problem import DesignProblem, LinearSystem
from .result import SynthesisResult


def synthesize(problem: DesignProblem, method: str, gamma: float | None = None,
               sof_spec=None) -> SynthesisResult:
    """Run ``method`` on ``problem``; see the module table."""
    if method == "lqr":
        return lqr.synthesize(problem)
    if method == "h2":
        return h2.optimal(problem)
    if method == "h2-guaranteed-cost":
        return h2.guaranteed_cost(problem)
    if method == "hinf":
        return hinf.optimal(problem)
    if method == "hinf-guaranteed-cost":
        return hinf.guaranteed_cost(problem)
    if method == "mixed-h2-hinf":
        return hinf.mixed(problem, gamma)
    if method == "sof-guaranteed-cost":
        return sof.synthesize(problem, sof_spec)
    raise ValueError(f"unknown method {method!r}")


__all__ = ["synthesize", "DesignProblem", "LinearSystem", "SynthesisResult"]
