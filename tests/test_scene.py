"""The 3D view's messages built by numpy (scene.copies) decode to what protobuf itself serializes,
and a recording's one-loop writer (Recording.send) logs exactly its batches, in order."""
from __future__ import annotations

import numpy as np
import pytest
from foxglove_schemas_protobuf.FrameTransforms_pb2 import FrameTransforms

from scenario_files import lift_off
from suspension_sim import scene
from suspension_sim.log import record
from suspension_sim.scenario import load_scenario, run


def _two_transforms():
    tf = FrameTransforms()
    for child in ("a/body", "a/road"):
        t = tf.transforms.add()
        t.parent_frame_id, t.child_frame_id = "world", child

    def make(v, time_ns):
        sec, nsec = divmod(time_ns, 1_000_000_000)
        for t, (x, y, w) in zip(tf.transforms, (v[:3], v[3:6])):
            t.timestamp.seconds, t.timestamp.nanos = sec, nsec
            t.translation.x, t.translation.y, t.rotation.w = x, y, w
        return tf.SerializeToString()

    return make


def test_copies_decode_as_protobufs_own_messages():
    make = _two_transforms()
    rng = np.random.default_rng(1)
    values = rng.standard_normal((40, 6))
    values[::3, 1] = 0.0          # zeros: proto3 omits them, the copies write them
    values[5] = -0.0
    values[7, 2] = np.nan
    # every timestamp length: t = 0, whole seconds, 1-5 byte nanoseconds, many seconds
    times = [0, 1_000_000_000, 1, 200, 20_000, 3_000_000, 999_999_999, 15_016_000_000, 200 * 10 ** 9 + 7]
    times = (times * 5)[:40]
    got = scene.copies(make, values, times, stamps=2)
    for j, data in enumerate(got):
        mine, ref = FrameTransforms.FromString(data), FrameTransforms.FromString(make(values[j].tolist(), times[j]))
        if np.isnan(values[j]).any():   # NaN != NaN: compare the bits
            a = [(t.translation.x, t.translation.y, t.rotation.w) for t in mine.transforms]
            b = [(t.translation.x, t.translation.y, t.rotation.w) for t in ref.transforms]
            assert np.array_equal(np.array(a), np.array(b), equal_nan=True)
            assert [t.timestamp for t in mine.transforms] == [t.timestamp for t in ref.transforms]
        else:
            assert mine == ref, j
        for t in mine.transforms:
            assert t.timestamp.seconds * 10 ** 9 + t.timestamp.nanos == times[j]
    # the same rows in another call (the live view's chunks) give the same bytes
    assert scene.copies(make, values[10:17], times[10:17], stamps=2) == got[10:17]


def test_timestamps_are_protobufs_own():
    from google.protobuf.timestamp_pb2 import Timestamp
    for t in [0, 1, 127, 128, 999_999_999, 10 ** 9, 15 * 10 ** 9 + 16_000_000, 2 ** 40 + 3, 300 * 10 ** 9]:
        sec, nsec = divmod(t, 10 ** 9)
        assert scene._timestamp(t) == Timestamp(seconds=sec, nanos=nsec).SerializeToString(), t


def test_timestamps_at_once_are_each_ones_own():
    rng = np.random.default_rng(3)
    times = [0, 1, 127, 128, 16_383, 16_384, 999_999_999, 10 ** 9, 10 ** 9 + 1, 15 * 10 ** 9 + 16_000_000,
             2 ** 40 + 3, 300 * 10 ** 9, 2 ** 62 + 5, 2 ** 63 - 1]
    times += rng.integers(0, 2 ** 63 - 1, 200).tolist() + rng.integers(0, 10 ** 11, 200).tolist()
    rows, lengths = scene._timestamps(times)
    for t, row, n in zip(times, rows, lengths.tolist()):
        assert row[:n].tobytes() == scene._timestamp(t) and not row[n:].any(), t


def test_copies_fall_back_to_protobuf_where_a_template_is_ambiguous():
    tf = FrameTransforms()
    t = tf.transforms.add()

    def make(v, _):   # one double written twice: its place is not unique
        t.translation.x = t.translation.y = v[0]
        return tf.SerializeToString()

    values = np.array([[1.5], [0.0], [-2.0]])
    got = scene.copies(make, values, [0, 0, 0], stamps=0)
    assert got == [make([v], 0) for v in values[:, 0].tolist()]


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    path = tmp_path_factory.mktemp("scene") / "s.toml"
    path.write_text(lift_off("scene test", fault_time=0.05, duration=0.1, seed=2))
    s = load_scenario(path)
    r, tr = run(s)
    return record(s, r, tr)


def test_send_logs_every_batch_in_order(recording):
    sent = []
    logs = [lambda data, log_time, i=i: sent.append((i, log_time, data)) for i in range(len(recording.topics))]
    recording.send(logs)
    assert sent == [m for _, batch in recording.batches() for m in batch]
    kinds = {recording.topics[i].topic.rsplit("/", 1)[1] for i, _, _ in sent}
    assert kinds == {"signals", "tf", "scene", "events"}


def test_poses_on_one_shared_data_are_those_on_a_data_of_each_model(tmp_path):
    """The simulations (vertices) share an MjData per size signature (scene.data_for, as mujoco.rollout
    shares one): each one's poses equal those computed on an MjData of its own model."""
    path = tmp_path / "s.toml"
    path.write_text(lift_off("poses test", fault_time=0.05, duration=0.1, seed=2))
    s = load_scenario(path)
    r, tr = run(s)
    assert len(r.models) > 1 and len({c.model.signature for c in r.models}) == 1
    ticks = np.arange(0, tr.qpos.shape[1], 7)
    shared: dict = {}
    for i, c in reversed(list(enumerate(r.models))):   # the data left by another model each time
        mine = scene.poses(c, tr, i, ticks, scene.data_for(c.model, shared))
        assert np.array_equal(mine, scene.poses(c, tr, i, ticks)), i
    assert len(shared) == 1
