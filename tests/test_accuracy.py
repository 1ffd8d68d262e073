"""The physics step chosen by accuracy (#16), at the tolerances benchmarks/accuracy.py measured.

The benchmark's own machinery (cases built from the shipped scenarios, real
MuJoCo runs through the runner, the metric errors with their floors) is
used, so the tests check its claims, not a re-derivation of them.
"""
import copy
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import accuracy  # noqa: E402

from suspension_sim.timestep import DEFAULT_STEP  # noqa: E402

#: the largest RK4 step passing every shipped scenario of each model (benchmarks/accuracy.py, README), as
#: steps per 1 ms control step: the scenarios' default (suspension_sim.timestep.DEFAULT_STEP), the step
#: test_timestep.py asserts every shipped scenario is chosen to run at.
DEFAULT_N = {m: round(accuracy.CONTROL_STEP / DEFAULT_STEP[accuracy._load(names[0])[0]["model"]["name"]])
             for m, names in accuracy.MODELS.items()}


def nominal(case: accuracy.Case) -> accuracy.Case:
    data = copy.deepcopy(case.data)
    data["model"].pop("uncertainty", None)
    return accuracy.Case(case.model, case.name + " (nominal)", data, case.file, case.kind)


def shipped(model: str, name: str) -> accuracy.Case:
    return accuracy.Case(model, name, *accuracy._load(name))


def worst(case, integrator, n, ref):
    ms, _ = accuracy.run_case(case, integrator, n)
    return max(accuracy.errors(ms, ref).values())


@pytest.fixture(scope="module")
def quarter():
    case = nominal(shipped("quarter", accuracy.MODELS["quarter"][0]))
    return case, accuracy.run_case(case, "RK4", accuracy.REFERENCE)[0]


# the bench's 15 s run is the costly one: it is in the slow set
@pytest.mark.parametrize("model", ["quarter", "half", "full", pytest.param("bench", marks=pytest.mark.slow)])
def test_default_step_holds_every_metric_to_1e4_at_nominal(model, quarter):
    case, ref = quarter if model == "quarter" else (None, None)
    if case is None:
        case = nominal(shipped(model, accuracy.MODELS[model][0]))
        ref, _ = accuracy.run_case(case, "RK4", accuracy.REFERENCE)
    check, _ = accuracy.run_case(case, "RK4", accuracy.CHECK)
    assert max(accuracy.errors(check, ref).values()) < 1e-6        # the reference is converged (<= 4e-8 seen)
    assert DEFAULT_N[model] == 1
    assert worst(case, "RK4", DEFAULT_N[model], ref) <= accuracy.TOLERANCE     # 2e-6 .. 6e-5 seen


@pytest.mark.slow
@pytest.mark.parametrize("model,name", [(m, n) for m, names in accuracy.MODELS.items() for n in names])
def test_default_step_holds_every_metric_to_1e4_on_every_shipped_simulation(model, name):
    case = shipped(model, name)
    ref, _ = accuracy.run_case(case, "RK4", accuracy.REFERENCE)
    assert worst(case, "RK4", DEFAULT_N[model], ref) <= accuracy.TOLERANCE


def test_first_order_integrators_miss_1e4_even_at_a_tenth_of_the_control_step(quarter):
    """Why the defaults are RK4's: Euler and implicitfast at 0.1 ms are still 8e-4 off."""
    case, ref = quarter
    for integrator in ("Euler", "implicitfast"):
        assert worst(case, integrator, 10, ref) > 5 * accuracy.TOLERANCE     # 8e-4 measured at 0.1 ms


def test_bump_stop_contact_is_where_no_step_reaches_1e4():
    """The limit of the claim: once a bump stop acts, even RK4 at 50 µs and 100 µs differ by more
    than 1e-4 (3.6e-4 measured on the quarter car, 2.4e-3 half, 6.3e-4 full), and 1 ms is 1.9e-3 off."""
    case = next(c for c in accuracy.variants("quarter") if c.kind == "bump stops")
    ref, _ = accuracy.run_case(case, "RK4", accuracy.REFERENCE)
    assert accuracy.acted(case, ref)
    check, _ = accuracy.run_case(case, "RK4", accuracy.CHECK)
    assert max(accuracy.errors(check, ref).values()) > accuracy.TOLERANCE
    assert worst(case, "RK4", 1, ref) > accuracy.TOLERANCE
