"""The 3D view of a run: Foxglove's ``FrameTransforms`` and ``SceneUpdate`` messages, protobuf-encoded.

Every message is built with Foxglove's official protobuf classes
(``foxglove-schemas-protobuf``) and carries their schema (:func:`schema`).

Per simulation ``<slug>``, every ``stride`` control ticks (>= 30 Hz, :data:`SCENE_RATE`):

* ``/sim/<slug>/tf``: one ``FrameTransform`` per body of the model (frame
  ``<slug>/<body>``, parent ``world``), and ``<slug>/road``, the road's frame,
  moving backwards under the car at the road's speed;
* ``/sim/<slug>/scene``: the model's boxes, cylinders and spheres locked to
  their bodies' frames (a wheel turns orange while its tyre is off the road),
  an arrow per strut (length proportional to the strut's force, green to red
  as it nears the force limit, red when saturated), and the road profile
  under each wheel as a line from 2 m behind to 4 m ahead of it.

The parts that do not change (geometry, road line segments) are serialized
once (the road's points once per road, for every simulation on it); a
frame's ``SceneUpdate`` is the concatenation of serialized ``SceneUpdate``
messages, which protobuf parses as one message holding every entity
(repeated fields of concatenated messages are appended).  Each frame first
deletes every entity (``SceneEntityDeletion`` ALL) and then adds the frame's.

The parts that do change (poses, the road's shift, the arrows, the
timestamps) differ from frame to frame only in doubles and a timestamp:
:func:`copies` serializes one template per timestamp length with protobuf
and writes every frame's numbers into copies of it with numpy, instead of
setting some 60 fields per frame through protobuf's Python API.  What every
simulation of a run shares (the frames' timestamps and deletions,
:func:`frames_at`) is built once, and the poses of every simulation are
computed on one ``MjData`` per model size signature (:func:`data_for`).

The rate, >= 30 Hz (not 60 since format 3): Foxglove's 3D panel places a
frame-locked entity by its frame's transform at the time shown, interpolated
between the two transforms around it (``CoordinateFrame.Interpolate`` in its
3D renderer: linear in position, spherical in rotation), so the bodies move
smoothly between frames; the arrows' lengths and colours and the wheels'
colour change at that rate.  Half the frames halve the 3D view's share of
the log's cost (``benchmarks/log_overhead.py``); the signals keep every tick.
"""
from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass

import mujoco
import numpy as np
from foxglove_schemas_protobuf.FrameTransforms_pb2 import FrameTransforms
from foxglove_schemas_protobuf.LinePrimitive_pb2 import LinePrimitive
from foxglove_schemas_protobuf.SceneEntityDeletion_pb2 import SceneEntityDeletion
from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate
from google.protobuf import descriptor_pb2

from .model import surge_qpos

SCENE_RATE = 30.0          # Hz, minimum rate of the 3D topics (Foxglove interpolates the transforms between)
BEHIND, AHEAD = 2.0, 4.0   # m of road drawn behind and ahead of each wheel
DISPLAY_SPEED = 5.0        # m/s, the road's speed in the view where the road has none
ARROW_LENGTH = 0.3         # m, the arrow of a strut at its force limit (or at twice its static load)
DEFAULT_FORCE_SCALE = 100.0   # N at ARROW_LENGTH, for a strut with neither a limit nor a static load
SEGMENT = 0.5              # m of road per pre-serialized line segment
AIRBORNE = (1.0, 0.55, 0.0, 1.0)   # rgba of a wheel off the road

_UP = (0.0, -np.sqrt(0.5), 0.0, np.sqrt(0.5))    # x, y, z, w: the arrow's +x turned to +z
_DOWN = (0.0, np.sqrt(0.5), 0.0, np.sqrt(0.5))   # +x turned to -z


@functools.cache   # a class's descriptors do not change
def schema(message_class) -> bytes:
    """The serialized ``FileDescriptorSet`` of a protobuf message class, with its dependencies."""
    fds = descriptor_pb2.FileDescriptorSet()
    seen: set[str] = set()

    def add(fd) -> None:
        if fd.name in seen:
            return
        seen.add(fd.name)
        for dep in fd.dependencies:
            add(dep)
        fd.CopyToProto(fds.file.add())

    add(message_class.DESCRIPTOR.file)
    return fds.SerializeToString()


# ---------------------------------------------------------------- many frames of one message, by numpy

def _timestamp(time_ns: int) -> bytes:
    """A serialized ``google.protobuf.Timestamp`` (``seconds`` = 1, ``nanos`` = 2, varints, zeros left
    out as protobuf does: tests/test_scene.py holds it to protobuf's own; ~20x faster than it)."""
    sec, nsec = divmod(time_ns, 1_000_000_000)
    return (bytes([0x08, *varint(sec)]) if sec else b"") + (bytes([0x10, *varint(nsec)]) if nsec else b"")


def _varints(values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """:func:`varint` of every value (non-negative, < 2**63) at once: ``(values, 10)`` bytes, left
    aligned, and the length of each."""
    parts = values.astype(np.uint64)[:, None] >> (np.arange(10, dtype=np.uint64) * np.uint64(7))
    more = (parts >> np.uint64(7)) != 0   # another byte follows (once False, False for the rest)
    return (parts & np.uint64(0x7F)).astype(np.uint8) | (more * 0x80).astype(np.uint8), 1 + more.sum(axis=1)


def _timestamps(times_ns) -> tuple[np.ndarray, np.ndarray]:
    """:func:`_timestamp` of every time at once: ``(times, 22)`` bytes, left aligned, and the length of
    each (tests/test_scene.py holds them to :func:`_timestamp`)."""
    sec, nsec = np.divmod(np.asarray(times_ns, np.int64), 1_000_000_000)
    rows = len(sec)
    (sb, sl), (nb, nl) = _varints(sec), _varints(nsec)
    first = np.zeros((rows, 11), np.uint8)   # key 0x08 and the seconds, or nothing where they are 0
    first[:, 0], first[:, 1:] = 0x08, sb
    second = np.zeros((rows, 11), np.uint8)
    second[:, 0], second[:, 1:] = 0x10, nb
    la = np.where(sec != 0, sl + 1, 0)
    lb = np.where(nsec != 0, nl + 1, 0)
    col = np.arange(22)[None, :]
    in_first = col < la[:, None]
    out = np.where(in_first, np.take_along_axis(first, np.minimum(col, 10), axis=1),
                   np.take_along_axis(second, np.clip(col - la[:, None], 0, 10), axis=1))
    out[col >= (la + lb)[:, None]] = 0
    return out, la + lb


def varint(value: int) -> list[int]:
    """``value``'s protobuf base-128 varint bytes (the log's signal messages use it too)."""
    out = []
    while True:
        b, value = value & 0x7F, value >> 7
        out.append(b | (0x80 if value else 0))
        if not value:
            return out


@functools.cache
def _canonical_time(length: int) -> int:
    """A fixed time (ns) whose serialized Timestamp has ``length`` bytes: the template of that length
    is then the same whichever frames a call holds (the live view's chunks build the log's bytes)."""
    for sec in (0, 1, 200, 20_000, 3_000_000):
        for nsec in (0, 1, 200, 20_000, 3_000_000, 300_000_000):
            t = sec * 1_000_000_000 + nsec
            if len(_timestamp(t)) == length:
                return t
    raise ValueError(f"no timestamp of {length} bytes")


@functools.cache
def _sentinels(n: int) -> np.ndarray:
    """``n`` distinct nonzero doubles with random-looking bytes, in [2, 4): found again in a template."""
    mantissa = np.random.default_rng(2026).integers(1, 1 << 52, n, dtype=np.uint64)
    out = (np.uint64(0x4000000000000000) | mantissa).view(np.float64)
    out.flags.writeable = False
    return out


def _find_all(data: bytes, part: bytes) -> list[int]:
    out, at = [], data.find(part)
    while at >= 0:
        out.append(at)
        at = data.find(part, at + len(part))
    return out


def copies(make: Callable[[list[float], int], bytes], values: np.ndarray, times_ns: list[int],
           stamps: int, stamp_key: int = 0x0A, templates: dict | None = None,
           stamped: tuple[np.ndarray, np.ndarray] | None = None) -> list[bytes]:
    """``make(values[j], times_ns[j])`` for every row ``j``, where ``make`` serializes a protobuf message
    whose doubles are its first argument and which holds its time as ``stamps`` Timestamp fields of
    key byte ``stamp_key`` (field 1, length-delimited).

    Per length of the serialized Timestamp, ``make`` runs once on distinct nonzero sentinel doubles (so
    that every double is on the wire) and a fixed time; each frame is a copy of that template with its
    doubles and timestamp written at the places where the sentinels and the time were found.  A double
    that is 0 is thus written explicitly (proto3 would omit it): the message decodes the same.  Where
    the template's places are ambiguous, the frames of that length are ``make``'s own output.
    ``templates``: a dict kept between calls with the same ``make`` (the live view's chunks), holding
    the templates and their places.  ``stamped``: :func:`_timestamps` of ``times_ns``, if known.
    """
    rows, n = values.shape
    out: list[bytes] = [b""] * rows
    if not rows:
        return out
    if not stamps:
        stamp, lengths = np.zeros((rows, 0), np.uint8), np.zeros(rows, int)
    else:
        stamp, lengths = _timestamps(times_ns) if stamped is None else stamped
    groups = {int(n): np.flatnonzero(lengths == n) for n in np.unique(lengths)}
    sentinel = _sentinels(n)
    raw = np.ascontiguousarray(values, dtype="<f8").view(np.uint8).reshape(rows, n * 8)
    for length, js in groups.items():
        t0 = _canonical_time(length) if stamps else 0
        known = None if templates is None else templates.get(length)
        if known is None:
            template = make(sentinel.tolist(), t0)
            places = _places(template, sentinel, _timestamp(t0) if stamps and length else b"", stamps, stamp_key)
            if templates is not None:
                templates[length] = template, places
        else:
            template, places = known
        if places is None:
            for j in js.tolist():
                out[j] = make(values[j].tolist(), times_ns[j])
            continue
        doubles, stamp_at = places
        a = np.tile(np.frombuffer(template, np.uint8), (len(js), 1))
        a[:, doubles] = raw[js]
        if len(stamp_at):
            a[:, stamp_at] = np.tile(stamp[js, :length], (1, len(stamp_at) // length))
        for j, row in zip(js.tolist(), a):
            out[j] = row.tobytes()
    return out


def _places(template: bytes, sentinel: np.ndarray, stamp: bytes, stamps: int, key: int):
    """The byte indices of the sentinel doubles (8 each, in order) and of the timestamps (``stamps``
    times ``len(stamp)``) in ``template``: each double found exactly once, none overlapping; or None."""
    doubles = _doubles_at(template, sentinel)
    if doubles is None:
        return None
    stamp_at = [p + 2 for p in _find_all(template, bytes([key, len(stamp)]) + stamp)] if stamp else []
    if stamp and len(stamp_at) != stamps:
        return None
    spans = sorted([(at, at + 8) for at in doubles] + [(at, at + len(stamp)) for at in stamp_at])
    if any(start < end for (_, end), (start, _) in zip(spans, spans[1:])):   # two overlap
        return None
    d = (np.asarray(doubles, int)[:, None] + np.arange(8)).ravel()
    s = (np.asarray(stamp_at, int)[:, None] + np.arange(len(stamp))).ravel()
    return d, s


def _doubles_at(template: bytes, sentinel: np.ndarray) -> list[int] | None:
    """Where each of the ``sentinel`` doubles starts in ``template``, each found exactly once (at any
    byte offset), or None."""
    out = []
    find = template.find
    for key in _words(sentinel.tobytes()):
        at = find(key)
        if at < 0 or find(key, at + 1) >= 0:
            return None
        out.append(at)
    return out


def _words(data: bytes) -> tuple[bytes, ...]:
    """``data`` cut into 8-byte words."""
    return tuple(data[i:i + 8] for i in range(0, len(data), 8))


# ---------------------------------------------------------------- the scene of one simulation

@dataclass
class Scene:
    """The 3D view of simulation ``i`` of a run at the given ticks (see the module docstring)."""

    tf: list[bytes]          # serialized FrameTransforms per frame
    scene: list[bytes]       # serialized SceneUpdate per frame
    lines: list              # the road line (:func:`road_lines`), for another simulation on the same road

    def frame(self, j: int) -> tuple[bytes, bytes]:
        """The ``FrameTransforms`` and ``SceneUpdate`` of frame ``j``."""
        return self.tf[j], self.scene[j]


def _force_colors(f: np.ndarray, limit: float | None) -> np.ndarray:
    """rgba per force: green at no force, to red at the force limit (red when saturated); green without
    a limit."""
    out = np.empty(f.shape + (4,))
    if not limit:
        out[:] = (0.1, 0.8, 0.2, 1.0)
        return out
    r = np.minimum(np.abs(f) / limit, 1.0)
    out[..., 0] = 0.1 + 0.8 * r
    out[..., 1] = 0.8 * (1.0 - r) + 0.2 * r
    out[..., 2] = 0.2 * (1.0 - r)
    out[..., 3] = 1.0
    out[r >= 1.0 - 1e-9] = (1.0, 0.0, 0.0, 1.0)
    return out


_BOX, _SPHERE = int(mujoco.mjtGeom.mjGEOM_BOX), int(mujoco.mjtGeom.mjGEOM_SPHERE)
_CYLINDERS = (int(mujoco.mjtGeom.mjGEOM_CYLINDER), int(mujoco.mjtGeom.mjGEOM_CAPSULE))


def _rgba(color, rgba) -> None:
    color.r, color.g, color.b, color.a = (float(v) for v in rgba)


def _geometry(update: SceneUpdate, m: mujoco.MjModel, b: int, frame: str, rgba=None) -> bool:
    """Add body ``b``'s boxes, cylinders (and capsules) and spheres as one entity; False if it has none."""
    e = update.entities.add()
    e.frame_id = e.id = frame
    e.frame_locked = True
    for g in range(m.body_geomadr[b], m.body_geomadr[b] + m.body_geomnum[b]):
        if m.geom_group[g] >= 3:   # collision geoms (a contact tyre's sphere), hidden as in MuJoCo's viewer
            continue
        t, s, q, pos = int(m.geom_type[g]), m.geom_size[g], m.geom_quat[g], m.geom_pos[g]
        if t == _BOX:
            prim = e.cubes.add()
            prim.size.x, prim.size.y, prim.size.z = (2 * float(v) for v in s)
        elif t in _CYLINDERS:
            prim = e.cylinders.add()
            prim.size.x = prim.size.y = 2 * float(s[0])
            prim.size.z = 2 * float(s[1])
            prim.bottom_scale = prim.top_scale = 1.0
        elif t == _SPHERE:
            prim = e.spheres.add()
            prim.size.x = prim.size.y = prim.size.z = 2 * float(s[0])
        else:
            continue
        prim.pose.position.x, prim.pose.position.y, prim.pose.position.z = (float(v) for v in pos)
        o = prim.pose.orientation
        o.w, o.x, o.y, o.z = (float(v) for v in q)
        _rgba(prim.color, m.geom_rgba[g] if rgba is None else (*rgba[:3], m.geom_rgba[g][3]))
    if not (e.cubes or e.cylinders or e.spheres):
        del update.entities[-1]
        return False
    return True


def _actuated_body(m: mujoco.MjModel, a: int) -> int:
    """The body an actuator acts on (its joint's, or its site's), -1 if neither (or no actuator)."""
    if a < 0:
        return -1
    trn, target = int(m.actuator_trntype[a]), m.actuator_trnid[a, 0]
    if trn == int(mujoco.mjtTrn.mjTRN_JOINT):
        return int(m.jnt_bodyid[target])
    if trn == int(mujoco.mjtTrn.mjTRN_SITE):
        return int(m.site_bodyid[target])
    return -1


def _tyre_bodies(m: mujoco.MjModel, probes) -> list[int]:
    """Each corner's wheel body: its tyre actuator's (point tyre), or its tyre geom's (contact tyre,
    geom ``tyre`` or ``tyre_<corner>``); -1 where there is neither."""
    out = []
    for a, corner in zip(probes.tyre_actuator, probes.names):
        b = _actuated_body(m, a)
        if b < 0:
            g = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, f"tyre_{corner}" if corner else "tyre")
            b = int(m.geom_bodyid[g]) if g >= 0 else -1
        out.append(b)
    return out


def body_names(compiled) -> tuple[list[int], list[str]]:
    """The bodies shown (every body but the world) and their names."""
    m = compiled.model
    bodies = list(range(1, m.nbody))
    return bodies, [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, b) or f"body{b}" for b in bodies]


def road_speed(road) -> float:
    """The road's speed (m/s) where it has one, else :data:`DISPLAY_SPEED`."""
    v = road.describe().get("speed")
    try:
        v = float(v)
    except (TypeError, ValueError):
        return DISPLAY_SPEED
    return v if v > 0 else DISPLAY_SPEED


@dataclass
class FrameTimes:
    """What the frames at given log times share across simulations: their serialized timestamps
    (:func:`_timestamps`) and their ``SceneUpdate`` deleting every entity."""

    stamped: tuple[np.ndarray, np.ndarray]
    deletions: list[bytes]


def frames_at(times_ns: list[int], templates: dict | None = None) -> FrameTimes:
    """The :class:`FrameTimes` of frames at ``times_ns``; ``templates``: a dict kept between calls (the
    live view's chunks)."""
    stamped = _timestamps(times_ns)
    deletions = copies(_deletion_maker(), np.zeros((len(times_ns), 0)), times_ns, stamps=1,
                       templates=templates, stamped=stamped)
    return FrameTimes(stamped, deletions)


def build(compiled, probes, tr, i: int, sl: str, ticks: np.ndarray, times_ns: list[int], poses: np.ndarray,
          road: np.ndarray, speed: float, lines: list | None = None, cache: dict | None = None,
          shared: FrameTimes | None = None) -> Scene:
    """The :class:`Scene` of simulation ``i`` (slug ``sl``) at ``ticks`` (log times ``times_ns``):
    ``poses`` from :func:`poses`, ``road`` ``(samples + 1, corners)`` the road profile under each
    wheel at each tick of the whole run; ``lines``: :func:`road_lines` of this road, if known;
    ``cache``: a dict kept between calls on one simulation (the live view's chunks) for what does not
    change (geometry, road entities, templates); ``shared``: :func:`frames_at` of ``times_ns``, if
    known (the same for every simulation of a run).

    A frame depends only on the run up to its tick and on the road (known before the run), so that
    :mod:`.live` can build frames while the run goes on, equal to the log's.
    """
    cache = {} if cache is None else cache
    if "names" not in cache:
        cache["names"] = body_names(compiled)
    bodies, names = cache["names"]
    frames = [f"{sl}/{n}" for n in names]
    if lines is None:
        lines = road_lines(compiled, road, tr.control_step, speed)
    shift = speed * ticks * tr.control_step
    values = np.hstack([poses.reshape(len(ticks), len(bodies) * 7), -shift[:, None]])
    if shared is None:
        shared = frames_at(times_ns, cache.setdefault("deletion", {}))
    if "tf make" not in cache:   # the messages' makers: built once, run once per template
        cache["tf make"] = _transforms_maker(frames, f"{sl}/road")
        cache["arrows make"] = _arrows_maker(compiled, probes, sl, bodies, names)
    make, stamps = cache["tf make"]
    tf = copies(make, values, times_ns, stamps=stamps, templates=cache.setdefault("tf", {}), stamped=shared.stamped)
    N = tr.command.shape[1]
    k_in = np.minimum(ticks, max(N - 1, 0))   # the last tick has no inputs: show the one before
    airborne = (tr.tyre_force[i][k_in] <= 0) if N else np.zeros((len(ticks), len(probes.tyre_actuator)), bool)
    if "bodies" not in cache:
        cache["bodies"] = _geometries(compiled, probes, bodies, frames)
    bodies_part = _bodies(*cache["bodies"], airborne)
    force = np.nan_to_num(tr.strut_force[i][k_in] if N else np.zeros((len(ticks), len(probes.strut_actuator))))
    arrows = _arrows(compiled, probes, cache["arrows make"], force, cache.setdefault("arrows", {}))
    if "road" not in cache:
        cache["road"] = road_entities(lines, sl)
    road_part = _road_windows(cache["road"], shift)
    scene = [b"".join(parts) for parts in zip(shared.deletions, bodies_part, arrows, road_part)]
    return Scene(tf=tf, scene=scene, lines=lines)


def _transforms_maker(frames: list[str], road_frame: str) -> tuple[Callable[[list[float], int], bytes], int]:
    """The maker (for :func:`copies`) of a ``FrameTransforms`` from a row of values (each body's x, y, z,
    qw, qx, qy, qz, then the road frame's x): every body's frame, then the road's, children of
    ``world``; and its number of timestamps."""
    tf = FrameTransforms()
    stamps, fields = [], []
    for f in frames + [road_frame]:
        t = tf.transforms.add()
        t.parent_frame_id, t.child_frame_id = "world", f
        stamps.append(t.timestamp)
        fields.append((t.translation, t.rotation))
    road_translation, road_rotation = fields.pop()
    road_rotation.w = 1.0
    nb = len(frames)

    def make(v: list[float], time_ns: int) -> bytes:
        sec, nsec = divmod(time_ns, 1_000_000_000)
        for s in stamps:
            s.seconds, s.nanos = sec, nsec
        for b, (tr, rot) in enumerate(fields):
            tr.x, tr.y, tr.z, rot.w, rot.x, rot.y, rot.z = v[7 * b:7 * b + 7]
        road_translation.x = v[7 * nb]
        return tf.SerializeToString()

    return make, len(stamps)


def _deletion_maker() -> Callable[[list[float], int], bytes]:
    """The maker of a ``SceneUpdate`` deleting every entity (``SceneEntityDeletion`` ALL) at its time."""
    deletion = SceneUpdate()
    deletion.deletions.add().type = SceneEntityDeletion.Type.ALL
    stamp = deletion.deletions[0].timestamp

    def make(_, time_ns: int) -> bytes:
        stamp.seconds, stamp.nanos = divmod(time_ns, 1_000_000_000)
        return deletion.SerializeToString()

    return make


def _geometries(compiled, probes, bodies: list[int], frames: list[str]) -> tuple[bytes, list]:
    """The bodies' geometry: the serialized ``SceneUpdate`` of those that never change colour, and per
    wheel ``(on the road, airborne, corner)``."""
    m = compiled.model
    tyre_bodies = {b: c for c, b in enumerate(_tyre_bodies(m, probes)) if b >= 0}
    static = SceneUpdate()
    wheels = []
    for b, f in zip(bodies, frames):
        if b in tyre_bodies:
            ground, air = SceneUpdate(), SceneUpdate()
            if _geometry(ground, m, b, f):
                _geometry(air, m, b, f, AIRBORNE)
                wheels.append((ground.SerializeToString(), air.SerializeToString(), tyre_bodies[b]))
        else:
            _geometry(static, m, b, f)
    return static.SerializeToString(), wheels


def _bodies(static_part: bytes, wheels: list, airborne: np.ndarray) -> list[bytes]:
    """Per frame, the bodies' geometry (:func:`_geometries`): a wheel orange where ``airborne`` (frames x
    corners) says so."""
    out, seen = [], {}
    for row in airborne.tolist():
        key = tuple(row)
        part = seen.get(key)
        if part is None:
            part = seen[key] = static_part + b"".join(air if row[c] else ground for ground, air, c in wheels)
        out.append(part)
    return out


def _arrows_maker(compiled, probes, sl: str, bodies: list[int], names: list[str]) -> Callable[[list[float], int], bytes]:
    """The maker of the struts' arrows (a ``SceneUpdate``) from a row of 9 values per strut (shaft
    length, orientation x, y, z, w, colour r, g, b, a)."""
    m = compiled.model
    arrows = SceneUpdate()
    prims = []
    for a, (ctrl, y) in enumerate(zip(probes.strut_actuator, _strut_sides(probes))):
        b = _actuated_body(m, ctrl)
        e = arrows.entities.add()
        e.id = f"{sl}/strut_force_{compiled.actuators[a]}"
        e.frame_id = f"{sl}/{names[bodies.index(b)]}" if b in bodies else "world"
        e.frame_locked = True
        prim = e.arrows.add()
        prim.pose.position.y = y
        prim.shaft_diameter, prim.head_length, prim.head_diameter = 0.02, 0.04, 0.05
        prims.append(prim)

    def make(v: list[float], _) -> bytes:
        for a, prim in enumerate(prims):
            o, c = prim.pose.orientation, prim.color
            prim.shaft_length, o.x, o.y, o.z, o.w, c.r, c.g, c.b, c.a = v[9 * a:9 * a + 9]
        return arrows.SerializeToString()

    return make


def _arrows(compiled, probes, make, force: np.ndarray, templates: dict) -> list[bytes]:
    """Per frame, an arrow per strut (``make``: :func:`_arrows_maker`): length by ``force`` (frames x
    struts), up for a positive force, coloured by :func:`_force_colors`."""
    limit = probes.force_limit
    static_load = float(np.abs(compiled.feedforward).max()) if len(compiled.feedforward) else 0.0
    scale = limit or 2.0 * static_load or DEFAULT_FORCE_SCALE   # without a limit: the static load at half length
    rows, struts = force.shape
    values = np.empty((rows, struts, 9))
    values[:, :, 0] = ARROW_LENGTH * np.minimum(np.abs(force) / scale, 2.0)
    values[:, :, 1:5] = np.where((force >= 0)[:, :, None], _UP, _DOWN)
    values[:, :, 5:] = _force_colors(force, limit)
    return copies(make, values.reshape(rows, 9 * struts), [0] * rows, stamps=0, templates=templates)


def _strut_sides(probes) -> list[float]:
    """A lateral offset per strut for its arrow: outboard of its wheel (0.2 m beside the wheel's centre)."""
    out = []
    for a in range(len(probes.strut_actuator)):
        y = probes.wheel_y[a] if a < len(probes.wheel_y) else 0.0
        out.append(0.2 if y >= 0 else -0.2)
    return out


def road_lines(compiled, road: np.ndarray, dt: float, speed: float) -> list[tuple[str, float, float, bytes]]:
    """The road under each wheel as line segments in the road frame: ``(name, first x, last x,
    serialized LinePrimitive)``, the same for every simulation on this road."""
    out = []
    if road.size == 0:
        return out
    x_step = speed * dt
    stride = max(1, int(round(0.01 / x_step)))        # at most a point per cm of road
    per_segment = max(2, int(round(SEGMENT / (x_step * stride))))
    for c in range(road.shape[1]):
        base = compiled.road_base[c] if c < len(compiled.road_base) else np.zeros(3)
        idx = _keep(road[:, c], stride)
        for s0 in range(0, len(idx) - 1, per_segment):
            sel = idx[s0:s0 + per_segment + 1]     # segments share their end points
            line = LinePrimitive(type=LinePrimitive.Type.LINE_STRIP, thickness=0.01, scale_invariant=False)
            line.pose.orientation.w = 1.0
            _rgba(line.color, (0.9, 0.9, 0.9, 1.0))
            y = float(base[1])
            add = line.points.add
            for x, z in zip((base[0] + speed * sel * dt).tolist(), (base[2] + road[sel, c]).tolist()):
                add(x=x, y=y, z=z)
            out.append((f"road_{c}_{s0}", base[0] + speed * sel[0] * dt, base[0] + speed * sel[-1] * dt,
                        line.SerializeToString()))
    return out


def road_entities(lines: list, sl: str) -> list[tuple[float, float, bytes]]:
    """:func:`road_lines` as simulation ``sl``'s entities (in its road frame): ``(first x, last x,
    serialized SceneUpdate)``."""
    out = []
    for name, x0, x1, line in lines:
        update = SceneUpdate()
        e = update.entities.add()
        e.id = f"{sl}/{name}"
        e.frame_id = f"{sl}/road"
        e.frame_locked = True
        e.lines.add().MergeFromString(line)
        out.append((x0, x1, update.SerializeToString()))
    return out


def _road_windows(entities: list, shift: np.ndarray) -> list[bytes]:
    """Per frame, the road segments from ``BEHIND`` behind to ``AHEAD`` ahead of the wheels, the road
    frame moved by ``shift``."""
    if not entities:
        return [b""] * len(shift)
    x0 = np.array([e[0] for e in entities])
    x1 = np.array([e[1] for e in entities])
    shown = (x1[None, :] >= (shift - BEHIND)[:, None]) & (x0[None, :] <= (shift + AHEAD)[:, None])
    out, seen = [], {}
    for row, key in zip(shown, np.packbits(shown, axis=1)):
        key = key.tobytes()
        part = seen.get(key)
        if part is None:
            part = seen[key] = b"".join(data for (_, _, data), s in zip(entities, row) if s)
        out.append(part)
    return out


def _keep(h: np.ndarray, stride: int) -> np.ndarray:
    """Ticks of ``h`` to draw: every ``stride``-th, less those on a straight line between their
    neighbours (a flat road or a ramp is two points), plus every tick where the road jumps."""
    keep = np.zeros(len(h), bool)
    keep[::stride] = keep[-1] = True
    jumps = np.flatnonzero(np.abs(np.diff(h)) > 1e-3)
    keep[jumps] = keep[jumps + 1] = True
    idx = np.flatnonzero(keep)
    if len(idx) <= 2:
        return idx
    v = h[idx]
    bend = np.abs(v[:-2] - 2 * v[1:-1] + v[2:]) > 1e-9 * (1 + np.abs(v[1:-1]))
    return np.r_[idx[0], idx[1:-1][bend], idx[-1]]


def data_for(m: mujoco.MjModel, datas: dict) -> mujoco.MjData:
    """An ``MjData`` for ``m``, reset to ``m``'s defaults: one per size signature (``MjModel.signature``)
    in ``datas``, shared by models of equal sizes as ``mujoco.rollout`` shares them (the vertices of a
    run differ in values only; a new ``MjData`` allocates the model's whole arena, ~1.5 ms)."""
    d = datas.get(m.signature)
    if d is None:
        d = datas[m.signature] = mujoco.MjData(m)
    else:
        mujoco.mj_resetData(m, d)   # this model's mocap poses, qpos0...
    return d


def poses(compiled, tr, i: int, ticks: np.ndarray, data: mujoco.MjData | None = None,
          bodies: list[int] | None = None) -> np.ndarray:
    """``(len(ticks), bodies, 7)`` world position and quaternion (w, x, y, z) of each shown body,
    the road patches at the road's height; ``data``: an ``MjData`` of the model (or one of its size
    signature, reset to it: :func:`data_for`) to use (it is overwritten);
    ``bodies``: :func:`body_names`' bodies, if known."""
    m = compiled.model
    if bodies is None:
        bodies, _ = body_names(compiled)   # every body but the world: 1..nbody - 1
    d = mujoco.MjData(m) if data is None else data
    qpos = tr.qpos[i][ticks]   # a copy
    qpos[:, list(surge_qpos(compiled))] = 0.0   # a rolling car: the view rides with it, the road moving under it
    pos, quat = np.empty((len(ticks), m.nbody, 3)), np.empty((len(ticks), m.nbody, 4))
    xpos, xquat, kinematics, q = d.xpos, d.xquat, mujoco.mj_kinematics, d.qpos
    for j, row in enumerate(qpos):   # every body's pose per frame, sliced once after
        q[:] = row
        kinematics(m, d)
        pos[j] = xpos
        quat[j] = xquat
    out = np.concatenate([pos[:, bodies], quat[:, bodies]], axis=2)
    h = road_heights_at(compiled, tr, i, ticks)
    for r, mocap in enumerate(compiled.road_mocap):   # road patches follow the road height
        if mocap < 0:
            continue
        b = int(np.flatnonzero(m.body_mocapid == mocap)[0])
        if b not in bodies:
            continue
        jb = bodies.index(b)
        out[:, jb, :3] = compiled.road_base[r]
        out[:, jb, 2] += h[:, r]
        out[:, jb, 3:] = [1.0, 0.0, 0.0, 0.0]
    return np.nan_to_num(out)


def road_heights(compiled, tr, i: int) -> np.ndarray:
    """``(N + 1, corners)`` the road's height under each wheel of simulation ``i`` at every tick
    (the bench's plate where the road drives a damper: its actuator state)."""
    return road_heights_at(compiled, tr, i, np.arange(tr.qpos.shape[1]))


def road_heights_at(compiled, tr, i: int, ticks: np.ndarray) -> np.ndarray:
    """:func:`road_heights` at ``ticks`` only, ``(len(ticks), corners)``."""
    if compiled.name == "quanser-bench":
        return tr.act[i][ticks, :1]
    n_in = tr.road.shape[0]
    if not n_in:
        return np.zeros((len(ticks), tr.road.shape[1]))
    return tr.road[np.minimum(ticks, n_in - 1)]
