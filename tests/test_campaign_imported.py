"""Campaigns with controllers designed elsewhere (#13): an imported LTI controller (.json from
``imported.save``, .npz, or a ``{kind = "lti"}`` table) and a Python callable run through the same
batches, worst-run logs and summaries as the project's artifacts, named by their kind and source.

The reference: the quarter car's LQR gain as an artifact without a change of variables (``u = K x``)
and as a static imported gain on the same four states (``u = D y``, ``y = x``) are the same law, so
their rows must agree.
"""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from campaign_files import quarter_campaign_toml, read
from suspension_sim import campaign as cp, imported
from suspension_sim.artifact import load_artifact
from suspension_sim.cli import main
from suspension_sim.errors import SuspensionSimError

REPO = Path(__file__).resolve().parents[1]
LQR = REPO / "controllers" / "thesis_quarter_lqr.json"

def campaign_text(controllers: str) -> str:
    """A small campaign over ``controllers`` (TOML), with one worst-run log."""
    return quarter_campaign_toml(controllers, 0.3, "uncertainty = {M_s = 0.2}\ninterior = 1", "worst_logs = 1")


@pytest.fixture
def gains(tmp_path):
    """The LQR gain three ways: an artifact with no change of variables, an imported .json, an .npz."""
    art = json.loads(LQR.read_text())
    art["change_of_variables"] = None
    art["name"] = "lqr_artifact"
    (tmp_path / "lqr_artifact.json").write_text(json.dumps(art))
    a = load_artifact(LQR)
    K = a.gain
    static = imported.LTIController(np.zeros((0, 0)), np.zeros((0, K.shape[1])), np.zeros((K.shape[0], 0)), K,
                                    None, tuple(a.states), tuple(a.actuators), name="lqr_lti")
    imported.save(static, tmp_path / "lqr_lti.json")
    np.savez(tmp_path / "lqr_npz.npz", A=np.zeros((0, 0)), B=np.zeros((0, K.shape[1])),
             C=np.zeros((K.shape[0], 0)), D=K, inputs=np.array(a.states), outputs=np.array(a.actuators),
             unit="N", sign=1)
    return tmp_path


def test_imported_lti_controllers_run_as_the_same_law_as_the_artifact(gains, capsys):
    path = gains / "c.toml"
    path.write_text(campaign_text('["lqr_artifact.json", "lqr_lti.json", '
                                                '{kind = "lti", path = "lqr_npz.npz"}]'))
    c = cp.load_campaign(path)
    assert [(x.name, x.kind) for x in c.controllers] == [("lqr_artifact", "artifact"), ("lqr_lti", "lti"),
                                                          ("lqr_npz", "lti")]
    assert "lqr_npz: imported LTI controller lqr_npz.npz (0 state(s), continuous, measures y_s, y_c, dy_s, dy_c)" \
        in c.notes
    out = gains / "out"
    assert main(["campaign", str(path), "-q", "--workers", "1", "--no-plots", "-o", str(out)]) == 0
    text = capsys.readouterr().out
    assert f"controllers: lqr_artifact (artifact: {gains / 'lqr_artifact.json'}); lqr_lti (lti: " \
           f"{gains / 'lqr_lti.json'}); lqr_npz (lti: {gains / 'lqr_npz.npz'})" in text
    rows = read(out / "results.csv")
    by = {name: [r for r in rows if r["controller"] == name] for name in ("lqr_artifact", "lqr_lti", "lqr_npz")}
    assert [len(v) for v in by.values()] == [4, 4, 4] and all(r["stable"] == "True" for r in rows)
    for name in ("lqr_lti", "lqr_npz"):
        for ref, r in zip(by["lqr_artifact"], by[name]):
            assert r["point"] == ref["point"]
            for f in cp.METRIC_FIELDS + ("iso_wk_rms",):
                a, b = float(ref[f] or "nan"), float(r[f] or "nan")
                assert (math.isnan(a) and math.isnan(b)) or b == pytest.approx(a, rel=1e-12, abs=1e-12), (name, f)
            assert r["bound"] == "" and r["bound_held"] == ""   # no certificate for an imported law
    summary = json.loads((out / "summary.json").read_text())
    assert summary["lqr_npz"]["kind"] == "lti" and summary["lqr_npz"]["source"] == str(gains / "lqr_npz.npz")
    # each one's worst run was logged through the run path and reproduced its row
    index = read(out / "worst" / "index.csv")
    assert sorted(r["controller"] for r in index) == ["lqr_artifact", "lqr_lti", "lqr_npz"]
    assert all(r["reproduced"] == "True" for r in index)


def test_a_python_callable_runs_in_a_campaign(tmp_path, capsys):
    """The paper's bench gain as a Python law (tests/python_controllers.py) on the numpy engine."""
    path = tmp_path / "c.toml"
    path.write_text('''controllers = [{kind = "callable", target = "python_controllers:bench_sof", inputs = ["x1", "x2"], unit = "N", sign = 1}]
baselines = false
[model]
name = "quanser-bench"
[road]
kind = "step"
amplitude = 0.01
time = 0.05
[timing]
control_step = 1e-3
duration = 0.2
[points]
nominal = true
vertices = false
''')
    c = cp.load_campaign(path)
    assert [(x.name, x.kind) for x in c.controllers] == [("bench_sof", "callable")]
    assert c.controllers[0].fingerprint   # the module's source enters the job keys
    out = tmp_path / "out"
    assert main(["campaign", str(path), "-q", "--workers", "1", "--no-plots", "-o", str(out)]) == 0
    assert "bench_sof (callable: target = python_controllers:bench_sof, inputs = ('x1', 'x2'), unit = N, " \
           "sign = 1)" in capsys.readouterr().out
    rows = read(out / "results.csv")
    assert len(rows) == 1 and rows[0]["stable"] == "True" and float(rows[0]["peak_actuator_force"]) > 0


@pytest.mark.parametrize("table, key, message", [
    ('{kind = "lti", path = "missing.npz"}', "controllers[0].path", "file not found"),
    ('{kind = "lti"}', "controllers[0].path", "missing required key"),
    ('{kind = "lti", path = "k.npz", colour = 1}', "controllers[0].colour", "unknown key"),
    ('{kind = "mpc"}', "controllers[0].kind", "must be one of"),
    ('{kind = "callable", target = "python_controllers:bench_sof", inputs = ["zz"], unit = "N", sign = 1}',
     "controllers[0].inputs", "unknown signal"),
])
def test_bad_imported_controllers_are_one_line(tmp_path, capsys, table, key, message):
    a = load_artifact(LQR)
    np.savez(tmp_path / "k.npz", D=a.gain, inputs=np.array(a.states), outputs=np.array(a.actuators), unit="N",
             sign=1)
    path = tmp_path / "c.toml"
    path.write_text(campaign_text(f"[{table}]"))
    with pytest.raises(SuspensionSimError) as err:
        cp.load_campaign(path)
    assert err.value.key == key and message in err.value.message
    assert main(["campaign", str(path), "-q", "--workers", "1", "-o", str(tmp_path / "out")]) == 2
    line = capsys.readouterr().err.strip()
    assert "\n" not in line and line.startswith("error: ") and f"{key}: " in line
