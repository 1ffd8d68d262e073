"""Foxglove can read the logs: @mcap/core (Foxglove's TypeScript reader) reads a fresh log end to end
(every record, CRCs, the indexed reader Foxglove uses); every topic's protobuf schema declares
@foxglove/schemas' own message definitions, and every message decodes with them (protobufjs, as
Foxglove decodes) and validates against @foxglove/schemas' JSON schemas (ajv, strict: no unknown
fields); the signals decode by field name from their own schema.  Runs tests/node/validate.mjs.

The Node packages are installed here (``npm ci`` in tests/node) when absent or older than
package-lock.json; without node and npm these tests fail, saying so.
"""
from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path

import pytest
from google.protobuf import descriptor_pb2

from scenario_files import lift_off
from suspension_sim.cli import main

REPO = Path(__file__).resolve().parents[1]
NODE_DIR = REPO / "tests" / "node"
FORMAT1 = REPO / "tests" / "fixtures" / "format1_quarter.mcap"
FORMAT2 = REPO / "tests" / "fixtures" / "format2_quarter.mcap"

SCENARIO = lift_off("foxglove validation", fault_time=0.05, duration=0.2)


def _install_node_packages() -> None:
    """``npm ci`` in tests/node unless its node_modules is as new as its package-lock.json."""
    missing = [tool for tool in ("node", "npm") if shutil.which(tool) is None]
    if missing:
        pytest.fail(f"{' and '.join(missing)} not found: the Foxglove validation needs Node.js and npm "
                    f"(e.g. apt-get install nodejs npm)", pytrace=False)
    installed = NODE_DIR / "node_modules" / ".package-lock.json"
    if installed.is_file() and installed.stat().st_mtime >= (NODE_DIR / "package-lock.json").stat().st_mtime:
        return
    p = subprocess.run(["npm", "ci", "--no-audit", "--no-fund"], cwd=NODE_DIR, capture_output=True, text=True,
                       timeout=600)
    if p.returncode != 0:
        tail = (p.stderr or p.stdout).strip().splitlines()[-5:]
        pytest.fail("npm ci in tests/node failed:\n" + "\n".join(tail), pytrace=False)


def _validate(path: Path) -> tuple[int, dict]:
    p = subprocess.run(["node", str(NODE_DIR / "validate.mjs"), str(path)], cwd=NODE_DIR,
                       capture_output=True, text=True, timeout=300)
    lines = p.stdout.strip().splitlines()
    assert lines, p.stderr
    return p.returncode, json.loads(lines[-1])


@pytest.fixture(scope="module")
def fresh_log(tmp_path_factory):
    _install_node_packages()
    d = tmp_path_factory.mktemp("foxglove")
    (d / "fx.toml").write_text(SCENARIO)
    assert main(["run", str(d / "fx.toml"), "-o", str(d / "fx.mcap"), "-q"]) == 0
    return d / "fx.mcap"


def test_foxglove_reader_reads_and_every_topic_validates(fresh_log):
    rc, out = _validate(fresh_log)
    assert rc == 0 and out["ok"], out["errors"]
    assert out["records"]["Footer"] == 1 and out["records"]["DataEnd"] == 1
    assert out["attachments"] >= 3 and out["metadata"] >= 4
    assert out["unvalidated"] == []          # every message of every topic
    v = out["validated"]
    assert set(v) == {"suspension_sim.Signals", "foxglove.FrameTransforms", "foxglove.SceneUpdate", "foxglove.Log"}
    assert v["suspension_sim.Signals"] == 201 and v["foxglove.SceneUpdate"] == v["foxglove.FrameTransforms"] > 0
    assert v["foxglove.Log"] > 0    # the fault, the lift-off
    assert v["foxglove.Log"] + sum(v[k] for k in v if k != "foxglove.Log") == out["messages"]


def test_a_format1_log_still_validates(fresh_log):
    rc, out = _validate(FORMAT1)
    assert rc == 0 and out["ok"], out["errors"]
    assert out["unvalidated"] == [] and out["validated"]["foxglove.SceneUpdate"] > 0


def test_a_format2_log_still_validates(fresh_log):
    rc, out = _validate(FORMAT2)
    assert rc == 0 and out["ok"], out["errors"]
    assert out["unvalidated"] == [] and out["validated"]["suspension_sim.Signals"] == 3 * 201


def test_validator_rejects_a_truncated_file(fresh_log, tmp_path):
    bad = tmp_path / "cut.mcap"
    bad.write_bytes(fresh_log.read_bytes()[: fresh_log.stat().st_size // 2])
    rc, out = _validate(bad)
    assert rc == 1 and not out["ok"]


def _fake_log_schema() -> bytes:
    """A ``foxglove.Log`` whose ``level`` is a string: not Foxglove's definition."""
    f = descriptor_pb2.FileDescriptorProto(name="foxglove/Log.proto", package="foxglove", syntax="proto3")
    m = f.message_type.add(name="Log")
    m.field.add(name="level", number=2, type=descriptor_pb2.FieldDescriptorProto.TYPE_STRING,
                label=descriptor_pb2.FieldDescriptorProto.LABEL_OPTIONAL)
    m.field.add(name="message", number=3, type=descriptor_pb2.FieldDescriptorProto.TYPE_STRING,
                label=descriptor_pb2.FieldDescriptorProto.LABEL_OPTIONAL)
    return descriptor_pb2.FileDescriptorSet(file=[f]).SerializeToString()


def test_validator_rejects_a_schema_foxglove_would_not_read(fresh_log, tmp_path):
    from suspension_sim.log import LogWriter
    bad = tmp_path / "bad_log.mcap"
    with LogWriter(bad) as w:   # level as a string (field 2, length-delimited "ERROR")
        w.write(w.channel("/events", "foxglove.Log", _fake_log_schema()), 0, b"\x12\x05ERROR\x1a\x01x")
    rc, out = _validate(bad)
    assert rc == 1 and any("foxglove.Log" in e and "differs from @foxglove/schemas" in e for e in out["errors"]), out


def test_validator_rejects_a_message_that_does_not_decode(fresh_log, tmp_path):
    from suspension_sim.log import LOG_SCHEMA, LogWriter
    bad = tmp_path / "bad_message.mcap"
    with LogWriter(bad) as w:   # Foxglove's schema, a message cut in the middle of its text
        w.write(w.channel("/events", "foxglove.Log", LOG_SCHEMA), 0, b"\x1a\x10cut")
    rc, out = _validate(bad)
    assert rc == 1 and any("does not decode" in e for e in out["errors"]), out
