"""Run logs (MCAP): round trip, simulation time, events, metadata, attachments, inspect, bad input.

Fast: one short quarter-car scenario with a fault, run once per module.
"""
from __future__ import annotations

import dataclasses
import json
import re
import shutil
from pathlib import Path

import numpy as np
import pytest
from foxglove_schemas_protobuf.FrameTransforms_pb2 import FrameTransforms
from foxglove_schemas_protobuf.Log_pb2 import Log as LogMessage
from foxglove_schemas_protobuf.SceneEntityDeletion_pb2 import SceneEntityDeletion
from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate
from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
from mcap.reader import make_reader

from scenario_files import lift_off
from suspension_sim import metrics, resources, scene
from suspension_sim.cli import main
from suspension_sim.errors import SuspensionSimError
from suspension_sim.log import FORMAT_VERSION, LogWriter, read_log, simulation_fields, slug, write_run
from suspension_sim.model import probes
from suspension_sim.runner import Status
from suspension_sim.scenario import build_run, load_scenario, run

REPO = Path(__file__).resolve().parents[1]
QUARTER_LQR = REPO / "controllers" / "thesis_quarter_lqr.json"
ARRAYS = ("x", "qpos", "qvel", "act", "road", "command", "ctrl", "strut_force", "tyre_force",
          "tyre_length", "rate_limited")

SCENARIO = lift_off("log test", fault_time=0.1, duration=0.3, seed=7)


@pytest.fixture(scope="module")
def case(tmp_path_factory):
    d = tmp_path_factory.mktemp("log")
    path = d / "quarter_log.toml"
    path.write_text(SCENARIO)
    s = load_scenario(path)
    r, tr = run(s)
    m = metrics.compute(tr, [probes(c) for c in r.models])
    out = write_run(d / "run.mcap", s, r, tr, m)
    return s, r, tr, m, out


def test_round_trip_arrays_metrics_metadata_attachments(case):
    s, r, tr, m, out = case
    log = read_log(out)
    back = log.trajectories
    for name in ARRAYS:
        a, b = getattr(tr, name), getattr(back, name)
        assert a.shape == b.shape, name
        assert np.array_equal(a, b, equal_nan=True), name     # bit-identical: shortest round-trip floats
    assert np.array_equal(tr.t, back.t)
    assert back.labels == tr.labels and back.status == tr.status
    assert back.control_step == tr.control_step and back.physics_step == tr.physics_step
    assert back.parameters == [{k: float(v) for k, v in p.items()} for p in tr.parameters]
    assert metrics.compute(back, [probes(c) for c in r.models]) == m     # metrics recomputed from the file
    assert log.metrics["nominal"] == m[0].to_json()
    head = log.metadata["suspension_sim"]
    assert head["format_version"] == str(FORMAT_VERSION) and head["seed"] == "7"
    assert {"version.mujoco", "version.numpy", "version.suspension-sim", "git_revision"} <= set(head)
    assert log.metadata["scenario"]["source"] == SCENARIO
    assert set(log.attachments) == {"quarter_log.toml", "thesis_quarter_lqr.json", "thesis-quarter.xml"}
    assert log.attachments["quarter_log.toml"].decode() == SCENARIO
    assert json.loads(log.attachments["thesis_quarter_lqr.json"])["K"] == r.artifact.K
    assert b"<mujoco" in log.attachments["thesis-quarter.xml"]
    assert log.slugs == ["nominal", "vertex_01", "vertex_02"]


def _messages(path, topic):
    with open(path, "rb") as f:
        return list(make_reader(f).iter_messages(topics=[topic]))


def _signals_class(schema_data: bytes):
    """The Signals message class from the log's FileDescriptorSet, by google.protobuf (not our packer)."""
    fds = descriptor_pb2.FileDescriptorSet.FromString(schema_data)
    pool = descriptor_pool.DescriptorPool()
    for f in fds.file:
        pool.Add(f)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName("suspension_sim.Signals"))


def test_timestamps_are_simulation_time_and_mcap_validates(case):
    _, _, tr, _, out = case
    N = tr.command.shape[1]
    with open(out, "rb") as f:
        reader = make_reader(f, validate_crcs=True)
        summary = reader.get_summary()
        assert summary is not None and summary.chunk_indexes and summary.statistics.message_count > 0
        assert summary.statistics.message_start_time == 0
        assert summary.statistics.message_end_time == round(N * tr.control_step * 1e9)
        topics = {c.topic: c for c in summary.channels.values()}
        schemas = {summary.schemas[c.schema_id].name for c in summary.channels.values()}
        assert schemas == {"suspension_sim.Signals", "foxglove.FrameTransforms", "foxglove.SceneUpdate",
                           "foxglove.Log"}
        for c in summary.channels.values():
            assert summary.schemas[c.schema_id].encoding == "protobuf" and c.message_encoding == "protobuf"
        official = {"foxglove.FrameTransforms": FrameTransforms, "foxglove.SceneUpdate": SceneUpdate,
                    "foxglove.Log": LogMessage}
        for s in summary.schemas.values():   # the schemas are Foxglove's own, as published
            if s.name in official:
                fds = descriptor_pb2.FileDescriptorSet.FromString(s.data)
                mine = {f.name: f for f in fds.file}
                ref = descriptor_pb2.FileDescriptorProto()
                official[s.name].DESCRIPTOR.file.CopyToProto(ref)
                assert mine[ref.name] == ref
        times, scene_times, count = [], [], 0
        signals = _signals_class(summary.schemas[topics["/signals"].schema_id].data)
        for schema, channel, message in reader.iter_messages(log_time_order=False):
            count += 1
            assert message.log_time == message.publish_time
            if channel.topic == "/signals":
                times.append(message.log_time)
                tick = signals.FromString(message.data)
                for sim in (tick.nominal, tick.vertex_01, tick.vertex_02):
                    assert sim.t == pytest.approx(message.log_time / 1e9, abs=1e-12)
            elif channel.topic == "/sim/nominal/tf":
                scene_times.append(message.log_time)
                ts = FrameTransforms.FromString(message.data).transforms[0].timestamp
                assert ts.seconds * 10 ** 9 + ts.nanos == message.log_time
            elif channel.topic.endswith("/events"):
                ts = LogMessage.FromString(message.data).timestamp
                assert ts.seconds * 10 ** 9 + ts.nanos == message.log_time
        assert count == summary.statistics.message_count
    assert times == [round(k * tr.control_step * 1e9) for k in range(N + 1)]   # 0 ns is t = 0
    assert 1e9 / np.diff(scene_times).max() >= 30.0     # 3D at >= 30 Hz (Foxglove interpolates tf)
    assert "/signals" in topics and "/sim/vertex_02/tf" in topics and "/sim/nominal/scene" in topics
    assert not [t for t in topics if t.endswith("/signals") and t != "/signals"]   # one message per tick


def test_signal_fields_are_named_scalars(case):
    _, r, tr, _, out = case
    messages = _messages(out, "/signals")
    schema, _, message = messages[5]
    tick = _signals_class(schema.data).FromString(message.data)
    assert [f.name for f in tick.DESCRIPTOR.fields] == ["nominal", "vertex_01", "vertex_02"]
    body = tick.nominal
    names = {f.name for f in body.DESCRIPTOR.fields}
    for name in ("y_c", "y_s", "dy_c", "road", "command_u", "strut_force_u", "tyre_force", "travel",
                 "body_acc", "lift_off", "qpos_0", "rate_limited_u"):
        assert name in names, name
    assert body.y_c == tr.x[0, 5, 1] and body.strut_force_u == tr.strut_force[0, 5, 0]
    assert tick.vertex_02.y_c == tr.x[2, 5, 1] and tick.vertex_01.strut_force_u == tr.strut_force[1, 5, 0]
    h = probes(r.models[0]).heave_dof
    assert body.body_acc == (tr.qvel[0, 6, h] - tr.qvel[0, 5, h]) / tr.control_step
    last = _signals_class(schema.data).FromString(messages[-1][2].data).nominal
    assert last.y_c == tr.x[0, -1, 1] and np.isnan(last.strut_force_u)   # last tick: states only


def test_scene_shows_force_arrows_the_road_and_airborne_wheels(case):
    s, r, tr, _, out = case
    dt = tr.control_step
    limit = probes(r.models[0]).force_limit
    assert limit == 1500.0
    tfs = [(m.log_time, FrameTransforms.FromString(m.data)) for _, _, m in _messages(out, "/sim/nominal/tf")]
    scenes = [(m.log_time, SceneUpdate.FromString(m.data)) for _, _, m in _messages(out, "/sim/nominal/scene")]
    assert [t for t, _ in tfs] == [t for t, _ in scenes]
    lifted = saturated = 0
    for (t_ns, tf), (_, sc) in zip(tfs, scenes):
        k = min(round(t_ns / 1e9 / dt), tr.command.shape[1] - 1)
        assert len(sc.deletions) == 1 and sc.deletions[0].type == SceneEntityDeletion.Type.ALL
        entities = {e.id: e for e in sc.entities}
        (arrow,) = entities["nominal/strut_force_u"].arrows
        force = tr.strut_force[0, k, 0]
        assert arrow.shaft_length == pytest.approx(scene.ARROW_LENGTH * abs(force) / limit)
        assert arrow.pose.orientation.y == pytest.approx(-np.sqrt(0.5) if force >= 0 else np.sqrt(0.5))
        if abs(force) >= limit * (1 - 1e-9):
            saturated += 1
            assert (arrow.color.r, arrow.color.g) == (1.0, 0.0)
        wheel = entities["nominal/wheel"].cylinders[0].color
        airborne = tr.tyre_force[0, k, 0] <= 0
        lifted += airborne
        assert ((wheel.r, wheel.g, wheel.b) == pytest.approx(scene.AIRBORNE[:3])) == airborne
        # the road under the wheel: the line's point at this tick, moved by the road frame, is at the
        # road patch's position and the road's height
        road_frame = {t.child_frame_id: t for t in tf.transforms}["nominal/road"]
        points = [p for e in sc.entities if e.frame_id == "nominal/road" for line in e.lines for p in line.points]
        xs = np.array([p.x for p in points]) + road_frame.translation.x
        x0, t, T = r.models[0].road_base[0][0], k * dt, tr.command.shape[1] * dt
        v = scene.DISPLAY_SPEED      # a step road has no speed
        assert xs.min() <= x0 - min(scene.BEHIND, v * t) + 1e-9 and xs.max() >= x0 + min(scene.AHEAD, v * (T - t)) - 1e-9
        assert xs.min() >= x0 - scene.BEHIND - scene.SEGMENT - 1e-9 and xs.max() <= x0 + scene.AHEAD + scene.SEGMENT
        order = np.argsort(xs, kind="stable")
        under = np.interp(x0, xs[order], np.array([p.z for p in points])[order])
        assert under == pytest.approx(r.models[0].road_base[0][2] + tr.road[k, 0], abs=1e-12)
    assert lifted and saturated      # the scenario lifts the wheel and saturates the strut


def test_events_for_fault_lift_off_and_saturation(case):
    _, _, tr, m, out = case
    events = read_log(out, signals=False).events["nominal"]
    fault = [e for e in events if e[2].startswith("fault:")]
    assert fault and fault[0][0] == pytest.approx(0.1)
    assert "derated to 50%" in fault[0][2]
    if m[0].lift_off_time > 0:
        assert any(e[2].startswith("lift-off:") for e in events)
    if m[0].saturation_time > 0:
        assert any(e[2].startswith("saturation:") for e in events)
    assert [e[0] for e in events] == sorted(e[0] for e in events)


def test_divergence_and_interruption_leave_a_valid_log_with_an_event(case, tmp_path):
    s, r, tr, m, _ = case
    x = tr.x.copy()
    x[1, 150:] = np.nan     # a diverged simulation: non-finite after it stopped
    status = [tr.status[0], Status(False, 0.15, "diverged: non-finite state"), Status(False, 0.2, "interrupted")]
    bad = dataclasses.replace(tr, x=x, status=status, interrupted=True)
    out = write_run(tmp_path / "bad.mcap", s, r, bad, None)
    log = read_log(out)
    assert np.isnan(log.trajectories.x[1, 150:]).all() and np.array_equal(log.trajectories.x[1, :150], x[1, :150])
    assert log.trajectories.interrupted and log.trajectories.status == status
    stop = [e for e in log.events["vertex_01"] if e[2].startswith("stopped")]
    assert stop and stop[0][0] == pytest.approx(0.15) and "diverged" in stop[0][2] and stop[0][1] == 4
    assert any("interrupted" in e[2] for e in log.events["vertex_02"])


def test_cli_run_writes_the_log_and_inspect_lists_it(tmp_path, capsys):
    shutil.copy(QUARTER_LQR, tmp_path / "lqr.json")
    path = tmp_path / "tiny.toml"
    path.write_text(SCENARIO.replace(str(QUARTER_LQR), "lqr.json").replace("duration = 0.3", "duration = 0.05"))
    out = tmp_path / "logs" / "tiny.mcap"
    assert main(["run", str(path), "-o", str(out), "-q"]) == 0
    printed = capsys.readouterr().out
    assert f"wrote {out} (logging " in printed
    assert main(["inspect", str(out)]) == 0
    text = capsys.readouterr().out
    assert "/signals " in text and "     51 messages" in text
    assert "0.05 s" in text.splitlines()[0] and "3 simulation(s)" in text.splitlines()[0]
    assert "attachments:" in text and "tiny.toml" in text and "thesis-quarter.xml" in text
    assert "fault: actuator u derated to 50%" in text
    (head,) = [line for line in text.splitlines() if line.startswith("  suspension_sim: ")]
    assert "format=suspension_sim.log" in head and f"format_version={FORMAT_VERSION}" in head


def test_slugs():
    assert slug("nominal") == "nominal"
    assert slug("vertex 3 (M_s=2.45, K_p=1e+05)") == "vertex_03"
    assert slug("sim 0") == "sim_0"
    # the signals message's field per simulation: a protobuf name, unique
    assert simulation_fields(["nominal", "vertex_01", "0_5", "sim_0_5"]) == ["nominal", "vertex_01", "sim_0_5", "sim_0_5_1"]


def _one_line_error(args, capsys, *needles):
    assert main(args) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1, err
    assert "Traceback" not in err
    for n in needles:
        assert n in err, err
    return err


def test_bad_input_is_one_line(case, tmp_path, capsys):
    _, _, _, _, out = case
    data = out.read_bytes()
    truncated = tmp_path / "truncated.mcap"
    truncated.write_bytes(data[: len(data) // 2])
    _one_line_error(["inspect", str(truncated)], capsys, str(truncated))
    corrupt = tmp_path / "corrupt.mcap"
    flipped = bytearray(data)
    for i in range(2000, len(flipped) // 2, 997):
        flipped[i] ^= 0xFF
    corrupt.write_bytes(bytes(flipped))
    with pytest.raises(SuspensionSimError) as exc:
        read_log(corrupt)
    assert str(corrupt) in str(exc.value) and "\n" not in str(exc.value)
    foreign = tmp_path / "foreign.mcap"
    foreign.write_text("hello, not an MCAP file\n")
    _one_line_error(["inspect", str(foreign)], capsys, str(foreign), "not an MCAP file")
    _one_line_error(["inspect", str(tmp_path / "missing.mcap")], capsys, "missing.mcap", "file not found")
    other = tmp_path / "other.mcap"      # a valid MCAP, not ours
    with LogWriter(other) as w:
        w.write(w.channel("/x", "x", b""), 0, b"")
    _one_line_error(["inspect", str(other)], capsys, str(other), "not a suspension-sim log")
    old = tmp_path / "old.mcap"          # ours, from another format version
    with LogWriter(old) as w:
        w.metadata("suspension_sim", {"format": "suspension_sim.log", "format_version": "0"})
    _one_line_error(["inspect", str(old)], capsys, str(old), "format version 0")


def test_the_shipped_layout_shows_this_logs_topics(case):
    _, _, _, _, out = case
    log = read_log(out, signals=False)
    fields = set(json.loads(log.metadata["run"]["signal_fields"]))
    simulations = set(json.loads(log.metadata["run"]["signal_simulations"]))
    layout = json.loads((REPO / "layouts" / "suspension_sim.foxglove.json").read_text())
    panels = layout["configById"]
    for name, cfg in panels.items():
        if name.startswith("Plot!"):
            topics = {p["value"].split(".", 1)[0] for p in cfg["paths"]}
            assert topics <= set(log.topics), name
            paths = [p["value"].split(".", 2)[1:] for p in cfg["paths"]]   # /signals.<simulation>.<field>
            assert all(sim in simulations for sim, _ in paths), name
            assert any(f in fields for _, f in paths), name   # one line per model
    assert set(panels["3D!car"]["topics"]) == {"/sim/nominal/scene", "/sim/nominal/tf"} <= set(log.topics)
    tf = FrameTransforms.FromString(_messages(out, "/sim/nominal/tf")[0][2].data)
    assert panels["3D!car"]["followTf"] in {t.child_frame_id for t in tf.transforms}
    assert panels["RosOut!events"]["topicToRender"] in log.topics
    assert "Plot!force" in json.dumps(layout["layout"])


def test_events_name_corners_in_full(tmp_path):
    """Full car, actuator td failed, a bump high enough to lift the left wheels: every event names its corner
    as "rear right (td)", never by its initials alone."""
    text = (resources.folder("scenarios") / "full_bump_td_failed.toml").read_text()
    text = text.replace("amplitude = 0.05", "amplitude = 0.15").replace("duration = 3.0", "duration = 0.4")
    text = text.replace('path = "../controllers/', f'path = "{resources.folder("controllers")}/')
    (tmp_path / "s.toml").write_text(text)
    s = load_scenario(tmp_path / "s.toml")
    r = build_run(s)
    tr = r.simulate()
    out = write_run(tmp_path / "full.mcap", s, r, tr)
    events = [e[2] for e in read_log(out, signals=False).events["nominal"]]
    assert "fault: actuator rear right (td) fails" in events
    lifted = [e for e in events if e.startswith("lift-off:")]
    assert lifted and all(re.fullmatch(r"lift-off: wheel (front|rear) (left|right) \((de|dd|te|td)\) leaves the road", e)
                          for e in lifted), lifted
    assert not [e for e in events if re.search(r"(actuator|wheel) (de|dd|te|td)\b", e)]
