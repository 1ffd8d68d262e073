"""The 3D view of a run: Foxglove's ``FrameTransforms`` and ``SceneUpdate`` messages, protobuf-encoded.

Every message is built with Foxglove's official protobuf classes
(``foxglove-schemas-protobuf``) and carries their schema (:func:`schema`).

Per simulation ``<slug>``, every ``stride`` control ticks (>= 60 Hz):

* ``/sim/<slug>/tf``: one ``FrameTransform`` per body of the model (frame
  ``<slug>/<body>``, parent ``world``), and ``<slug>/road``, the road's frame,
  moving backwards under the car at the road's speed;
* ``/sim/<slug>/scene``: the model's boxes, cylinders and spheres locked to
  their bodies' frames (a wheel turns orange while its tyre is off the road),
  an arrow per strut (length proportional to the strut's force, green to red
  as it nears the force limit, red when saturated), and the road profile
  under each wheel as a line from 2 m behind to 4 m ahead of it.

The parts that do not change (geometry, road segments) are serialized once;
a frame's ``SceneUpdate`` is the concatenation of serialized ``SceneUpdate``
messages, which protobuf parses as one message holding every entity
(repeated fields of concatenated messages are appended).  Each frame first
deletes every entity (``SceneEntityDeletion`` ALL) and then adds the frame's.
"""
from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
from foxglove_schemas_protobuf.Color_pb2 import Color
from foxglove_schemas_protobuf.FrameTransforms_pb2 import FrameTransforms
from foxglove_schemas_protobuf.LinePrimitive_pb2 import LinePrimitive
from foxglove_schemas_protobuf.SceneEntityDeletion_pb2 import SceneEntityDeletion
from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate
from google.protobuf import descriptor_pb2

from .model import surge_qpos

SCENE_RATE = 60.0          # Hz, minimum rate of the 3D topics
BEHIND, AHEAD = 2.0, 4.0   # m of road drawn behind and ahead of each wheel
DISPLAY_SPEED = 5.0        # m/s, the road's speed in the view where the road has none
ARROW_LENGTH = 0.3         # m, the arrow of a strut at its force limit (or at twice its static load)
DEFAULT_FORCE_SCALE = 100.0   # N at ARROW_LENGTH, for a strut with neither a limit nor a static load
SEGMENT = 0.5              # m of road per pre-serialized line segment
AIRBORNE = (1.0, 0.55, 0.0, 1.0)   # rgba of a wheel off the road

_UP = (0.0, -np.sqrt(0.5), 0.0, np.sqrt(0.5))    # x, y, z, w: the arrow's +x turned to +z
_DOWN = (0.0, np.sqrt(0.5), 0.0, np.sqrt(0.5))   # +x turned to -z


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


@dataclass
class Scene:
    """The 3D view of simulation ``i`` of a run, frame by frame (see the module docstring)."""

    tf: FrameTransforms              # reused: its numbers are overwritten per frame
    bodies: list                     # (translation, rotation) of each body's transform in tf
    stamps: list
    road_translation: object
    poses: list                      # [frame][body] = [x, y, z, qw, qx, qy, qz]
    ticks: list                      # control tick of each frame
    dt: float
    speed: float                     # m/s, the road's speed in the view
    deletion: SceneUpdate
    static: bytes                    # the bodies that never change colour
    wheels: list[tuple[bytes, bytes, int]]   # (on the road, airborne, corner) of each wheel body
    airborne: list                   # [frame][corner] bool
    arrows: SceneUpdate              # reused: one entity per strut
    arrow_prims: list
    force: list                      # [frame][strut] N
    force_scale: float
    force_limit: float | None
    segments: list[tuple[float, float, bytes]]   # (first x, last x, SceneUpdate) of the road line

    def frame(self, j: int, time_ns: int) -> tuple[bytes, bytes]:
        """The ``FrameTransforms`` and ``SceneUpdate`` of frame ``j``, stamped ``time_ns``."""
        sec, nsec = divmod(time_ns, 1_000_000_000)
        for stamp in self.stamps:
            stamp.seconds, stamp.nanos = sec, nsec
        for (tr, rot), p in zip(self.bodies, self.poses[j]):   # Python floats: no numpy scalar per field
            tr.x, tr.y, tr.z, rot.w, rot.x, rot.y, rot.z = p
        shift = self.speed * self.ticks[j] * self.dt
        self.road_translation.x = -shift
        tf = self.tf.SerializeToString()
        d = self.deletion.deletions[0].timestamp
        d.seconds, d.nanos = sec, nsec
        parts = [self.deletion.SerializeToString(), self.static]
        airborne = self.airborne[j]
        parts += [air if airborne[c] else ground for ground, air, c in self.wheels]
        for prim, f in zip(self.arrow_prims, self.force[j]):
            prim.shaft_length = ARROW_LENGTH * min(abs(f) / self.force_scale, 2.0)
            o = _UP if f >= 0 else _DOWN
            prim.pose.orientation.x, prim.pose.orientation.y, prim.pose.orientation.z, prim.pose.orientation.w = o
            prim.color.r, prim.color.g, prim.color.b, prim.color.a = _force_color(f, self.force_limit)
        parts.append(self.arrows.SerializeToString())
        lo, hi = shift - BEHIND, shift + AHEAD
        parts += [data for x0, x1, data in self.segments if x1 >= lo and x0 <= hi]
        return tf, b"".join(parts)


def _force_color(f: float, limit: float | None) -> tuple[float, float, float, float]:
    """Green at no force, to red at the force limit (and red when saturated); green without a limit."""
    if not limit:
        return 0.1, 0.8, 0.2, 1.0
    r = min(abs(f) / limit, 1.0)
    if r >= 1.0 - 1e-9:
        return 1.0, 0.0, 0.0, 1.0
    return 0.1 + 0.8 * r, 0.8 * (1.0 - r) + 0.2 * r, 0.2 * (1.0 - r), 1.0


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


def build(compiled, probes, tr, i: int, sl: str, ticks: np.ndarray, poses: np.ndarray,
          road: np.ndarray, speed: float, segments: list | None = None) -> Scene:
    """The :class:`Scene` of simulation ``i`` (slug ``sl``) at ``ticks``: ``poses`` from :func:`poses`,
    ``road`` ``(samples + 1, corners)`` the road profile under each wheel at each tick of the whole run.

    A frame depends only on the run up to its tick and on the road (known before the run), so that
    :mod:`.live` can build frames while the run goes on, equal to the log's.
    """
    m = compiled.model
    bodies, names = body_names(compiled)
    frames = [f"{sl}/{n}" for n in names]
    tf = FrameTransforms()
    translations, rotations, stamps = [], [], []
    for f in frames + [f"{sl}/road"]:
        t = tf.transforms.add()
        t.parent_frame_id, t.child_frame_id = "world", f
        translations.append(t.translation)
        rotations.append(t.rotation)
        stamps.append(t.timestamp)
    road_translation = translations.pop()
    rotations.pop().w = 1.0

    deletion = SceneUpdate()
    deletion.deletions.add().type = SceneEntityDeletion.Type.ALL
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
    N = tr.command.shape[1]
    k_in = np.minimum(ticks, max(N - 1, 0))   # the last tick has no inputs: show the one before
    airborne = (tr.tyre_force[i][k_in] <= 0) if N else np.zeros((len(ticks), len(probes.tyre_actuator)), bool)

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
    force = tr.strut_force[i][k_in] if N else np.zeros((len(ticks), len(prims)))
    force = np.nan_to_num(force)
    limit = probes.force_limit
    static_load = float(np.abs(compiled.feedforward).max()) if len(compiled.feedforward) else 0.0
    scale = limit or 2.0 * static_load or DEFAULT_FORCE_SCALE   # without a limit: the static load at half length

    if segments is None:   # or those of an earlier call on the same run and road
        segments = _road_segments(compiled, road, tr.control_step, speed, sl)
    return Scene(tf=tf, bodies=list(zip(translations, rotations)), stamps=stamps,
                 road_translation=road_translation, poses=poses.tolist(), ticks=ticks.tolist(), dt=tr.control_step,
                 speed=speed, deletion=deletion, static=static.SerializeToString(), wheels=wheels,
                 airborne=airborne.tolist(), arrows=arrows, arrow_prims=prims, force=force.tolist(),
                 force_scale=scale, force_limit=limit, segments=segments)


def _strut_sides(probes) -> list[float]:
    """A lateral offset per strut for its arrow: outboard of its wheel (0.2 m beside the wheel's centre)."""
    out = []
    for a in range(len(probes.strut_actuator)):
        y = probes.wheel_y[a] if a < len(probes.wheel_y) else 0.0
        out.append(0.2 if y >= 0 else -0.2)
    return out


def _road_segments(compiled, road: np.ndarray, dt: float, speed: float, sl: str) -> list:
    """The road under each wheel as line segments in the road frame, each serialized once."""
    out = []
    if road.size == 0:
        return out
    n = road.shape[0]
    x_step = speed * dt
    stride = max(1, int(round(0.01 / x_step)))        # at most a point per cm of road
    per_segment = max(2, int(round(SEGMENT / (x_step * stride))))
    for c in range(road.shape[1]):
        base = compiled.road_base[c] if c < len(compiled.road_base) else np.zeros(3)
        idx = _keep(road[:, c], stride)
        for s0 in range(0, len(idx) - 1, per_segment):
            sel = idx[s0:s0 + per_segment + 1]     # segments share their end points
            update = SceneUpdate()
            e = update.entities.add()
            e.id = f"{sl}/road_{c}_{s0}"
            e.frame_id = f"{sl}/road"
            e.frame_locked = True
            line = e.lines.add()
            line.type = LinePrimitive.Type.LINE_STRIP
            line.thickness = 0.01
            line.scale_invariant = False
            line.pose.orientation.w = 1.0
            _rgba(line.color, (0.9, 0.9, 0.9, 1.0))
            for k in sel:
                p = line.points.add()
                p.x, p.y, p.z = float(base[0] + speed * k * dt), float(base[1]), float(base[2] + road[k, c])
            out.append((base[0] + speed * sel[0] * dt, base[0] + speed * sel[-1] * dt, update.SerializeToString()))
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


def poses(compiled, tr, i: int, ticks: np.ndarray, data: mujoco.MjData | None = None) -> np.ndarray:
    """``(len(ticks), bodies, 7)`` world position and quaternion (w, x, y, z) of each shown body,
    the road patches at the road's height; ``data``: an ``MjData`` of the model to use (it is overwritten)."""
    m = compiled.model
    bodies, _ = body_names(compiled)
    d = mujoco.MjData(m) if data is None else data
    out = np.zeros((len(ticks), len(bodies), 7))
    qpos = tr.qpos[i]
    surge = list(surge_qpos(compiled))   # a rolling car: the view rides with it, the road moving under it
    for j, k in enumerate(ticks):
        d.qpos[:] = qpos[k]
        d.qpos[surge] = 0.0
        mujoco.mj_kinematics(m, d)
        out[j, :, :3] = d.xpos[bodies]
        out[j, :, 3:] = d.xquat[bodies]
    h = road_heights(compiled, tr, i)
    for r, mocap in enumerate(compiled.road_mocap):   # road patches follow the road height
        if mocap < 0 or not len(h):
            continue
        b = int(np.flatnonzero(m.body_mocapid == mocap)[0])
        if b not in bodies:
            continue
        jb = bodies.index(b)
        out[:, jb, :3] = compiled.road_base[r]
        out[:, jb, 2] += h[ticks, r]
        out[:, jb, 3:] = [1.0, 0.0, 0.0, 0.0]
    return np.nan_to_num(out)


def road_heights(compiled, tr, i: int) -> np.ndarray:
    """``(N + 1, corners)`` the road's height under each wheel of simulation ``i`` at every tick
    (the bench's plate where the road drives a damper: its actuator state)."""
    if compiled.name == "quanser-bench":
        return tr.act[i][:, :1]
    n_in = tr.road.shape[0]
    if not n_in:
        return np.zeros((tr.qpos.shape[1], tr.road.shape[1]))
    return tr.road[np.minimum(np.arange(tr.qpos.shape[1]), n_in - 1)]
