"""The passive baseline under a campaign's fault cases (issue #5): it runs them once, as the fault-free case,
and the runs it skips would have been identical to that one, bit for bit, with or without ``static = true``.

Tiny: the quarter car, 0.2 s runs on a 2 cm step, nominal and ``M_s x2``.
"""
from __future__ import annotations

import copy
import math
from pathlib import Path

import numpy as np
import pytest

from suspension_sim import campaign as cp
from suspension_sim.model import PhysicsOptions, compile_model

REPO = Path(__file__).resolve().parents[1]
H2GC = str(REPO / "controllers" / "thesis_quarter_h2gc_20.json")

BASE = {
    "controllers": [H2GC, "passive"], "baselines": False,
    "model": {"name": "thesis-quarter"},
    "road": {"kind": "step", "amplitude": 0.02},
    "timing": {"control_step": 1e-3, "duration": 0.2},
    "points": {"nominal": True, "vertices": False, "beyond": {"M_s": [2.0]}},
    "faults": {"actuator": ["u"], "efficiency": [0.5, 0.0], "time": [0.0, 0.1], "include_none": True},
}
FAULT_CASES = 1 + 2 * 2          # none, and efficiency x time
COMPARED = (*cp.REPRODUCED_FIELDS, "stable", "status", "bound", "bound_held", "point", "param_M_s")


def campaign(static: bool = False, **changes) -> cp.Campaign:
    data = copy.deepcopy(BASE)
    data["faults"]["static"] = static
    data.update(changes)
    return cp.parse_campaign(data)


def same(a, b) -> bool:
    return a == b or (isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b))


def test_passive_runs_each_fault_case_once_as_the_fault_free_case(tmp_path):
    c = campaign(roads={"amplitude": [0.01, 0.02]})
    h2, passive = c.controllers
    assert len(c.variants_for(h2)) == 2 * FAULT_CASES and len(c.variants_for(passive)) == 2
    assert c.n_simulations == (2 * FAULT_CASES + 2) * 2
    assert any("passive: its 10 road/fault/physics case(s) run as 2" in n for n in c.notes)
    out = cp.run_campaign(c, tmp_path, workers=1, plots=False)
    assert out.ran == c.n_simulations == len(out.rows)
    mine = [r for r in out.rows if r["controller"] == "passive"]
    # one row per point and road, and each says it is the fault-free case
    assert len(mine) == 2 * 2 and len({(r["point"], r["road_amplitude"]) for r in mine}) == 4
    assert all(r["fault_actuator"] == "" and r["fault_efficiency"] == 1.0 and r["fault_time"] == "" for r in mine)
    cases = {(r["fault_actuator"], r["fault_efficiency"], r["fault_time"]) for r in out.rows
             if r["controller"] == h2.name}
    assert cases == {("", 1.0, "")} | {("u", e, t) for e in (0.5, 0.0) for t in (0.0, 0.1)}
    assert out.summaries["passive"]["runs"] == 4


def test_static_faults_are_folded_too_the_passive_springs_carry_the_weight():
    c = campaign(static=True)
    assert len(c.variants_for(c.controllers[1])) == 1
    # without include_none the fault-free case is added for the passive alone
    data = copy.deepcopy(BASE)
    data["faults"]["include_none"] = False
    c = cp.parse_campaign(data)
    assert len(c.variants) == 4 and all(v.faults for v in c.variants)
    assert [v.faults for v in c.variants_for(c.controllers[1])] == [()]


@pytest.mark.parametrize("static", [False, True])
def test_the_skipped_passive_runs_would_have_been_identical(static):
    c = campaign(static=static)
    h2, passive = c.controllers
    ref_variant, = c.variants_for(passive)
    ref = cp.run_job(cp.make_job(c, passive, ref_variant))
    for v in c.variants:
        if not v.faults:
            continue
        rows = cp.run_job(cp.make_job(c, passive, v))   # what the campaign no longer runs
        assert [r["fault_actuator"] for r in rows] == ["u", "u"]
        for a, b in zip(rows, ref):
            for f in COMPARED:
                assert same(a[f], b[f]), (v.fault_label, f, a[f], b[f])
        # the same fault does change the controlled car: the comparison is not vacuous
        faulted = cp.run_job(cp.make_job(c, h2, v))[0]
        intact = cp.run_job(cp.make_job(c, h2, ref_variant))[0]
        assert faulted["rms_actuator_force"] != intact["rms_actuator_force"]


def test_the_skipped_passive_trajectories_are_bit_identical():
    c = campaign(static=True)
    passive = c.controllers[1]
    failed = next(v for v in c.variants if v.fault_label == cp.FaultCase("u", 0.0, 0.0))
    ref = cp.rerun(c, cp.make_job(c, passive, c.variants_for(passive)[0]), 1)[2]
    tr = cp.rerun(c, cp.make_job(c, passive, failed), 1)[2]
    for name in ("x", "qpos", "qvel", "ctrl", "strut_force", "tyre_force", "tyre_length"):
        assert np.array_equal(getattr(tr, name), getattr(ref, name)), name
    assert np.abs(ref.x).max() > 1e-3   # the road moved it


def test_static_force_lost_only_where_there_is_a_static_force():
    active = compile_model("thesis-quarter", None, PhysicsOptions())
    passive = compile_model("thesis-quarter", None, PhysicsOptions(passive=True))
    assert active.feedforward[0] > 0 and passive.feedforward[0] == 0
    fail = {"actuator": "u", "time": 0.0, "efficiency": 0.0, "static": True}
    assert cp.static_force_lost([fail], [active])
    assert not cp.static_force_lost([fail], [passive])
    assert not cp.static_force_lost([dict(fail, static=False)], [active])
    assert not cp.static_force_lost([dict(fail, efficiency=1.0)], [active])
    # every shipped model's passive variant carries its weight on springs: nothing to lose
    for name in ("thesis-half", "thesis-full", "quanser-bench"):
        m = compile_model(name, None, PhysicsOptions(passive=True))
        assert not cp.static_force_lost([dict(fail, actuator=a) for a in m.actuators], [m])


def test_static_true_does_change_the_controlled_car():
    """The fault model the passive folding relies on: ``static = true`` removes the active car's static
    force (it sags onto its bump stop), which ``static = false`` keeps."""
    kept, lost = (campaign(static=s) for s in (False, True))
    h2 = kept.controllers[0]

    def run(c):
        v = next(v for v in c.variants if v.fault_label == cp.FaultCase("u", 0.0, 0.0))
        return cp.run_job(cp.make_job(c, h2, v))[0]
    assert run(lost)["peak_travel"] > 2 * run(kept)["peak_travel"]
