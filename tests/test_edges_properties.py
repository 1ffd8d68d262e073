"""Property-based tests of the four parsers (scenario, spec, campaign, artifact), with Hypothesis.

A document is a shipped one (made short) with up to three values replaced by
anything TOML or JSON can hold: nan, inf, huge and tiny floats, 64-bit
integers, strings, booleans, lists, tables.  Every such document is either
rejected with one SuspensionSimError (a one-line message naming the file),
or accepted, and then runs a 0.05 s simulation without an exception.
"""
import copy
import dataclasses
import json
import math
import tomllib
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, event, given, settings, strategies as st

from suspension_sim import resources
from suspension_sim.artifact import from_json
from suspension_sim.errors import SuspensionSimError
from suspension_sim.scenario import build_run, parse_scenario
from suspension_sim.runner import run_batch

pytestmark = pytest.mark.harness   # 230 documents, 0 exceptions but one-line errors: 93 s on a loaded 2-core machine

SHORT = 0.05
VALUES = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([math.nan, math.inf, -math.inf, 0.0, -1.0, 1e300, 1e-300, 1e9, 3600.0, 1e-9, 0.5, 5.0]),
    st.integers(min_value=-2 ** 63, max_value=2 ** 63 - 1),
    st.sampled_from(["abc", "", "zz", "x1", "u", "tune", "lqr", "step"]),
    st.booleans(),
    st.lists(st.floats(allow_nan=True, allow_infinity=True), max_size=4),
    st.lists(st.sampled_from(["zz", "x1", "y_s"]), max_size=2),
    st.just({}),
)
SETTINGS = settings(max_examples=40, deadline=None, derandomize=True,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])


def _shipped(kind: str, name: str) -> dict:
    path = resources.folder(kind) / name
    return json.loads(path.read_text()) if path.suffix == ".json" else tomllib.loads(path.read_text())


def _paths(doc, path=()):
    if isinstance(doc, dict):
        for k, v in doc.items():
            yield path + (k,)
            yield from _paths(v, path + (k,))
    elif isinstance(doc, list):
        for i, v in enumerate(doc):
            yield path + (i,)
            yield from _paths(v, path + (i,))


def mutated(base: dict, focus: tuple[str, ...] = ()):
    """A strategy: ``base`` with 1 to 3 of its values replaced (``focus``: keys drawn more often)."""
    paths = list(_paths(base))
    favoured = [p for p in paths if p and p[0] in focus] or paths

    @st.composite
    def build(draw):
        doc = copy.deepcopy(base)
        for _ in range(draw(st.integers(1, 3))):
            path = draw(st.sampled_from(favoured if draw(st.booleans()) else paths))
            target = doc
            try:
                for p in path[:-1]:
                    target = target[p]
                target[path[-1]] = draw(VALUES)
            except (KeyError, IndexError, TypeError):   # an earlier change removed this path
                pass
        return doc
    return build()


def accepted_or_one_error(fn, stage: str = "parsed"):
    """``fn()``'s result, or None if it raised one SuspensionSimError of one line (counted per ``stage`` in
    Hypothesis's statistics, ``--hypothesis-show-statistics``)."""
    try:
        result = fn()
    except SuspensionSimError as exc:
        assert "\n" not in str(exc) and str(exc).strip()
        event(f"{stage}: rejected")
        return None
    event(f"{stage}: accepted")
    return result


def non_finite(doc, path=()) -> list[str]:
    """Where ``doc`` holds nan or inf: an accepted document must hold none."""
    if isinstance(doc, float) and not math.isfinite(doc):
        return [".".join(map(str, path))]
    if isinstance(doc, dict):
        return [w for k, v in doc.items() for w in non_finite(v, path + (k,))]
    if isinstance(doc, list):
        return [w for i, v in enumerate(doc) for w in non_finite(v, path + (i,))]
    return []


def _short(doc: dict) -> dict:
    doc = copy.deepcopy(doc)
    doc.setdefault("timing", {})["duration"] = SHORT
    return doc


def _simulate(scenario):
    r = build_run(scenario)
    tr = run_batch(r.models, r.heights, r.controller, scenario.loop, scenario.actuator, labels=r.labels)
    assert tr.t.shape[0] >= 1
    for st_ in tr.status:   # a run that was stopped says why, at a finite time
        assert st_.ok or (st_.reason and st_.stopped_at is not None and math.isfinite(st_.stopped_at))
    return tr


SCENARIO_DIR = resources.folder("scenarios")
QUARTER = _short(_shipped("scenarios", "quarter_step_lqr_20.toml"))
FULL = _short(_shipped("scenarios", "full_bump_50.toml"))


@SETTINGS
@given(doc=mutated(QUARTER, focus=("timing", "controller", "physics", "road", "actuator", "fault")))
def test_scenarios_are_accepted_and_run_or_rejected_in_one_line(doc):
    file = str(SCENARIO_DIR / "fuzzed.toml")   # relative paths resolve as in the shipped file
    s = accepted_or_one_error(lambda: parse_scenario(doc, "fuzzed", file))
    if s is not None:
        assert non_finite(doc) == [], "accepted with a non-finite value"
        accepted_or_one_error(lambda: _simulate(s), "simulated")


@SETTINGS
@given(doc=mutated(FULL, focus=("road", "model", "actuator")))
def test_full_car_scenarios_too(doc):
    file = str(SCENARIO_DIR / "fuzzed.toml")
    s = accepted_or_one_error(lambda: parse_scenario(doc, "fuzzed", file))
    if s is not None:
        assert non_finite(doc) == [], "accepted with a non-finite value"
        accepted_or_one_error(lambda: _simulate(s), "simulated")


ARTIFACT = _shipped("controllers", "thesis_quarter_h2gc_20.json")
SOF_ARTIFACT = _shipped("controllers", "paper_bench_sof.json")


def _with_artifact(scenario_doc: dict, artifact: dict, tmp: Path):
    path = tmp / "a.json"
    path.write_text(json.dumps(artifact))
    doc = copy.deepcopy(scenario_doc)
    doc["controller"] = {"kind": "artifact", "path": str(path)}
    return parse_scenario(doc, "fuzzed", str(tmp / "s.toml"))


@SETTINGS
@given(doc=mutated(ARTIFACT, focus=("K", "change_of_variables", "states", "actuators", "measured", "bound",
                                    "plant", "parameters", "verification")))
def test_artifacts_are_validated_on_load(doc, tmp_path_factory):
    a = accepted_or_one_error(lambda: from_json(copy.deepcopy(doc), "fuzzed.json"))
    if a is None:
        return
    assert np.all(np.isfinite(a.gain)), "a non-finite gain was accepted"
    assert non_finite({k: doc[k] for k in ("K", "change_of_variables", "bound", "parameters") if k in doc}) == []
    tmp = tmp_path_factory.mktemp("artifact")
    s = accepted_or_one_error(lambda: _with_artifact(QUARTER, doc, tmp))
    if s is not None:
        accepted_or_one_error(lambda: _simulate(s), "simulated")


BENCH = _short(_shipped("scenarios", "bench_sof_15s.toml"))


@SETTINGS
@given(doc=mutated(SOF_ARTIFACT, focus=("K", "measured", "states", "actuators")))
def test_output_feedback_artifacts_too(doc, tmp_path_factory):
    a = accepted_or_one_error(lambda: from_json(copy.deepcopy(doc), "fuzzed.json"))
    if a is None:
        return
    tmp = tmp_path_factory.mktemp("artifact")
    s = accepted_or_one_error(lambda: _with_artifact(BENCH, doc, tmp))
    if s is not None:
        accepted_or_one_error(lambda: _simulate(s), "simulated")


SPECS = [_shipped("controllers", n) for n in ("thesis_quarter_lqr.toml", "thesis_quarter_h2gc_20.toml",
                                               "paper_bench_sof.toml", "thesis_quarter_youla.toml")]


@settings(SETTINGS, max_examples=30)
@given(index=st.integers(0, len(SPECS) - 1), data=st.data())
def test_specs_are_accepted_and_synthesized_or_rejected_in_one_line(index, data, tmp_path_factory):
    from suspension_sim.design import run_design
    from suspension_sim.spec import parse_spec

    doc = data.draw(mutated(SPECS[index], focus=("design",)))
    spec = accepted_or_one_error(lambda: parse_spec(doc, "fuzzed", "fuzzed.toml"))
    if spec is None:
        return
    assert non_finite(doc) == [], "accepted with a non-finite value"
    artifact = accepted_or_one_error(lambda: run_design(spec), "synthesized")
    if artifact is None:
        return
    if artifact.verification.passed:
        assert np.all(np.isfinite(artifact.gain)), "a non-finite gain was verified"
        assert math.isfinite(artifact.bound)
    tmp = tmp_path_factory.mktemp("spec")
    base = BENCH if artifact.plant == "quanser-bench" else QUARTER
    s = accepted_or_one_error(lambda: _with_artifact(base, artifact.to_json(), tmp))
    if s is not None:
        accepted_or_one_error(lambda: _simulate(s), "simulated")


CAMPAIGN = {
    "controllers": [str(resources.folder("controllers") / "thesis_quarter_lqr.json")],
    "baselines": False, "seed": 0, "worst_logs": 0,
    "model": {"name": "thesis-quarter"},
    "road": {"kind": "step", "amplitude": 0.02},
    "timing": {"control_step": 1e-3, "duration": SHORT},
    "points": {"uncertainty": {"M_s": 0.2}, "nominal": True, "vertices": True, "interior": 1,
               "scale": [1.5], "beyond": {"K_p": [0.5]}},
    "faults": {"actuator": ["u"], "efficiency": [0.5], "time": [0.01]},
}


@SETTINGS
@given(doc=mutated(CAMPAIGN, focus=("points", "faults", "timing", "controllers", "model")))
def test_campaigns_are_accepted_and_run_or_rejected_in_one_line(doc, tmp_path_factory):
    from suspension_sim.campaign import jobs, parse_campaign, run_job

    tmp = tmp_path_factory.mktemp("campaign")
    c = accepted_or_one_error(lambda: parse_campaign(doc, "fuzzed", str(tmp / "c.toml"), synth_dir=tmp))
    if c is None:
        return
    assert non_finite(doc) == [], "accepted with a non-finite value"
    todo = jobs(c)
    assert len(todo) <= 1000
    accepted_or_one_error(lambda: run_job(dataclasses.replace(todo[0], engine="auto")), "simulated")
