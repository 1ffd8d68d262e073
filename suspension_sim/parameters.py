"""Named physical parameter sets: the single source of truth.

Every linear plant (:mod:`suspension_sim.plants`) and every MuJoCo model
(:mod:`suspension_sim.model`) reads its physical values from here, under the
same keys.  Keys are the seeds' symbols.  Values are SI.

Sources
-------
thesis
    J. F. Camino dos Santos, *Análise de Suspensões Veiculares Utilizando
    Técnicas de Controle Robusto*, MSc thesis, UNICAMP, 1998.
paper
    L. F. Bocca et al., *Projeto de Controladores Ótimos Robustos com
    Realimentação Estática de Saída* (robust SOF with guaranteed cost).
"""
from __future__ import annotations

from dataclasses import dataclass
from types import MappingProxyType
from typing import Mapping

from .errors import SuspensionSimError


@dataclass(frozen=True)
class Parameter:
    """One physical parameter: nominal value, unit and where it comes from."""

    value: float
    unit: str
    source: str
    description: str
    positive: bool = True  # masses, stiffnesses: must stay > 0


def _p(value, unit, source, description, positive=True):
    return Parameter(float(value), unit, source, description, positive)


_EFFICIENCY = _p(1.0, "1", "this project", "actuator efficiency, all actuators (1 healthy, 0 failed)", False)

QUARTER = {
    "M_s": _p(28.58, "kg", "thesis §5.2 (from Thompson 1976)", "unsprung (axle + wheel) mass"),
    "M_c": _p(288.90, "kg", "thesis §5.2", "sprung (body) mass"),
    "K_p": _p(1.559e5, "N/m", "thesis §5.2", "tyre stiffness"),
    "K_s": _p(19960.0, "N/m", "thesis §5.5", "passive suspension stiffness"),
    "C_s": _p(1861.0, "N·s/m", "thesis §5.5", "passive suspension damping"),
    "actuator_efficiency": _EFFICIENCY,
}

HALF = {
    "M_sd": _p(28.58, "kg", "thesis §5.3", "front unsprung mass"),
    "M_st": _p(28.58, "kg", "thesis §5.3", "rear unsprung mass"),
    "M_c": _p(640.0, "kg", "thesis §5.3", "body mass"),
    "I_xx": _p(2300.0, "kg·m²", "thesis §5.3", "body pitch inertia"),
    "K_p": _p(1.559e5, "N/m", "thesis §5.3", "tyre stiffness"),
    "l_d": _p(1.1, "m", "thesis §5.3", "centre of mass to front axle"),
    "l_t": _p(1.6, "m", "thesis §5.3", "centre of mass to rear axle"),
    # Not given by the thesis (its passive half car is never simulated);
    # the quarter car's passive values, per corner, so a passive baseline exists.
    "K_sd": _p(19960.0, "N/m", "assumed: thesis §5.5 quarter-car value", "front passive stiffness"),
    "K_st": _p(19960.0, "N/m", "assumed: thesis §5.5 quarter-car value", "rear passive stiffness"),
    "C_sd": _p(1861.0, "N·s/m", "assumed: thesis §5.5 quarter-car value", "front passive damping"),
    "C_st": _p(1861.0, "N·s/m", "assumed: thesis §5.5 quarter-car value", "rear passive damping"),
    "actuator_efficiency": _EFFICIENCY,
}

FULL = {
    "M_de": _p(40.0, "kg", "thesis §5.4", "front-left unsprung mass"),
    "M_dd": _p(40.0, "kg", "thesis §5.4", "front-right unsprung mass"),
    "M_te": _p(35.5, "kg", "thesis §5.4", "rear-left unsprung mass"),
    "M_td": _p(35.5, "kg", "thesis §5.4", "rear-right unsprung mass"),
    "M_c": _p(1460.0, "kg", "thesis §5.4", "body mass"),
    "K_p": _p(175500.0, "N/m", "thesis §5.4", "tyre stiffness"),
    "l_d": _p(1.1, "m", "thesis §5.4", "centre of mass to front axle"),
    "l_t": _p(1.8, "m", "thesis §5.4", "centre of mass to rear axle"),
    "b_c": _p(0.75, "m", "thesis §5.4", "half track"),
    "I_xx": _p(2460.0, "kg·m²", "thesis §5.4", "body pitch inertia (thesis axis X is lateral)"),
    "I_zz": _p(460.0, "kg·m²", "thesis §5.4", "body roll inertia (thesis axis Z is longitudinal)"),
    "K_bd": _p(0.0, "N·m/rad", "thesis §4.5 (no value given; 0 reproduces ch. 5)", "front anti-roll bar stiffness", False),
    "K_bt": _p(0.0, "N·m/rad", "thesis §4.5 (no value given; 0 reproduces ch. 5)", "rear anti-roll bar stiffness", False),
    # The thesis gives no passive values for the full car; quarter-car values per corner.
    "K_sd": _p(19960.0, "N/m", "assumed: thesis §5.5 quarter-car value", "front passive stiffness"),
    "K_st": _p(19960.0, "N/m", "assumed: thesis §5.5 quarter-car value", "rear passive stiffness"),
    "C_sd": _p(1861.0, "N·s/m", "assumed: thesis §5.5 quarter-car value", "front passive damping"),
    "C_st": _p(1861.0, "N·s/m", "assumed: thesis §5.5 quarter-car value", "rear passive damping"),
    "actuator_efficiency": _EFFICIENCY,
}

QUANSER = {
    "M_s": _p(1.455, "kg", "paper Table 1 (1.455 to 2.45)", "sprung mass (1/4 body), without the two 0.4975 kg loads"),
    "M_us": _p(1.0, "kg", "paper Table 1", "unsprung mass (tyre assembly)"),
    "B_s": _p(7.5, "N·s/m", "paper Table 1", "suspension damping"),
    "B_us": _p(5.0, "N·s/m", "paper Table 1", "tyre damping"),
    "k_s": _p(900.0, "N/m", "paper Table 1", "suspension stiffness"),
    "k_us": _p(2500.0, "N/m", "paper Table 1", "tyre stiffness"),
    "actuator_efficiency": _p(1.0, "1", "paper eq. (40), k_falha", "actuator efficiency (0.5 = the paper's 50% loss)", False),
}

PARAMETER_SETS: Mapping[str, Mapping[str, Parameter]] = MappingProxyType({
    "thesis-quarter": MappingProxyType(QUARTER),
    "thesis-half": MappingProxyType(HALF),
    "thesis-full": MappingProxyType(FULL),
    "quanser-bench": MappingProxyType(QUANSER),
})


def model_names() -> list[str]:
    return sorted(PARAMETER_SETS)


def parameter_set(model: str) -> Mapping[str, Parameter]:
    """The parameter table of ``model``, or a one-line error naming it."""
    try:
        return PARAMETER_SETS[model]
    except KeyError:
        raise SuspensionSimError(
            f"unknown model {model!r}; known: {', '.join(model_names())}", key="plant.model") from None


def efficiency_key(actuator: str) -> str:
    """Parameter key scaling one actuator's B2 column (0 = failed)."""
    return f"efficiency_{actuator}"


def resolve(model: str, overrides: Mapping[str, float] | None = None,
            actuators: tuple[str, ...] = (), key_prefix: str = "plant.parameters") -> dict[str, float]:
    """Nominal values of ``model`` with ``overrides`` applied and checked.

    Per-actuator efficiencies ``efficiency_<actuator>`` default to 1.
    """
    table = parameter_set(model)
    values = {k: p.value for k, p in table.items()}
    values.update({efficiency_key(a): 1.0 for a in actuators})
    for key, value in (overrides or {}).items():
        if key not in values:
            raise SuspensionSimError(
                f"unknown parameter {key!r} for model {model!r}; known: {', '.join(values)}",
                key=f"{key_prefix}.{key}")
        values[key] = check_range(model, key, value, key_prefix)
    return values


#: A parameter more than this factor away from its nominal value (either way) is refused: a mass of
#: 1e300 kg or 1e-300 kg is a typo, and MuJoCo cannot build the model.
RANGE_FACTOR = 1e6


def is_efficiency(key: str) -> bool:
    return key == "actuator_efficiency" or key.startswith("efficiency_")


def check_range(model: str, key: str, value, key_prefix: str = "plant.parameters") -> float:
    """:func:`check_value`, and within the physical range: efficiencies in [0, 1], other values within
    :data:`RANGE_FACTOR` of their nominal value."""
    value = check_value(model, key, value, key_prefix)
    where = f"{key_prefix}.{key}"
    if is_efficiency(key):
        if value > 1:
            raise SuspensionSimError(f"an efficiency is in [0, 1], got {value:g}", key=where)
        return value
    param = PARAMETER_SETS[model].get(key)
    nominal = abs(param.value) if param else 0.0
    if nominal > 0 and not nominal / RANGE_FACTOR <= abs(value) <= nominal * RANGE_FACTOR:
        raise SuspensionSimError(f"{value:g} is more than {RANGE_FACTOR:g} times away from the nominal "
                                 f"{param.value:g} {param.unit}", key=where)
    return value


def check_value(model: str, key: str, value, key_prefix: str = "plant.parameters") -> float:
    """``value`` as a float, or an error if it is not physical for ``key``."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise SuspensionSimError(f"must be a number, got {value!r}", key=f"{key_prefix}.{key}")
    value = float(value)
    if value != value or value in (float("inf"), float("-inf")):
        raise SuspensionSimError(f"must be finite, got {value}", key=f"{key_prefix}.{key}")
    param = PARAMETER_SETS[model].get(key)
    positive = param.positive if param else False
    if positive and value <= 0:
        raise SuspensionSimError(f"must be > 0, got {value:g}", key=f"{key_prefix}.{key}")
    if not positive and value < 0:
        raise SuspensionSimError(f"must be >= 0, got {value:g}", key=f"{key_prefix}.{key}")
    return value
