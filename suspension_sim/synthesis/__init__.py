"""Every synthesis method behind one ``synthesize(problem, spec)`` and one ``verify``.

=======================  ==================================  ===========================
method                   source                              bound
=======================  ==================================  ===========================
``lqr``                  thesis §3.3, (3.13)                 H2, nominal
``h2``                   thesis Thm 3.5.1                    H2, nominal
``h2-guaranteed-cost``   thesis Thm 3.5.2                    H2, polytope
``hinf``                 thesis Thm 3.6.2                    Hinf, nominal
``hinf-guaranteed-cost`` thesis Thm 3.6.3                    Hinf, polytope
``mixed-h2-hinf``        thesis Thm 3.6.1 at every vertex    H2 with Hinf <= gamma
``sof-guaranteed-cost``  paper Theorem 1                     output energy, polytope
``youla``                thesis §3.7, §5.5                   Hinf on a frequency grid, nominal
=======================  ==================================  ===========================

The registry is ``methods.METHODS``.  Importing this package, its problem
and result types or ``solver`` loads no solver: ``synthesize``, ``verify``
and ``METHODS`` are loaded on first use, so verification and artifacts can
be read without cvxpy.
"""
from __future__ import annotations

from .problem import DesignProblem, GeneralizedPlant
from .result import SynthesisResult
from .solver import SolveInfo

_LAZY = ("synthesize", "verify", "METHODS", "Method")


def __getattr__(name: str):
    if name in _LAZY:
        from . import methods
        return getattr(methods, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = ["synthesize", "verify", "METHODS", "Method", "DesignProblem", "GeneralizedPlant", "SynthesisResult",
           "SolveInfo"]
