"""Every run as one MCAP file, readable by Foxglove, and read back into arrays.

Layout of a log (``FORMAT_VERSION``):

* ``/sim/<slug>/signals`` (protobuf ``suspension_sim.Signals``, its
  FileDescriptorSet in the schema record): one packed message per control
  tick and simulation, named scalar (double) fields (plant
  states by name, ``qpos_i``/``qvel_i``/``act_i``, ``road_<corner>``,
  ``command_<a>``, ``ctrl_<a>``, ``strut_force_<a>``, ``rate_limited_<a>``,
  ``tyre_force_<c>``, ``tyre_length_<c>``, ``travel_<c>``, ``lift_off_<c>``,
  ``body_acc``; flags are 0/1).  The last tick (``t = N dt``) holds the
  states; its inputs are NaN.  Every other topic is JSON with JSON Schema.
  Foxglove's Plot panel plots ``/sim/nominal/signals.body_acc``.
* ``/sim/<slug>/tf`` (``foxglove.FrameTransforms``, a list of
  ``foxglove.FrameTransform``): every body of the model (car body, wheels,
  road patches) as frame ``<slug>/<body>``, and ``/sim/<slug>/scene``
  (``foxglove.SceneUpdate``): boxes and cylinders locked to those frames;
  both every ``stride`` ticks, at >= 60 Hz.
* ``/sim/<slug>/events`` (``foxglove.Log``): faults, saturation and
  lift-off onsets, divergence or interruption.
* Metadata ``suspension_sim`` (format version, package versions, git
  revision, seed), ``scenario``, ``run`` (labels, slugs, steps, status,
  signal layout), ``parameters/<slug>``, ``metrics``.
* Attachments: the scenario file, the controller artifact (if any), the
  nominal model's MJCF (``MjSpec.to_xml``), and a CSV road's file
  (``road/<name>.csv``), so that ``suspension-sim replay`` needs nothing else.
* A run that raised before it had trajectories leaves a log of
  :func:`write_failure`: the metadata and attachments, no simulations, and
  a ``foxglove.Log`` error on ``/run/events`` saying why (``run`` metadata
  ``failed``).

Log time is simulation time: 0 ns is t = 0 (never wall-clock time).
Messages are built after the run, off the simulation loop.
"""
from __future__ import annotations

import json
import re
import struct
import subprocess
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

import orjson   # ~3x faster than json.dumps, and formats whole numpy arrays in C

_dumps, _loads = orjson.dumps, orjson.loads

from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap.writer import CompressionType, Writer

from .errors import SuspensionSimError
from .runner import Status, Trajectories

FORMAT = "suspension_sim.log"
FORMAT_VERSION = 1
SCENE_RATE = 60.0   # Hz, minimum rate of the 3D topics

# ---------------------------------------------------------------- foxglove JSON schemas

_TIME = {"type": "object", "title": "time", "properties": {
    "sec": {"type": "integer", "minimum": 0}, "nsec": {"type": "integer", "minimum": 0, "maximum": 999999999}}}
_DURATION = {"type": "object", "title": "duration", "properties": {
    "sec": {"type": "integer"}, "nsec": {"type": "integer", "minimum": 0, "maximum": 999999999}}}
_VEC3 = {"type": "object", "title": "foxglove.Vector3", "properties": {
    "x": {"type": "number"}, "y": {"type": "number"}, "z": {"type": "number"}}}
_QUAT = {"type": "object", "title": "foxglove.Quaternion", "properties": {
    "x": {"type": "number"}, "y": {"type": "number"}, "z": {"type": "number"}, "w": {"type": "number"}}}
_POSE = {"type": "object", "title": "foxglove.Pose", "properties": {"position": _VEC3, "orientation": _QUAT}}
_COLOR = {"type": "object", "title": "foxglove.Color", "properties": {
    "r": {"type": "number"}, "g": {"type": "number"}, "b": {"type": "number"}, "a": {"type": "number"}}}
_FRAME_TRANSFORM = {
    "title": "foxglove.FrameTransform", "description": "A transform between two reference frames in 3D space",
    "type": "object", "properties": {
        "timestamp": _TIME, "parent_frame_id": {"type": "string"}, "child_frame_id": {"type": "string"},
        "translation": _VEC3, "rotation": _QUAT}}
FRAME_TRANSFORMS_SCHEMA = {
    "title": "foxglove.FrameTransforms", "description": "An array of FrameTransform messages",
    "type": "object", "properties": {"transforms": {"type": "array", "items": _FRAME_TRANSFORM}}}
_KEY_VALUE = {"type": "object", "title": "foxglove.KeyValuePair", "properties": {
    "key": {"type": "string"}, "value": {"type": "string"}}}
_CUBE = {"type": "object", "title": "foxglove.CubePrimitive", "properties": {
    "pose": _POSE, "size": _VEC3, "color": _COLOR}}
_SPHERE = {"type": "object", "title": "foxglove.SpherePrimitive", "properties": {
    "pose": _POSE, "size": _VEC3, "color": _COLOR}}
_CYLINDER = {"type": "object", "title": "foxglove.CylinderPrimitive", "properties": {
    "pose": _POSE, "size": _VEC3, "bottom_scale": {"type": "number"}, "top_scale": {"type": "number"},
    "color": _COLOR}}
_ANY_ARRAY = {"type": "array", "items": {"type": "object"}}
_ENTITY = {"type": "object", "title": "foxglove.SceneEntity", "properties": {
    "timestamp": _TIME, "frame_id": {"type": "string"}, "id": {"type": "string"}, "lifetime": _DURATION,
    "frame_locked": {"type": "boolean"}, "metadata": {"type": "array", "items": _KEY_VALUE},
    "arrows": _ANY_ARRAY, "cubes": {"type": "array", "items": _CUBE},
    "spheres": {"type": "array", "items": _SPHERE}, "cylinders": {"type": "array", "items": _CYLINDER},
    "lines": _ANY_ARRAY, "triangles": _ANY_ARRAY, "texts": _ANY_ARRAY, "models": _ANY_ARRAY}}
_DELETION = {"type": "object", "title": "foxglove.SceneEntityDeletion", "properties": {
    "timestamp": _TIME, "type": {"type": "integer", "oneOf": [
        {"title": "MATCHING_ID", "const": 0}, {"title": "ALL", "const": 1}]}, "id": {"type": "string"}}}
SCENE_UPDATE_SCHEMA = {
    "title": "foxglove.SceneUpdate", "description": "An update to the entities displayed in a 3D scene",
    "type": "object", "properties": {"deletions": {"type": "array", "items": _DELETION},
                                     "entities": {"type": "array", "items": _ENTITY}}}
LOG_SCHEMA = {
    "title": "foxglove.Log", "description": "A log message", "type": "object", "properties": {
        "timestamp": _TIME,
        "level": {"type": "integer", "oneOf": [
            {"title": "UNKNOWN", "const": 0}, {"title": "DEBUG", "const": 1}, {"title": "INFO", "const": 2},
            {"title": "WARNING", "const": 3}, {"title": "ERROR", "const": 4}, {"title": "FATAL", "const": 5}]},
        "message": {"type": "string"}, "name": {"type": "string"}, "file": {"type": "string"},
        "line": {"type": "integer", "minimum": 0}}}
INFO, WARNING, ERROR = 2, 3, 4


def _time(ns: int) -> dict:
    return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}


# ---------------------------------------------------------------- the signals: protobuf, packed by numpy
#
# A tick is a proto3 message of doubles, one field per signal, all present, in
# field-number order.  Its wire format is fixed (a tag, then 8 bytes, per field),
# so a whole simulation's ticks are one numpy structured array written with
# tobytes(): no per-message Python work but a slice.  Measured here, that is
# ~1 us per tick against ~30 us for JSON of the same 80 fields.

@dataclass(frozen=True)
class ProtobufSchema:
    name: str     # fully qualified message name
    data: bytes   # a serialized google.protobuf.FileDescriptorSet


def _varint(n: int) -> bytes:
    out = bytearray()
    while True:
        b, n = n & 0x7F, n >> 7
        out.append(b | (0x80 if n else 0))
        if not n:
            return bytes(out)


def _ld(number: int, payload: bytes) -> bytes:   # a length-delimited field
    return _varint(number << 3 | 2) + _varint(len(payload)) + payload


def _vi(number: int, value: int) -> bytes:       # a varint field
    return _varint(number << 3) + _varint(value)


SIGNALS_MESSAGE = "suspension_sim.Signals"


def signals_schema(names: list[str]) -> ProtobufSchema:
    """``FileDescriptorSet`` of ``message Signals { double <name> = <i + 1>; ... }`` (proto3)."""
    fields = b"".join(_ld(2, _ld(1, n.encode()) + _vi(3, i + 1) + _vi(4, 1) + _vi(5, 1))   # optional double
                      for i, n in enumerate(names))
    message = _ld(1, b"Signals") + fields
    file = (_ld(1, b"suspension_sim/signals.proto") + _ld(2, b"suspension_sim") + _ld(4, message)
            + _ld(12, b"proto3"))
    return ProtobufSchema(SIGNALS_MESSAGE, _ld(1, file))


def _blocks(n: int) -> list[tuple[int, int, int, np.ndarray]]:
    """The wire layout of ``n`` double fields, in blocks of equal tag length:
    ``(first field index, count, byte offset, tags (count, tag length))``.
    Fields 1-15 have 1-byte tags, 16-2047 2-byte tags."""
    if n > 2047:
        raise ValueError(f"{n} signals: at most 2047 fit this layout")
    out, at = [], 0
    for lo, hi in ((0, min(n, 15)), (15, n)):
        if hi <= lo:
            continue
        tags = np.array([list(_varint((i + 1) << 3 | 1)) for i in range(lo, hi)], np.uint8)
        out.append((lo, hi - lo, at, tags))
        at += (hi - lo) * (tags.shape[1] + 8)
    return out


def _size(n: int) -> int:
    return sum(c * (t.shape[1] + 8) for _, c, _, t in _blocks(n))


def pack_signals(a: np.ndarray) -> list[bytes]:
    """Rows of ``a`` (ticks x fields) as protobuf messages: a few strided numpy copies, then slices."""
    rows, n = a.shape
    size = _size(n)
    rec = np.empty((rows, size), np.uint8)
    for lo, count, at, tags in _blocks(n):
        block = _view(rec, at, count, tags.shape[1])
        block["k"] = tags
        block["v"] = a[:, lo:lo + count]
    data = rec.tobytes()
    return [data[j:j + size] for j in range(0, rows * size, size)]


def unpack_signals(messages: list[bytes], n: int) -> np.ndarray:
    """Inverse of :func:`pack_signals`; ValueError if a message is not in that exact layout."""
    size = _size(n)
    if any(len(m) != size for m in messages):
        raise ValueError("signals message of unexpected length")
    rows = len(messages)
    rec = np.frombuffer(b"".join(messages), np.uint8).reshape(rows, size)
    values = np.empty((rows, n))
    for lo, count, at, tags in _blocks(n):
        block = _view(rec, at, count, tags.shape[1])
        if not (block["k"] == tags).all():
            raise ValueError("signals message with unexpected field tags")
        values[:, lo:lo + count] = block["v"]
    return values


def _view(rec: np.ndarray, at: int, count: int, w: int) -> np.ndarray:
    """``(rows, count)`` records ``(tag bytes k, double v)`` at byte ``at`` of each row of ``rec``."""
    dt = np.dtype([("k", np.uint8, (w,)), ("v", "<f8")], align=False)
    return rec[:, at:at + count * dt.itemsize].view(dt)


# ---------------------------------------------------------------- the writer

class LogWriter:
    """An MCAP writer keyed by topic: schemas and channels registered once, on first use."""

    def __init__(self, path: str | Path, compression: CompressionType = CompressionType.LZ4):
        self.path = Path(path)
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._file = open(self.path, "wb")
        except OSError as exc:
            raise SuspensionSimError(f"cannot write ({exc.strerror})", file=str(self.path)) from None
        self._writer = Writer(self._file, compression=compression, chunk_size=4 << 20)
        self._writer.start(profile="", library=f"suspension_sim log v{FORMAT_VERSION}")
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, int] = {}
        self._fast = _FastPath.of(self._writer, chunk_size=4 << 20)

    def __enter__(self) -> "LogWriter":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        if self._file is not None:
            try:
                self._writer.finish()
            finally:
                self._file.close()
                self._file = None

    def channel(self, topic: str, schema: dict) -> int:
        """The channel id of ``topic`` (registered with ``schema`` the first time)."""
        cid = self._channels.get(topic)
        if cid is None:
            if isinstance(schema, ProtobufSchema):
                name, encoding, data, message_encoding = schema.name, "protobuf", schema.data, "protobuf"
            else:
                name, encoding, data, message_encoding = schema["title"], "jsonschema", _dumps(schema), "json"
            sid = self._schemas.get(name)
            if sid is None:
                sid = self._writer.register_schema(name, encoding, data)
                self._schemas[name] = sid
            cid = self._channels[topic] = self._writer.register_channel(topic, message_encoding, sid)
        return cid

    def write(self, topic_or_channel, time_ns: int, data: bytes, schema: dict | None = None) -> None:
        cid = topic_or_channel if isinstance(topic_or_channel, int) else self.channel(topic_or_channel, schema)
        if self._fast is not None:
            self._fast.add(cid, time_ns, data)
        else:
            self._writer.add_message(cid, log_time=time_ns, data=data, publish_time=time_ns)

    def metadata(self, name: str, data: dict[str, str]) -> None:
        self._writer.add_metadata(name, data)

    def attach(self, name: str, media_type: str, data: bytes) -> None:
        self._writer.add_attachment(0, 0, name, media_type, data)


class _FastPath:
    """``Writer.add_message`` in one ``struct.pack``: the same records, 3-4x less Python per message.

    ``mcap``'s writer spends ~15 us per message building a record field by
    field.  This writes the identical Message record into the writer's
    current chunk and does the same bookkeeping (statistics, message index,
    chunk finalization).  It relies on the writer's private state, so it is
    used only when that state looks as expected (mcap 1.x); otherwise
    ``add_message`` is.  Tests validate every file with mcap's own reader.
    """

    _HEAD = struct.Struct("<BQHIQQ")   # opcode, record length, channel, sequence, log time, publish time

    def __init__(self, writer: Writer, chunk_size: int):
        self.w = writer
        self.stats = writer._Writer__statistics
        self.chunk = writer._Writer__chunk_builder
        self.chunk_size = chunk_size
        self.finalize = writer._Writer__finalize_chunk

    @classmethod
    def of(cls, writer: Writer, chunk_size: int) -> "_FastPath | None":
        try:
            from mcap.records import MessageIndex, Opcode
            fast = cls(writer, chunk_size)
            cb = fast.chunk
            ok = (cb is not None and hasattr(cb, "record_writer") and hasattr(cb.record_writer, "_buffer")
                  and isinstance(cb.message_indices, dict) and hasattr(fast.stats, "channel_message_counts")
                  and int(Opcode.MESSAGE) == 5)
            cls._Index = MessageIndex
            return fast if ok else None
        except (AttributeError, ImportError):
            return None

    def add(self, cid: int, t: int, data: bytes) -> None:
        st, cb = self.stats, self.chunk
        if st.message_count == 0 or t < st.message_start_time:
            st.message_start_time = t
        if t > st.message_end_time:
            st.message_end_time = t
        st.channel_message_counts[cid] += 1
        st.message_count += 1
        if cb.num_messages == 0 or t < cb.message_start_time:
            cb.message_start_time = t
        if t > cb.message_end_time:
            cb.message_end_time = t
        index = cb.message_indices.get(cid)
        if index is None:
            index = cb.message_indices[cid] = self._Index(channel_id=cid, records=[])
        buf = cb.record_writer._buffer
        offset = buf.tell()
        index.records.append((t, offset))
        cb.num_messages += 1
        buf.write(self._HEAD.pack(5, 22 + len(data), cid, 0, t, t))
        buf.write(data)
        if offset + 31 + len(data) > self.chunk_size:
            self.finalize()


# ---------------------------------------------------------------- what goes in

def slug(label: str) -> str:
    """``"nominal"`` -> ``nominal``; ``"vertex 3 (M_s=2.45)"`` -> ``vertex_03``."""
    m = re.match(r"vertex (\d+)", label)
    if m:
        return f"vertex_{int(m.group(1)):02d}"
    s = re.sub(r"[^A-Za-z0-9]+", "_", label).strip("_").lower()
    return s or "sim"


def _c(base: str, corner: str) -> str:
    return f"{base}_{corner}" if corner else base


@dataclass(frozen=True)
class Layout:
    """Which signal field holds which column of which Trajectories array."""

    states: list[str]
    qpos: list[str]
    qvel: list[str]
    act: list[str]
    road: list[str]
    command: list[str]
    ctrl: list[str]
    strut_force: list[str]
    rate_limited: list[str]
    tyre_force: list[str]
    tyre_length: list[str]
    travel: list[str]
    lift_off: list[str]
    extra: dict = field(default_factory=dict)

    STATE_ARRAYS = ("x", "qpos", "qvel", "act")
    INPUT_ARRAYS = ("road", "command", "ctrl", "strut_force", "rate_limited", "tyre_force", "tyre_length")

    @staticmethod
    def of(compiled, probes) -> "Layout":
        m = compiled.model
        corners, acts = probes.names, compiled.actuators
        return Layout(
            states=list(compiled.states), qpos=[f"qpos_{i}" for i in range(m.nq)],
            qvel=[f"qvel_{i}" for i in range(m.nv)], act=[f"act_{i}" for i in range(m.na)],
            road=[_c("road", c) for c in corners], command=[_c("command", a) for a in acts],
            ctrl=[_c("ctrl", a) for a in acts], strut_force=[_c("strut_force", a) for a in acts],
            rate_limited=[_c("rate_limited", a) for a in acts],
            tyre_force=[_c("tyre_force", c) for c in corners], tyre_length=[_c("tyre_length", c) for c in corners],
            travel=[_c("travel", c) for c in corners], lift_off=[_c("lift_off", c) for c in corners])

    def to_json(self) -> dict:
        return {k: getattr(self, k) for k in ("states", "qpos", "qvel", "act", "road", "command", "ctrl",
                                              "strut_force", "rate_limited", "tyre_force", "tyre_length",
                                              "travel", "lift_off")}


def _versions() -> dict[str, str]:
    from importlib import metadata as md
    out = {}
    for name in ("suspension-sim", "mujoco", "numpy", "mcap"):
        try:
            out[name] = md.version(name)
        except md.PackageNotFoundError:
            out[name] = "unknown"
    return out


def git_revision() -> str:
    root = Path(__file__).resolve().parent.parent
    try:
        rev = subprocess.run(["git", "rev-parse", "HEAD"], cwd=root, capture_output=True, text=True, timeout=5)
        if rev.returncode != 0:
            return "unknown"
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=root,
                               capture_output=True, text=True, timeout=5)
        return rev.stdout.strip() + ("-dirty" if dirty.stdout.strip() else "")
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def _scene(compiled, sl: str) -> tuple[list[int], bytes]:
    """The bodies to track, and a SceneUpdate of every box/cylinder geom locked to its body's frame."""
    m = compiled.model
    bodies, entities = [], []
    for b in range(1, m.nbody):
        prims = {"cubes": [], "cylinders": [], "spheres": []}
        for g in range(m.body_geomadr[b], m.body_geomadr[b] + m.body_geomnum[b]):
            t = m.geom_type[g]
            s = m.geom_size[g]
            q = m.geom_quat[g]
            pose = {"position": dict(zip("xyz", map(float, m.geom_pos[g]))),
                    "orientation": {"x": float(q[1]), "y": float(q[2]), "z": float(q[3]), "w": float(q[0])}}
            color = dict(zip("rgba", map(float, m.geom_rgba[g])))
            if t == mujoco.mjtGeom.mjGEOM_BOX:
                prims["cubes"].append({"pose": pose, "size": dict(zip("xyz", map(float, 2 * s))), "color": color})
            elif t in (mujoco.mjtGeom.mjGEOM_CYLINDER, mujoco.mjtGeom.mjGEOM_CAPSULE):
                prims["cylinders"].append({"pose": pose, "size": {"x": 2 * float(s[0]), "y": 2 * float(s[0]),
                                                                  "z": 2 * float(s[1])},
                                           "bottom_scale": 1.0, "top_scale": 1.0, "color": color})
            elif t == mujoco.mjtGeom.mjGEOM_SPHERE:
                d = 2 * float(s[0])
                prims["spheres"].append({"pose": pose, "size": {"x": d, "y": d, "z": d}, "color": color})
        bodies.append(b)
        if any(prims.values()):
            name = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, b) or f"body{b}"
            entities.append({"timestamp": _time(0), "frame_id": f"{sl}/{name}", "id": f"{sl}/{name}",
                             "lifetime": {"sec": 0, "nsec": 0}, "frame_locked": True, "metadata": [],
                             "arrows": [], "lines": [], "triangles": [], "texts": [], "models": [], **prims})
    return bodies, _dumps({"deletions": [], "entities": entities})


def _poses(compiled, tr: Trajectories, i: int, ticks: np.ndarray, bodies: list[int]) -> np.ndarray:
    """``(len(ticks), 7 len(bodies))`` world position and quaternion (w, x, y, z) of each of ``bodies``."""
    m = compiled.model
    d = mujoco.MjData(m)
    out = np.zeros((len(ticks), len(bodies), 7))
    xpos, xquat, qpos = d.xpos, d.xquat, tr.qpos[i]
    for j, k in enumerate(ticks):
        d.qpos[:] = qpos[k]
        mujoco.mj_kinematics(m, d)
        out[j, :, :3] = xpos[bodies]
        out[j, :, 3:] = xquat[bodies]
    n_in = tr.road.shape[0]
    for r, mocap in enumerate(compiled.road_mocap):   # road patches follow the road height
        if mocap < 0 or not n_in:
            continue
        b = int(np.flatnonzero(m.body_mocapid == mocap)[0])
        if b not in bodies:
            continue
        if compiled.name == "quanser-bench":
            h = tr.act[i][ticks, 0]
        else:
            h = tr.road[np.minimum(ticks, n_in - 1), r]
        jb = bodies.index(b)
        out[:, jb, :3] = compiled.road_base[r]
        out[:, jb, 2] += h
        out[:, jb, 3:] = [1.0, 0.0, 0.0, 0.0]
    return np.nan_to_num(out).reshape(len(ticks), -1)


def _tf_template(frames: list[str]) -> tuple[bytes, list[str]]:
    """A ``foxglove.FrameTransforms`` with slots ``%(s)b``/``%(n)b`` (time) and ``%(p<j>_<c>)b`` (pose)."""
    parts = []
    for j, f in enumerate(frames):
        p = lambda c: f"%(p{j}_{c})b"
        parts.append('{"timestamp":{"sec":%(s)b,"nsec":%(n)b},"parent_frame_id":"world","child_frame_id":'
                     + json.dumps(f).replace("%", "%%")
                     + f',"translation":{{"x":{p(0)},"y":{p(1)},"z":{p(2)}}},'
                     + f'"rotation":{{"x":{p(4)},"y":{p(5)},"z":{p(6)},"w":{p(3)}}}}}')
    keys = [f"p{j}_{c}".encode() for j in range(len(frames)) for c in range(7)]   # bytes % dict: bytes keys
    return ('{"transforms":[' + ",".join(parts) + "]}").encode(), keys


def _events(scenario, tr: Trajectories, i: int, probes, actuators, dt: float) -> list[tuple[int, int, str]]:
    """``(time_ns, level, message)`` of simulation ``i``, in time order."""
    ev = []
    ns = lambda t: int(round(t * 1e9))
    for f in scenario.actuator.faults:
        what = "fails" if f.efficiency == 0 else f"derated to {f.efficiency:.0%}"
        ev.append((ns(f.time), WARNING, f"fault: actuator {f.actuator} {what}"
                   + (" (static force lost too)" if f.static else "")))
    if probes.force_limit and tr.strut_force.shape[1]:
        sat = np.abs(tr.strut_force[i]) >= probes.force_limit * (1 - 1e-9)
        for j in range(sat.shape[1]):
            for k in np.flatnonzero(sat[:, j] & ~np.r_[False, sat[:-1, j]]):
                ev.append((ns(k * dt), WARNING, f"saturation: actuator {actuators[j]} at its force limit "
                                                f"{probes.force_limit:g} N"))
    if tr.tyre_force.shape[1]:
        off = tr.tyre_force[i] <= 0
        for j in range(off.shape[1]):
            onsets = np.flatnonzero(off[:, j] & ~np.r_[False, off[:-1, j]])
            for k in onsets:
                ev.append((ns(k * dt), WARNING, f"lift-off: wheel {probes.names[j] or '(single)'} leaves the road"))
    st = tr.status[i]
    if not st.ok:
        level = INFO if st.reason == "interrupted" else ERROR
        ev.append((ns(st.stopped_at or 0.0), level, f"stopped at t = {st.stopped_at:g} s: {st.reason}"))
    ev.sort(key=lambda e: e[0])
    return ev


def write_run(path: str | Path, scenario, run, trajectories: Trajectories, metrics=None,
              compression: CompressionType = CompressionType.LZ4) -> Path:
    """Write one MCAP file holding every simulation of ``run``; return its path."""
    from .model import build_spec, probes as model_probes
    tr = trajectories
    dt = tr.control_step
    N = tr.command.shape[1]
    first = run.models[0]
    probes = [model_probes(c) for c in run.models]
    layout = Layout.of(first, probes[0])
    acts = list(first.actuators)
    slugs = _unique([slug(lab) for lab in tr.labels])
    stride = max(1, int(np.floor(1.0 / (SCENE_RATE * dt) + 1e-9)))
    ticks_ns = [int(round(k * dt * 1e9)) for k in range(N + 1)]
    p0 = probes[0]
    heave = p0.heave_dof
    travel_q = list(p0.travel_qpos)
    state_names = layout.states + layout.qpos + layout.qvel + layout.act + layout.travel
    input_names = (["body_acc"] + layout.road + layout.command + layout.ctrl + layout.strut_force
                   + layout.tyre_force + layout.tyre_length)
    flag_names = layout.lift_off + layout.rate_limited
    fields = ["t"] + state_names + input_names + flag_names
    schema = signals_schema(fields)

    with LogWriter(path, compression) as w:
        sims = []
        for i, sl in enumerate(slugs):
            travel = tr.qpos[i][:, travel_q] - tr.qpos[i][:1, travel_q]
            states = np.hstack([tr.x[i], tr.qpos[i], tr.qvel[i], tr.act[i], travel])
            acc = np.diff(tr.qvel[i][:, heave]) / dt
            inputs = np.hstack([acc[:, None], tr.road, tr.command[i], tr.ctrl[i], tr.strut_force[i],
                                tr.tyre_force[i], tr.tyre_length[i]])
            flags = np.hstack([tr.tyre_force[i] <= 0, tr.rate_limited[i]]).astype(float)
            t = np.arange(N + 1)[:, None] * dt
            nan = np.full((1, inputs.shape[1] + flags.shape[1]), np.nan)   # the last tick: states only
            rows = pack_signals(np.hstack([t, states, np.vstack([np.hstack([inputs, flags]), nan])]))
            bodies, scene = _scene(run.models[i], sl)
            names = [mujoco.mj_id2name(run.models[i].model, mujoco.mjtObj.mjOBJ_BODY, b) or f"body{b}"
                     for b in bodies]
            ticks = np.arange(0, N + 1, stride)
            poses = _poses(run.models[i], tr, i, ticks, bodies)
            tf_template, tf_keys = _tf_template([f"{sl}/{n}" for n in names])
            tf_rows = [dict(zip(tf_keys, row.split(b","))) for row in _split(poses)]
            sims.append(dict(
                sig=w.channel(f"/sim/{sl}/signals", schema), tf=w.channel(f"/sim/{sl}/tf", FRAME_TRANSFORMS_SCHEMA),
                scene_ch=w.channel(f"/sim/{sl}/scene", SCENE_UPDATE_SCHEMA),
                ev_ch=w.channel(f"/sim/{sl}/events", LOG_SCHEMA), rows=rows,
                scene=scene, tf_template=tf_template, tf_rows=tf_rows,
                events=_events(scenario, tr, i, probes[i], acts, dt), next_event=0))
        frame = 0
        for k in range(N + 1):
            tk = ticks_ns[k]
            for s in sims:
                w.write(s["sig"], tk, s["rows"][k])
            if k % stride == 0:
                stamp = {b"s": b"%d" % (tk // 1_000_000_000), b"n": b"%d" % (tk % 1_000_000_000)}
                for s in sims:
                    row = s["tf_rows"][frame]
                    row.update(stamp)
                    w.write(s["tf"], tk, s["tf_template"] % row)
                    w.write(s["scene_ch"], tk, s["scene"])
                frame += 1
            for s in sims:   # events up to the next tick
                ev = s["events"]
                limit = ticks_ns[k + 1] if k < N else None
                while s["next_event"] < len(ev) and (limit is None or ev[s["next_event"]][0] < limit):
                    t_ns, level, msg = ev[s["next_event"]]
                    t_ns = min(max(t_ns, 0), ticks_ns[-1])
                    w.write(s["ev_ch"], t_ns, _dumps({"timestamp": _time(t_ns), "level": level, "message": msg,
                                                      "name": "suspension_sim", "file": "", "line": 0}))
                    s["next_event"] += 1
        _write_records(w, scenario, run, tr, slugs, layout, metrics, fields)
    return Path(path)


def write_failure(path: str | Path, scenario, reason: str, run=None) -> Path:
    """A valid MCAP for a run that failed before its trajectories existed: metadata, attachments
    (scenario, and the controller artifact and model if ``run`` was built) and one ``foxglove.Log``
    error event on ``/run/events`` saying why; no signals.  :func:`read_log` reads it (no simulations,
    ``Log.failure`` set)."""
    with LogWriter(path) as w:
        w.write(w.channel("/run/events", LOG_SCHEMA), 0,
                _dumps({"timestamp": _time(0), "level": ERROR, "message": f"run failed: {reason}",
                        "name": "suspension_sim", "file": "", "line": 0}))
        w.metadata("suspension_sim", {"format": FORMAT, "format_version": str(FORMAT_VERSION),
                                      "git_revision": git_revision(), "seed": str(scenario.loop.seed),
                                      **{f"version.{k}": v for k, v in _versions().items()}})
        source = _scenario_text(scenario)
        w.metadata("scenario", {"name": scenario.name, "file": scenario.file or "",
                                "description": scenario.description, "model": scenario.model, "source": source})
        empty = {k: [] for k in Layout.__dataclass_fields__ if k != "extra"}
        w.metadata("run", {"labels": "[]", "slugs": "[]", "control_step": repr(scenario.loop.control_step),
                           "physics_step": repr(scenario.physics.timestep), "samples": "0", "status": "[]",
                           "interrupted": "false", "layout": json.dumps(empty), "signal_fields": '["t"]',
                           "failed": reason})
        w.attach(Path(scenario.file).name if scenario.file else f"{scenario.name}.toml", "application/toml",
                 source.encode())
        if run is not None and run.artifact is not None:
            w.attach(f"{run.artifact.name}.json", "application/json",
                     (json.dumps(run.artifact.to_json(), indent=1) + "\n").encode())
    return Path(path)


def _split(a: np.ndarray) -> list[bytes]:
    """The rows of 2-D ``a`` as JSON number lists without brackets (``b"1.5,null,2e-07"``)."""
    if a.shape[0] == 0:
        return []
    text = orjson.dumps(np.ascontiguousarray(a, dtype=np.float64), option=orjson.OPT_SERIALIZE_NUMPY)
    return text[2:-2].split(b"],[")


def _unique(slugs: list[str]) -> list[str]:
    seen: dict[str, int] = {}
    out = []
    for s in slugs:
        n = seen.get(s, 0)
        seen[s] = n + 1
        out.append(s if n == 0 else f"{s}_{n}")
    return out


def _write_records(w: LogWriter, scenario, run, tr: Trajectories, slugs, layout: Layout, metrics, fields) -> None:
    from .model import build_spec
    first = run.models[0]
    w.metadata("suspension_sim", {"format": FORMAT, "format_version": str(FORMAT_VERSION),
                                  "git_revision": git_revision(), "seed": str(scenario.loop.seed),
                                  "engine": tr.engine,   # replay uses the same one, for bit-identity
                                  **{f"version.{k}": v for k, v in _versions().items()}})
    source = _scenario_text(scenario)
    w.metadata("scenario", {"name": scenario.name, "file": scenario.file or "", "description": scenario.description,
                            "model": scenario.model, "source": source})
    w.metadata("run", {
        "labels": json.dumps(tr.labels), "slugs": json.dumps(slugs), "control_step": repr(tr.control_step),
        "physics_step": repr(tr.physics_step), "samples": str(tr.command.shape[1]),
        "status": json.dumps([{"ok": s.ok, "stopped_at": s.stopped_at, "reason": s.reason} for s in tr.status]),
        "interrupted": json.dumps(bool(tr.interrupted)), "layout": json.dumps(layout.to_json()),
        "signal_fields": json.dumps(fields),
        "controller": run.controller.name, "road": json.dumps(run.road.describe(), default=str)})
    for sl, params in zip(slugs, tr.parameters):
        w.metadata(f"parameters/{sl}", {k: repr(float(v)) if isinstance(v, (int, float)) else str(v)
                                       for k, v in params.items()})
    if metrics:
        w.metadata("metrics", {sl: json.dumps(m.to_json()) for sl, m in zip(slugs, metrics)})
    w.attach(Path(scenario.file).name if scenario.file else f"{scenario.name}.toml", "application/toml",
             source.encode())
    if run.artifact is not None:
        w.attach(f"{run.artifact.name}.json", "application/json",
                 (json.dumps(run.artifact.to_json(), indent=1) + "\n").encode())
    xml = build_spec(first.name, first.values, first.options).to_xml()
    w.attach(f"{first.name}.xml", "application/xml", xml.encode())
    _attach_road(w, run.road)


def road_attachment_name(path: str) -> str:
    """The attachment name of a CSV road file (replay reads the road from it)."""
    return f"road/{Path(path).name}"


def _attach_road(w: LogWriter, road) -> None:
    """A CSV road: the file itself, so that the log replays without it."""
    desc = road.describe()
    if desc.get("kind") == "csv" and desc.get("path"):
        try:
            data = Path(desc["path"]).read_bytes()
        except OSError:
            return
        w.attach(road_attachment_name(desc["path"]), "text/csv", data)


def _scenario_text(scenario) -> str:
    if scenario.file:
        try:
            return Path(scenario.file).read_text()
        except OSError:
            pass
    return json.dumps(scenario.source, indent=1, default=str)


# ---------------------------------------------------------------- reading

@dataclass
class Log:
    """A log read back: the trajectories, metadata records, attachments and events."""

    trajectories: Trajectories
    slugs: list[str]
    metadata: dict[str, dict[str, str]]
    attachments: dict[str, bytes]
    events: dict[str, list[tuple[float, int, str]]]
    topics: dict[str, int]          # message count per topic
    duration: float                 # s, last log time

    @property
    def failure(self) -> str | None:
        """Why the run failed before it had trajectories (a log of :func:`write_failure`), else None."""
        return self.metadata.get("run", {}).get("failed")

    @property
    def metrics(self) -> dict[str, dict]:
        return {k: json.loads(v) for k, v in self.metadata.get("metrics", {}).items()}


def read_log(path: str | Path, signals: bool = True) -> Log:
    """Read a log written by :func:`write_run`; any bad input is a one-line :class:`SuspensionSimError`."""
    path = Path(path)
    if not path.is_file():
        raise SuspensionSimError("file not found", file=str(path))
    try:
        return _read(path, signals)
    except SuspensionSimError:
        raise
    except (McapError, struct.error, EOFError, OSError, ValueError, KeyError, TypeError, IndexError,
            AttributeError, AssertionError, RuntimeError) as exc:   # RuntimeError: lz4 on a corrupt chunk
        what = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise SuspensionSimError(f"not a readable MCAP log ({what[:200]})", file=str(path)) from None


def _read(path: Path, signals: bool) -> Log:
    with open(path, "rb") as f:
        magic = f.read(8)
        if magic != b"\x89MCAP0\r\n":
            raise SuspensionSimError("not an MCAP file (bad magic)", file=str(path))
        f.seek(0)
        reader = make_reader(f, validate_crcs=True)
        summary = reader.get_summary()
        if summary is None:
            raise SuspensionSimError("MCAP file has no summary (truncated or unfinished)", file=str(path))
        meta = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
        head = meta.get("suspension_sim")
        if head is None or head.get("format") != FORMAT:
            raise SuspensionSimError("not a suspension-sim log (no suspension_sim metadata)", file=str(path))
        version = head.get("format_version")
        if version != str(FORMAT_VERSION):
            raise SuspensionSimError(f"log format version {version}, this suspension-sim reads version "
                                     f"{FORMAT_VERSION}", file=str(path))
        attachments = {a.name: bytes(a.data) for a in reader.iter_attachments()}
        topics = {}
        stats = summary.statistics
        for cid, ch in summary.channels.items():
            topics[ch.topic] = int(stats.channel_message_counts.get(cid, 0)) if stats else 0
        duration = (stats.message_end_time / 1e9) if stats and stats.message_count else 0.0
        run = meta["run"]
        slugs = json.loads(run["slugs"])
        labels = json.loads(run["labels"])
        layout = json.loads(run["layout"])
        N = int(run["samples"])
        dt = float(run["control_step"])
        index = {sl: i for i, sl in enumerate(slugs)}
        events: dict[str, list] = {sl: [] for sl in slugs}
        for _, ch, msg in reader.iter_messages(topics=[f"/sim/{sl}/events" for sl in slugs]):
            e = _loads(msg.data)
            events[ch.topic.split("/")[2]].append((msg.log_time / 1e9, int(e["level"]), e["message"]))
        if "/run/events" in topics:
            events["run"] = [(msg.log_time / 1e9, int(_loads(msg.data)["level"]), _loads(msg.data)["message"])
                             for _, _, msg in reader.iter_messages(topics=["/run/events"])]
        nsim = len(slugs)
        arrays = _empty(layout, nsim, N)
        if signals:
            fields = json.loads(run["signal_fields"])
            col = {n: j for j, n in enumerate(fields)}
            per_sim: list[dict[int, bytes]] = [{} for _ in slugs]
            for _, ch, msg in reader.iter_messages(topics=[f"/sim/{sl}/signals" for sl in slugs]):
                per_sim[index[ch.topic.split("/")[2]]][int(round(msg.log_time / 1e9 / dt))] = msg.data
            for i, msgs in enumerate(per_sim):
                if sorted(msgs) != list(range(N + 1)):
                    raise SuspensionSimError(f"simulation {slugs[i]}: {len(msgs)} signal messages, "
                                             f"expected {N + 1}", file=str(path))
                a = unpack_signals([msgs[k] for k in range(N + 1)], len(fields))
                for name, key in (("x", "states"), ("qpos", "qpos"), ("qvel", "qvel"), ("act", "act")):
                    arrays[name][i] = a[:, [col[n] for n in layout[key]]]
                for name in ("command", "ctrl", "strut_force", "rate_limited", "tyre_force", "tyre_length"):
                    arrays[name][i] = a[:N, [col[n] for n in layout[name]]]
                if i == 0:
                    arrays["road"][:] = a[:N, [col[n] for n in layout["road"]]]
        status = [Status(s["ok"], s["stopped_at"], s["reason"]) for s in json.loads(run["status"])]
        parameters = [{k: float(v) for k, v in meta.get(f"parameters/{sl}", {}).items()} for sl in slugs]
        tr = Trajectories(labels=labels, parameters=parameters, physics_step=float(run["physics_step"]),
                          control_step=dt, t=np.arange(N + 1) * dt, status=status,
                          interrupted=json.loads(run["interrupted"]), **arrays)
        tr.rate_limited = tr.rate_limited.astype(bool)
        return Log(tr, slugs, meta, attachments, events, topics, duration)


def _empty(layout: dict, nsim: int, N: int) -> dict[str, np.ndarray]:
    out = {"x": np.full((nsim, N + 1, len(layout["states"])), np.nan),
           "qpos": np.full((nsim, N + 1, len(layout["qpos"])), np.nan),
           "qvel": np.full((nsim, N + 1, len(layout["qvel"])), np.nan),
           "act": np.full((nsim, N + 1, len(layout["act"])), np.nan),
           "road": np.full((N, len(layout["road"])), np.nan)}
    for k in ("command", "ctrl", "strut_force", "rate_limited", "tyre_force", "tyre_length"):
        out[k] = np.full((nsim, N, len(layout[k])), np.nan)
    return out
