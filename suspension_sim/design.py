"""From a design spec to a verified controller artifact.

``spec -> DesignProblem (vertices, nominal, samples) -> synthesize -> verify -> Artifact``
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping

import numpy as np

from . import __version__
from .artifact import Artifact
from .errors import InfeasibleDesign, SuspensionSimError
from .plants import get_model, nominal_values
from .spec import DesignSpec
from .synthesis import DesignProblem, GeneralizedPlant, SynthesisResult, synthesize, verify
from .uncertainty import Polytope, polytope
from .verification import Verification


@dataclass(frozen=True)
class Design:
    """Everything a spec determines before solving."""

    spec: DesignSpec
    polytope: Polytope
    problem: DesignProblem
    road_offset: np.ndarray | None


def build_design(spec: DesignSpec) -> Design:
    model = get_model(spec.model)
    values = nominal_values(spec.model, spec.parameters)
    try:
        poly = polytope(spec.model, values, spec.uncertainty)
    except SuspensionSimError as exc:
        raise SuspensionSimError(exc.message, file=spec.file, key=exc.key) from None
    nominal_plant = model.build(values, spec.passive)
    B1_fixed, E = _disturbance(spec, nominal_plant, model)
    C1 = _measured(spec, model)

    def system(point: Mapping[str, float]) -> GeneralizedPlant:
        plant = model.build(point, spec.passive)
        C, D, _ = _performance(spec, model, point)
        B1 = _disturbance(spec, plant, model)[0] if spec.uncertain_disturbance else B1_fixed
        return GeneralizedPlant(plant.A, B1, plant.B2, C, D, C1)

    problem = DesignProblem(
        name=spec.name,
        vertices=tuple(system(p) for p in poly.vertices()) if poly.bounds else (system(values),),
        nominal=system(values),
        samples=tuple(system(p) for p in poly.samples(spec.samples, spec.seed)) if poly.bounds else (),
    )
    return Design(spec, poly, problem, E)


def _disturbance(spec: DesignSpec, plant, model):
    if spec.disturbance == "road":
        return plant.B1, None
    if plant.road_offset is None:
        raise SuspensionSimError(f"model {spec.model} has no step change of variables; use disturbance = \"road\"",
                                 file=spec.file, key="design.disturbance")
    step = np.asarray(spec.step if spec.step is not None else model.step)
    E = plant.road_offset
    # x_hat = x - E w: just after the step, x = 0, so x_hat(0) = -E w (thesis (5.4), (5.15)).
    return (-E @ step).reshape(-1, 1), E


def _performance(spec: DesignSpec, model, point):
    if spec.sof is None:
        return model.performance(point, spec.weights)
    sel = np.array([[1.0 if s == c else 0.0 for s in model.states] for c in spec.sof.controlled])
    R = np.eye(len(sel)) if spec.sof.R is None else np.array(spec.sof.R)
    # z'Rz = (R^{1/2} C2 x)'(R^{1/2} C2 x); no control weight in (5).
    Rh = np.linalg.cholesky(R).T
    return Rh @ sel, np.zeros((len(sel), len(model.actuators))), tuple(spec.sof.controlled)


def _measured(spec: DesignSpec, model):
    if spec.sof is None:
        return None
    return np.array([[1.0 if s == m else 0.0 for s in model.states] for m in spec.sof.measured])


def run_design(spec: DesignSpec) -> Artifact:
    """Synthesize and verify ``spec``; an infeasible or unverified design raises."""
    design = build_design(spec)
    result = synthesize(design.problem, spec)
    verification = verify(design.problem, spec, result)
    artifact = make_artifact(design, result, verification)
    if not verification.passed:
        raise InfeasibleDesign(f"design {spec.name!r} failed verification: {verification.failures[0]}",
                               file=spec.file)
    return artifact


def make_artifact(design: Design, result: SynthesisResult, verification: Verification) -> Artifact:
    spec = design.spec
    model = get_model(spec.model)
    kind = result.norm if result.norm in ("h2", "hinf") else "cost"
    vertex_norms, nominal_norm = verification.norms(kind)
    poly = design.polytope
    return Artifact(
        name=spec.name, method=spec.method, plant=spec.model, passive=spec.passive,
        parameters=dict(poly.nominal), uncertainty=poly.to_json(),
        disturbance=spec.disturbance, weights=dict(spec.weights if result.weights is None else result.weights),
        states=model.states, actuators=model.actuators,
        measured=spec.sof.measured if spec.sof else None,
        change_of_variables=None if design.road_offset is None else design.road_offset.tolist(),
        K=np.asarray(result.K).tolist(), bound=float(result.bound), norm=result.norm,
        guaranteed_over_polytope=result.over_polytope, extra_bounds=dict(result.extra_bounds),
        vertices=[{k: p[k] for k in poly.names} for p in poly.vertices()] if poly.bounds else [{}],
        vertex_norms=vertex_norms, nominal_norm=nominal_norm,
        stable=bool(verification.stable_everywhere),
        solver=result.solver.to_json(),
        verification=verification, details=dict(result.details), spec=dict(spec.source), version=__version__,
    )
