"""Foxglove can read the logs: @mcap/core (Foxglove's TypeScript reader) reads a fresh log end to end
(every record, CRCs, the indexed reader Foxglove uses), and its foxglove.* JSON messages validate
against @foxglove/schemas (ajv, strict: no unknown fields).  Runs tests/node/validate.mjs.

Skips only if node/npm are missing or tests/node/node_modules is absent (.ci/run installs it).
"""
from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path

import pytest

from scenario_files import lift_off
from suspension_sim.cli import main

REPO = Path(__file__).resolve().parents[1]
NODE_DIR = REPO / "tests" / "node"

SCENARIO = lift_off("foxglove validation", fault_time=0.05, duration=0.2)


def _node_ready() -> str | None:
    if shutil.which("node") is None or shutil.which("npm") is None:
        return "node/npm not installed"
    if not (NODE_DIR / "node_modules" / "@mcap" / "core").is_dir():
        return "tests/node/node_modules absent: run (cd tests/node && npm ci)"
    return None


def _validate(path: Path) -> tuple[int, dict]:
    p = subprocess.run(["node", str(NODE_DIR / "validate.mjs"), str(path)], cwd=NODE_DIR,
                       capture_output=True, text=True, timeout=120)
    lines = p.stdout.strip().splitlines()
    assert lines, p.stderr
    return p.returncode, json.loads(lines[-1])


@pytest.fixture(scope="module")
def fresh_log(tmp_path_factory):
    reason = _node_ready()
    if reason:
        pytest.skip(reason)
    d = tmp_path_factory.mktemp("foxglove")
    (d / "fx.toml").write_text(SCENARIO)
    assert main(["run", str(d / "fx.toml"), "-o", str(d / "fx.mcap"), "-q"]) == 0
    return d / "fx.mcap"


def test_foxglove_reader_reads_and_schemas_validate(fresh_log):
    rc, out = _validate(fresh_log)
    assert rc == 0 and out["ok"], out["errors"]
    assert out["records"]["Footer"] == 1 and out["records"]["DataEnd"] == 1
    assert out["attachments"] >= 3 and out["metadata"] >= 4
    v = out["validated"]
    assert v["foxglove.FrameTransforms"] > 0 and v["foxglove.SceneUpdate"] > 0
    assert v["foxglove.Log"] > 0    # the fault, the lift-off


def test_validator_rejects_a_truncated_file(fresh_log, tmp_path):
    bad = tmp_path / "cut.mcap"
    bad.write_bytes(fresh_log.read_bytes()[: fresh_log.stat().st_size // 2])
    rc, out = _validate(bad)
    assert rc == 1 and not out["ok"]


def test_validator_rejects_a_message_foxglove_would_not_read(fresh_log, tmp_path):
    from suspension_sim.log import LOG_SCHEMA, LogWriter
    bad = tmp_path / "bad_log.mcap"
    with LogWriter(bad) as w:   # a foxglove.Log whose level is a string and with an unknown field
        w.write("/events", 0, json.dumps({"timestamp": {"sec": 0, "nsec": 0}, "level": "ERROR",
                                          "message": "x", "severity": 1}).encode(), LOG_SCHEMA)
    rc, out = _validate(bad)
    assert rc == 1 and any("foxglove.Log" in e for e in out["errors"])
