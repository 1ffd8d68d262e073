"""The road under a contact tyre, for the loop: what moves between physics steps, and what is read.

The point tyre takes the road height as a ctrl, which the loop holds over
each control step.  The contact tiers (:data:`~suspension_sim.model.TYRES`)
have a road surface on a mocap body instead, which a :class:`RoadDrive`
moves and whose contact forces it reads (the ``tyre_force_<c>`` and
``wheel_height_<c>`` sensors of each ``*_contact.xml``/``*_ring.xml``):

``contact``, thesis models
    The mocap road is put at the road height of control sample ``k`` once
    per control step and held: exactly the point tyre's held ctrl, so the
    two tiers see the same input.
``contact``, bench
    The road height is the integrator's state, a ramp within the control
    step (the road velocity is the ctrl), so the plate is put at the
    height of the middle of each physics step (:func:`~suspension_sim.model.step`'s rule).
``ring``
    The road is a heightfield per corner moving under the car at the car's
    speed: each corner's strip holds that wheel's own road, ``h_i(t)`` laid
    out at ``x = s0 + v t``, so the wheel centre passes over exactly the
    point tier's heights; each physics step the strip is put where the
    wheel is at the middle of the step.
``ring`` with ``rolling`` (:attr:`~suspension_sim.model.PhysicsOptions.rolling`)
    The same strips stay still in the world, each placed once so that its
    wheel starts over road position ``s0``; the car rolls forward at ``v``
    on its ``surge`` slide, so the wheel is over ``s0 + v t`` (to the car's
    measured speed deviation), and the contact sees the ring's real sliding
    velocity: friction and wheel spin.  Nothing moves between physics
    steps, so a control step is one ``nstep`` call.

The recorded tyre force is the contact sensor's (0 when airborne); the
tyre length is the wheel centre's height (as the point tyre's actuator
length), except on the ring, where it is the road height less the tread
spring's compression, so that ``road - length`` is the spring's deflection.
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace

import mujoco
import numpy as np

from .errors import SuspensionSimError
from .model import LAYOUTS, CompiledModel, PhysicsOptions, _n, road_columns, set_road_profile, wheel_masses

# MuJoCo computes sensors at the start of a step (RK4's later stages skip them), but a point tyre's
# actuator force is the one of RK4's last stage, an estimate of the end state: the contact sensors are read
# at the end state, after one mj_forward, so the two tiers record their tyre at (nearly) one instant
SENSOR_STAGE = int(mujoco.mjtStage.mjSTAGE_ACC)
RING_LEAD = 2.0   # m of road behind the wheel at t = 0 and ahead of it at the end of a run


def road_speed(road, physics: PhysicsOptions) -> float:
    """The car's speed over a ring tier's road (m/s): the road's own, else ``[physics] speed``."""
    own = getattr(road, "speed", None)
    if own is not None and physics.speed is not None and abs(own - physics.speed) > 1e-12 * own:
        raise SuspensionSimError(f"{physics.speed:g} m/s differs from the road's speed, {own:g} m/s",
                                 key="physics.speed")
    speed = own if own is not None else physics.speed
    if speed is None:
        raise SuspensionSimError(f"the ring tyre rolls over the road: give the car's speed (m/s); "
                                 f"the {road.describe()['kind']!r} road has none", key="physics.speed")
    return float(speed)


def run_physics(physics: PhysicsOptions, road, duration: float) -> PhysicsOptions:
    """``physics`` for a run of ``duration`` s on ``road``: the ring's heightfield long enough for it."""
    if physics.tyre != "ring":
        return physics
    speed = road_speed(road, physics)
    length = speed * duration + 2 * RING_LEAD
    return replace(physics, road_length=physics.road_grid * np.ceil(length / physics.road_grid),
                   speed=speed if physics.rolling else physics.speed)


@dataclass(frozen=True)
class RoadDrive:
    """How the loop moves the road surfaces of one batch and reads its tyres (see the module docstring).

    Attributes
    ----------
    tier : str
    mocap : tuple of int
        Mocap id of each corner's road.
    base : ndarray
        ``(nsim, n_corners, 3)``: their positions at zero road (contact) or at road position 0 (ring),
        in each simulation (a contact road sits at its model's static deflection).
    heights : ndarray
        ``(N + 1, n_corners)`` road heights at the control samples.
    ramp : bool
        The bench: the height ramps within a control step.
    speed, start : float
        Ring: the car's speed (m/s) and the road position under the wheels at t = 0 (m).
    rolling : bool
        Ring: the strips stay still and the car rolls over them.
    fields : tuple of int
        Ring: each corner's heightfield.
    profile : ndarray
        Ring: ``(n_columns, n_corners)``, each corner's road at its heightfield's columns.
    floor : ndarray
        Ring: each corner's lowest road height, or 0 (its heightfield's bottom; its road body
        is lowered by as much).
    force, length, acc, tread : ndarray of int
        sensordata addresses of each corner's contact force (z), wheel height (z), wheel
        acceleration (z; contact tier) and tread compression (ring); empty where the tier has none.
    virtual : ndarray
        ``(nsim, n_corners)``: ``d M_w`` (kg), the contact tier's virtual mass share (see :meth:`read`).
    """

    tier: str
    mocap: tuple[int, ...]
    base: np.ndarray
    heights: np.ndarray
    ramp: bool
    speed: float
    start: float
    force: np.ndarray
    length: np.ndarray
    acc: np.ndarray
    tread: np.ndarray
    virtual: np.ndarray
    rolling: bool = False
    fields: tuple[int, ...] = ()
    profile: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    floor: np.ndarray = field(default_factory=lambda: np.zeros(0))

    @property
    def per_physics_step(self) -> bool:
        """Whether the road moves between the physics steps of a control step (bench, ring under a still car)."""
        return self.ramp or self.tier == "ring" and not self.rolling

    def lay(self, models: list[CompiledModel]) -> None:
        """Ring: write each corner's road into its heightfield in every model (before the batch copies them)."""
        for cm in models:
            for j, f in enumerate(self.fields):
                set_road_profile(cm, road_columns(cm, f), self.profile[:, j], float(self.floor[j]), f)

    def place(self, mocap_pos: np.ndarray, k: int, fraction: float, dt: float) -> None:
        """Put every simulation's roads where they are ``fraction`` of the way through control step ``k``."""
        if self.tier == "ring":
            s = self.start if self.rolling else self.start + self.speed * (k + fraction) * dt
            mocap_pos[:, self.mocap, 0] = self.base[:, :, 0] - s
            mocap_pos[:, self.mocap, 2] = self.base[:, :, 2] + self.floor
            return
        w = self.heights[k]
        if self.ramp:
            w = w + fraction * (self.heights[k + 1] - w)
        mocap_pos[:, self.mocap, 2] = self.base[:, :, 2] + w

    def advance(self, batch, mocap_pos: np.ndarray, k: int, nsub: int, dt: float, ids) -> None:
        """Control step ``k``: ``nsub`` physics steps with the roads moving as they should.

        Then ``mj_forward`` at the new state (:data:`SENSOR_STAGE`), with a moving road put where it is at
        the end of the step, for the sensors; it leaves the trajectory bit for bit as it was (the next
        step puts the road back mid-step; ``tests/test_tyres.py``).
        """
        if not self.per_physics_step:
            self.place(mocap_pos, k, 0.0, dt)
            batch.step(ids=ids, nstep=nsub, stage=SENSOR_STAGE)
            return
        for j in range(nsub):
            self.place(mocap_pos, k, (j + 0.5) / nsub, dt)
            batch.step(ids=ids, nstep=1)
        self.place(mocap_pos, k, 1.0, dt)
        batch.forward(ids=ids, stage=SENSOR_STAGE)

    def read(self, sensordata: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
        """``(tyre force, tyre length)``, ``(nsim, n_corners)`` each, at the end of control step ``k``.

        A contact tyre with impedance ``d`` carries the spring-damper's force on a wheel of mass ``(1 -
        d) M_w`` (:func:`~suspension_sim.model.build_spec`); the point tyre's force on the wheel of mass
        ``M_w`` is that plus ``d M_w (z'' + g)``, the accelerometer's reading, which is added while
        the tyre touches (an airborne tyre's force stays exactly 0).
        """
        force = -sensordata[:, self.force]      # the sensor gives the tyre's force on the road
        if self.tier == "ring":
            return force, self.heights[k] - sensordata[:, self.tread]
        touching = force > 0                    # exactly 0 when airborne, and so it stays
        return np.where(touching, force + self.virtual * sensordata[:, self.acc], 0.0), sensordata[:, self.length]


def drive(models: list[CompiledModel], heights: np.ndarray, road=None) -> RoadDrive | None:
    """The :class:`RoadDrive` of a batch of ``models`` (one model, several values) over ``heights``;
    None on the point tier.

    ``road`` (the scenario's road) is needed on the ring tier, whose speed and heightfield come from it.
    """
    first = models[0]
    tier = first.options.tyre
    if tier == "point":
        return None
    m = first.model
    names = lambda base: [_n(base, c) for c in LAYOUTS[first.name].corners]
    adr = lambda n, axis: int(m.sensor_adr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SENSOR, n)]) + axis
    speed = start = 0.0
    acc = tread = np.zeros(0, int)
    virtual = np.zeros((len(models), 0))
    ring = {}
    if tier == "ring":
        if road is None:
            raise SuspensionSimError("the ring tyre needs the scenario's road to lay its heightfield", key="road")
        speed = road_speed(road, first.options)
        fields = tuple(mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_HFIELD, n) for n in names("road"))
        start = float(road_columns(first, fields[0])[0]) + RING_LEAD
        tread = np.array([adr(n, 0) for n in names("tread")])
        t = (road_columns(first, fields[0]) - start) / speed   # every corner's strip has the same columns
        profile = np.asarray(road.heights(t), float)
        ring = dict(fields=fields, profile=profile, floor=np.minimum(profile.min(axis=0), 0.0))
    else:
        acc = np.array([adr(n, 2) for n in names("wheel_acc")])
        virtual = np.array([[cm.model.pair_solimp[cm.model.pair(n).id, 0] * wheel_masses(cm.name, cm.values)[c]
                             for n, c in zip(names("tyre"), LAYOUTS[first.name].corners)] for cm in models])
    heights = np.asarray(heights, float)
    if m.na:   # the bench's road integrator starts at 0 and integrates the height increments
        heights = heights - heights[0]
    return RoadDrive(tier=tier, mocap=tuple(first.road_mocap), base=np.array([cm.road_base for cm in models], float),
                     heights=heights, ramp=first.model.na > 0, speed=speed, start=start,
                     force=np.array([adr(n, 2) for n in names("tyre_force")]),
                     length=np.array([adr(n, 2) for n in names("wheel_height")]), acc=acc, tread=tread,
                     virtual=virtual, rolling=first.options.rolling, **ring)
