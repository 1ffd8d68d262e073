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
    wheel is at the middle of the step (all of a control step's positions
    in one ``mujoco.batch.Batch.rollout`` call, which sets them in C; the
    compiled loop sets them itself, from :meth:`RoadDrive.compiled_road`).  A
    run's strips hold only a window of the road (``road_window``: the cells
    a ring can touch in a control step, :func:`ring_windows`), re-laid every
    control step (:meth:`RoadDrive.relay`): MuJoCo collides a ring with every
    cell under it, and those collisions were most of the tier's cost.
``ring`` with ``rolling`` (:attr:`~suspension_sim.model.PhysicsOptions.rolling`)
    The same strips stay still in the world, each placed once so that its
    wheel starts over road position ``s0``; the car rolls forward at ``v``
    on its ``surge`` slide, so the wheel is over ``s0 + v t`` (to the car's
    measured speed deviation), and the contact sees the ring's real sliding
    velocity: friction and wheel spin.  Nothing moves between physics
    steps, so a control step is one ``nstep`` call.  Each strip is a
    window too: once per control step its heightfield gets the cells the
    ring can touch within that step (over the car's track, at every RK4
    stage) and its mocap body moves, by whole cells, to hold them where
    the whole road would have them; the road surface in the world is the
    whole road's, to rounding.

The recorded tyre force is the contact sensor's (0 when airborne); the
tyre length is the wheel centre's height (as the point tyre's actuator
length), except on the ring, where it is the road height less the tread
spring's compression, so that ``road - length`` is the spring's deflection.
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace

import math

import mujoco
import numpy as np
from numpy.lib.stride_tricks import sliding_window_view

from . import budget
from .errors import SuspensionSimError
from .model import (LAYOUTS, RING_DAMPING, RING_ON_PLATE, RING_STIFFNESS, CompiledModel, PhysicsOptions, _n,
                    model_file, road_length_columns, set_road_profile, tyre_stiffness as stiffness, wheel_masses)

# MuJoCo computes sensors at the start of a step (RK4's later stages skip them), but a point tyre's
# actuator force is the one of RK4's last stage, an estimate of the end state: the contact sensors are read
# at the end state, after one mj_forward, so the two tiers record their tyre at (nearly) one instant
SENSOR_STAGE = int(mujoco.mjtStage.mjSTAGE_ACC)
RING_LEAD = 2.0   # m of road behind the wheel at t = 0 and ahead of it at the end of a run
MOCAP_SPEC = int(mujoco.mjtState.mjSTATE_MOCAP_POS)
# m: a ring's window holds every vertex within this of the highest point a rigid ring there rests on: 5 mm
# of sink into the road (its static sink is 0.1-0.2 mm; 5 mm is 78 kN on one contact at 100 K_p) and 1 mm
# for a cell's interior, which may stand above its vertices by up to grid^2 max(curvature) / 8
RING_DEPTH = 6e-3
# m: how far a rolling car's x may stray from v t, or a batch's cars from one another, for the window sized
# before the run to hold the cells they touch: the longitudinal impulse over the surge slide's armature
# (measured 3e-4 m over 10 s of the full car on an ISO class C road at 20 m/s, its speed falling by 5e-6 m/s
# each second); past it a window may need more columns than it has, a one-line error (RoadDrive.relay)
ROLLING_STRAY = 1e-3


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


def run_physics(physics: PhysicsOptions, road, duration: float, model: str | None = None,
                control_step: float | None = None) -> PhysicsOptions:
    """``physics`` for a run of ``duration`` s of ``model`` on ``road``: the ring's road long enough for it
    (the bench's ring has none: its road is a plate), and, given the ``control_step``, its heightfield a
    window of that road as long as the cells the rings can touch within a control step (:func:`ring_windows`)."""
    if physics.tyre != "ring" or model == "quanser-bench":
        return physics
    speed = road_speed(road, physics)
    length = speed * duration + 2 * RING_LEAD
    check_road_size(length, physics.road_grid, len(LAYOUTS[model].corners) if model else 4, speed, duration)
    physics = replace(physics, road_length=physics.road_grid * np.ceil(length / physics.road_grid),
                      speed=speed if physics.rolling else physics.speed)
    if control_step is None or model is None:
        return physics
    columns, start, speed, profile = ring_road(physics, road)
    nsub, steps = round(control_step / physics.timestep), int(round(duration / control_step))
    if physics.rolling:
        span = RollingLattice.of(columns, profile, ring_radius(model), start, speed, control_step, nsub, steps).track
    else:
        span, _ = ring_windows(columns, profile, ring_radius(model), start,
                               track_positions(start, speed, control_step, nsub, np.arange(steps)))
    width = int(np.max(span[:, 1] - span[:, 0])) + 1 if len(span) else len(columns)
    return replace(physics, road_window=physics.road_grid * (width - 1))


#: MuJoCo's heightfield sizes are C ints
HFIELD_MAX_COLUMNS = 2**31 - 1


def check_road_size(length: float, grid: float, corners: int, speed: float, duration: float) -> None:
    """The ring's road (``length`` m at ``grid`` m per column, per corner) within :mod:`.budget`'s limit and
    MuJoCo's, before any of it is built: it grows with the speed and the duration."""
    columns = length / grid + 1
    cap = budget.limit()
    if not (columns * corners <= cap and columns <= HFIELD_MAX_COLUMNS):   # also catches nan
        limit = (f"past MuJoCo's limit of {HFIELD_MAX_COLUMNS} columns" if columns * corners <= cap else
                 f"past the limit of {cap:.3g} values; raise it with {budget.OPTION} N (or {budget.ENVIRONMENT})")
        raise SuspensionSimError(f"the ring tyre's road would be {columns:.3g} heightfield columns x {corners} "
                                 f"corner(s) ({speed:g} m/s for {duration:g} s at a {grid:g} m grid), {limit}",
                                 key="physics.road_grid")


def ring_radius(model: str) -> float:
    """The radius (m) of ``model``'s ring (its ``*_ring.xml``; the same at every corner)."""
    spec = mujoco.MjSpec.from_file(str(model_file(model, "ring", scene=False)))
    return float(spec.geom(_n("tyre", LAYOUTS[model].corners[0])).size[0])


def ring_contacts(physics: PhysicsOptions, road, duration: float, model: str) -> int:
    """The most contacts one of ``model``'s rings has at once in a run over ``road``, for the physics step's
    stability (:func:`~suspension_sim.timestep.contact_step`): :func:`contacts_at` the deepest a run lets a
    ring go, its window's guard's, ``RING_DEPTH - 2 mm`` plus the road's height under the wheels at t = 0
    (where the rings start from a flat road's equilibrium; :attr:`RoadDrive.deepest`).  The bench's ring, a
    sphere on its plate, has one."""
    if model == "quanser-bench":
        return 1
    columns, start, _, profile = ring_road(run_physics(physics, road, duration, model), road)
    return contacts_at(ring_depth(columns, profile, start) - 2e-3, ring_radius(model), physics.road_grid)


def contacts_at(depth: float, radius: float, grid: float) -> int:
    """The most contacts of a ring ``depth`` m deep in a flat heightfield road of ``grid`` m cells, wherever it
    is along them: its chord ``2 sqrt(depth (2 R - depth))`` spans at most ``floor(chord / grid) + 1`` vertices,
    so ``+ 1`` cells, each two triangular prisms, each one contact at most (``tests/test_tyres.py``)."""
    depth = min(max(depth, 0.0), radius)     # deeper than its radius, its chord is its diameter
    chord = 2.0 * math.sqrt(depth * (2.0 * radius - depth))
    return 2 * (math.floor(chord / grid) + 2)


def ring_mode(model: str, values, contacts: int) -> tuple[float, float]:
    """``(w2, c)``: the contact mode ``x'' + c x' + w2 x = 0`` of ``model``'s ring (``values``: its parameters)
    on ``contacts`` contacts at once, each of stiffness ``K_c = RING_STIFFNESS K_p`` and damping
    ``RING_DAMPING`` of critical on the ring's mass ``m_t`` (:func:`~suspension_sim.model.build_spec`):
    ``w2 = n K_c / m_t``, ``c = n 2 RING_DAMPING sqrt(K_c / m_t)``, so its damping ratio grows as ``sqrt(n)``."""
    spec = mujoco.MjSpec.from_file(str(model_file(model, "ring", scene=False)))
    m_t = float(spec.body(_n("tread", LAYOUTS[model].corners[0])).mass)
    k_c = RING_STIFFNESS * stiffness(model, values) * (RING_ON_PLATE if model == "quanser-bench" else 1.0)
    return contacts * k_c / m_t, contacts * 2.0 * RING_DAMPING * float(np.sqrt(k_c / m_t))


def ring_road(physics: PhysicsOptions, road) -> tuple[np.ndarray, float, float, np.ndarray]:
    """``(columns, start, speed, profile)``: the ring tier's road positions of the whole ``road_length``
    (m), the one under the wheels at t = 0, the car's speed, and each corner's road there
    (``(n_columns, n_corners)``, m): ``h_i(t)`` laid out at ``x = start + speed t``."""
    columns = road_length_columns(physics)
    speed = road_speed(road, physics)
    start = float(columns[0]) + RING_LEAD
    return columns, start, speed, np.asarray(road.heights((columns - start) / speed), float)


def ring_depth(columns: np.ndarray, profile: np.ndarray, start: float) -> float:
    """How deep (m) a ring may be in the road that its window still covers: :data:`RING_DEPTH`, and the
    road's height under the wheels at t = 0, where the rings start from the equilibrium of a flat road."""
    return RING_DEPTH + max(0.0, float(max(np.interp(start, columns, p) for p in profile.T)))


def track_positions(start: float, speed: float, dt: float, nsub: int, steps: np.ndarray) -> np.ndarray:
    """``(len(steps), nsub + 1)``: where MuJoCo sees the road under the wheels of a still car in each control
    step ``k`` of ``steps`` of ``nsub`` physics steps: the strips' positions ``start + speed (k + f) dt`` at the
    middle of each physics step (held over RK4's stages) and, last, at the end of the step (the sensors)."""
    fraction = np.r_[(np.arange(nsub) + 0.5) / nsub, 1.0]
    return start + speed * (np.asarray(steps)[:, None] + fraction[None, :]) * dt


def ring_windows(columns: np.ndarray, profile: np.ndarray, radius: float, start: float, positions: np.ndarray,
                 chunk: int = 512) -> tuple[np.ndarray, np.ndarray]:
    """``(span, rest)``: for each row of ``positions`` (the road positions MuJoCo sees under the wheels within a
    control step, :func:`track_positions`), ``span[i] = (first, last)`` column a ring may touch at any of them,
    on any corner, and ``rest[i]`` the height ``L`` of each corner's rigid ring at the row's last position
    (the end of the step).

    Pure geometry: at a position ``x`` a rigid ring of ``radius`` over the piecewise-linear road rests on
    its highest vertex ``L = max_j h_j - (R - sqrt(R^2 - (x_j - x)^2))``; the ring (which sinks a little)
    can touch the vertices within :func:`ring_depth` of ``L`` (``start``: the road position under the wheels
    at t = 0) and the cells beside them.
    """
    grid = columns[1] - columns[0]
    depth = ring_depth(columns, profile, start)
    positions = np.asarray(positions, float)
    seen = positions.shape[1]
    span = np.empty((len(positions), 2), int)
    rest = np.empty((len(positions), profile.shape[1]))
    n_col = len(columns)
    reach = int(np.ceil(radius / grid)) + 1
    width = 2 * reach + 1
    # the 2 reach + 1 columns about each column (window w centred on column w - reach), held at the road's
    # ends beyond it: what np.clip(centre + offsets, 0, n - 1) picks, gathered a window at a time
    column_at = sliding_window_view(_held(np.arange(n_col), 2 * reach), width, axis=-1)
    position_at = sliding_window_view(_held(columns, 2 * reach), width, axis=-1)
    height_at = sliding_window_view(_held(np.ascontiguousarray(profile.T), 2 * reach), width, axis=-1)  # (corners, ., K)
    for k0 in range(0, len(positions), chunk):
        x = positions[k0:k0 + chunk].ravel()
        centre = np.rint((x - columns[0]) / grid).astype(int)
        w = np.clip(centre, -reach, n_col - 1 + reach) + reach
        j = column_at[w]                                                                  # (P, K)
        dx = position_at[w] - x[:, None]
        inside = np.abs(dx) < radius
        drop = np.where(inside, radius - np.sqrt(np.where(inside, radius ** 2 - dx ** 2, 0.0)), np.inf)
        lift = height_at[:, w] - drop                                                     # (corners, P, K)
        highest = lift.max(axis=2)                                                        # (corners, P)
        touch = (lift >= (highest - depth)[:, :, None]).any(axis=0)
        first = np.where(touch, j, n_col).min(axis=1) - 1
        last = np.where(touch, j, -1).max(axis=1) + 1
        n = len(x) // seen
        span[k0:k0 + n, 0] = np.clip(first, 0, None).reshape(n, -1).min(axis=1)
        span[k0:k0 + n, 1] = np.clip(last, None, n_col - 1).reshape(n, -1).max(axis=1)
        rest[k0:k0 + n] = highest.T.reshape(n, seen, -1)[:, -1]
    return span, rest


def _held(a: np.ndarray, n: int) -> np.ndarray:
    """``a`` with its last axis extended by ``n`` copies of its first and of its last entry."""
    return np.pad(a, [(0, 0)] * (a.ndim - 1) + [(n, n)], mode="edge")


@dataclass(frozen=True)
class RollingLattice:
    """A rolling car's windows by road position: its x is its own, not a prescribed track.

    At every ``h = v dt / (2 nsub)`` along the road (the spacing of RK4's stages on the track ``v t``;
    the other integrators see a subset), from ``pad`` points before the start to ``pad`` after the end of
    the run, the columns a ring there may touch and each corner's rigid ring's height
    (:func:`ring_windows`, one position a row).  A control step's window is the union over the points
    from the cars' x at its start to their x a control step on (:meth:`window`); while the cars keep
    within :data:`ROLLING_STRAY` of ``v t`` it is the step's ``track`` span, found beforehand.

    Attributes
    ----------
    h : float
    stride : int
        Points per control step (``2 nsub``).
    pad : int
        Points of :data:`ROLLING_STRAY` and rounding on either side.
    span : ndarray
        ``(n, 2)``: the first and last column a ring at each point may touch.
    rest : ndarray
        ``(n, n_corners)``: the rigid rings' height there.
    track : ndarray
        ``(steps, 2)``: each control step's span for cars anywhere within :data:`ROLLING_STRAY` of ``v t``
        (the window is sized from it before the run).
    highest : ndarray
        ``(steps, n_corners)``: the highest rigid ring within :data:`ROLLING_STRAY` of the track's end of
        each control step, a bound on the guard's (:meth:`RoadDrive.guard`).
    """

    h: float
    stride: int
    pad: int
    span: np.ndarray
    rest: np.ndarray
    track: np.ndarray
    highest: np.ndarray

    @classmethod
    def of(cls, columns, profile, radius: float, start: float, speed: float, dt: float, nsub: int,
           steps: int) -> "RollingLattice":
        h, stride = speed * dt / (2 * nsub), 2 * nsub
        pad = int(np.ceil(ROLLING_STRAY / h)) + 2
        x = start + np.arange(-pad, stride * steps + 1 + pad) * h
        span, rest = ring_windows(columns, profile, radius, start, x[:, None])
        # step k's points run from x = v k dt - pad h (index stride k) to v (k + 1) dt + pad h
        points = stride * np.arange(steps)[:, None] + np.arange(stride + 1 + 2 * pad)[None, :]
        track = np.c_[span[points, 0].min(axis=1), span[points, 1].max(axis=1)]
        ends = points[:, stride:]       # from v (k + 1) dt - pad h on
        return cls(h, stride, pad, span, rest, track, rest[ends].max(axis=1))

    def on_track(self, x: np.ndarray, v: np.ndarray, k: int, dt: float) -> bool:
        """Whether the cars at ``x`` (m from their start) with speeds ``v`` keep within :data:`ROLLING_STRAY`
        of the track over control step ``k`` (its ``track`` span and ``highest`` then hold for them)."""
        return (float(x.min()) >= (k * self.stride - self.pad + 2) * self.h and
                float((x + v * dt).max()) <= ((k + 1) * self.stride + self.pad - 2) * self.h)

    def window(self, x: np.ndarray, v: np.ndarray, dt: float) -> tuple[int, int]:
        """``(first, last)``: the columns the rings of cars at ``x`` with speeds ``v`` may touch within a
        control step ``dt``, wherever they are."""
        i0 = max(math.floor(float(x.min()) / self.h) + self.pad - 1, 0)
        i1 = min(math.ceil(float((x + v * dt).max()) / self.h) + self.pad + 1, len(self.span) - 1)
        return int(self.span[i0:i1 + 1, 0].min()), int(self.span[i0:i1 + 1, 1].max())

    def heights(self, x: np.ndarray) -> np.ndarray:
        """``(len(x), n_corners)``: the rigid rings' height at ``x`` (m from the start; linear between
        points, held beyond them; a non-finite x, a diverged car's, reads the first point)."""
        u = np.fmin(np.fmax(x * (1.0 / self.h) + self.pad, 0.0), len(self.rest) - 1.000001)
        i = u.astype(int)
        w = (u - i)[:, None]
        return self.rest[i] + w * (self.rest[i + 1] - self.rest[i])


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
    columns : ndarray
        Ring: the road positions of ``profile``'s rows (the whole road).
    radius : float
        Ring: the ring's radius (m).
    models : tuple of CompiledModel
        Ring: the batch's models, whose heightfields hold a window of the road when their
        ``road_window`` is set (:meth:`relay`).
    surge : tuple of int
        Rolling ring: the qpos and dof address of the car's ``surge`` slide (its x and speed).
    force, length, acc, tread : ndarray of int
        sensordata addresses of each corner's contact force (z), wheel height (z), wheel
        acceleration (z; contact tier) and tread compression (ring); empty where the tier has none.
    virtual : ndarray
        ``(nsim, n_corners)``: ``d M_w`` (kg), the contact tier's virtual mass share (see :meth:`tyres`).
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
    columns: np.ndarray = field(default_factory=lambda: np.zeros(0))
    radius: float = 0.0
    models: tuple[CompiledModel, ...] = ()
    surge: tuple[int, ...] = ()
    spans: dict = field(default_factory=dict, repr=False, compare=False)   # (dt, nsub) -> ring_windows

    @property
    def deepest(self) -> float:
        """Ring, windowed: how deep (m) a ring's bottom may be below the rigid ring's (at the end of a control
        step) for its window to hold every cell it touches: :func:`ring_depth`, less 1 mm for a cell's bulge
        and 1 mm for the ring's motion within the step."""
        return ring_depth(self.columns, self.profile, self.start) - 2e-3

    @property
    def windowed(self) -> bool:
        """Ring: whether each heightfield holds a window of the road, moved along every control step."""
        if "windowed" not in self.spans:   # asked every control step
            self.spans["windowed"] = bool(self.models) and self.models[0].options.road_window is not None
        return self.spans["windowed"]

    @property
    def per_physics_step(self) -> bool:
        """Whether the road moves between the physics steps of a control step (bench, ring under a still car)."""
        return self.ramp or self.tier == "ring" and not self.rolling

    def lay(self, models: list[CompiledModel]) -> None:
        """Ring: write each corner's road into its heightfield in every model (before the batch copies them);
        a windowed heightfield gets its window each control step (:meth:`relay`), its whole road checked here."""
        for cm in models:
            for j, f in enumerate(self.fields):
                if not self.windowed:
                    set_road_profile(cm, self.columns, self.profile[:, j], float(self.floor[j]), f)
                    continue
                top = float(self.floor[j]) + float(cm.model.hfield_size[f][2])
                if self.profile[:, j].max() > top:
                    raise SuspensionSimError(f"road heights span [{self.profile[:, j].min():g}, "
                                             f"{self.profile[:, j].max():g}] m; the ring tier's heightfield holds "
                                             f"[{self.floor[j]:g}, {top:g}] m", key="road")

    def relay(self, batch, k: int, nsub: int, dt: float, ids=None) -> float:
        """Ring, windowed: write into every model's heightfields the window of road that control step ``k``
        can touch (:func:`ring_windows`), centred on it; return the window's offset along the road (m).

        A still car's windows are found once, for every control step of its track; a rolling car's too,
        for its cars (the simulations ``ids``) within :data:`ROLLING_STRAY` of ``v t``, and else from its
        :class:`RollingLattice`, between the cars' x now and a control step on.
        """
        if (dt, nsub) not in self.spans:
            self._prepare(batch, dt, nsub)
        first = self.spans[dt, nsub]
        if self.rolling:
            lattice = self.spans["lattice"]
            x, v = self._car(batch, ids)
            self.spans["on track"] = lattice.on_track(x, v, k, dt)
            j0 = int(first[k]) if self.spans["on track"] else int(self._centred(
                np.array([lattice.window(x, v, dt)]), self.spans["width"], [k])[0])
        else:
            j0 = int(first[k])
        if self.spans.get("laid") != j0:     # the road moves a cell every few control steps
            for rows, windows in self.spans["cells"]:
                rows[:] = windows[j0]         # each of the heightfield's rows: the window from column j0 on
            self.spans["laid"] = j0
            self.spans["shift"] = float(self.columns[j0]) + self.spans["half"]
        return self.spans["shift"]

    def _prepare(self, batch, dt: float, nsub: int) -> None:
        """Ring, windowed: every control step's window (its first column) along the car's track, at once."""
        if batch.models is None:      # one simulation: the batch reads the model itself, edits included
            batch.set_models([cm.model for cm in self.models])
        self._plan(dt, nsub)
        # each model's heightfields, (rows, width) views of its MjModel's hfield_data written in place, with
        # every window of its corner's road (sliding views of the scaled road)
        self.spans["cells"] = [(cells, sliding_window_view(road, cells.shape[1]))
                               for cells, road in self._cells([cm.model for cm in self.models])]

    def _plan(self, dt: float, nsub: int) -> None:
        """Ring, windowed: the window's size, and each control step's window and rigid-ring heights."""
        m = self.models[0].model
        width = self.spans["width"] = int(m.hfield_ncol[self.fields[0]])
        self.spans["half"] = float(m.hfield_size[self.fields[0]][0])
        steps = len(self.heights) - 1
        if self.rolling:
            lattice = self.spans["lattice"] = RollingLattice.of(self.columns, self.profile, self.radius,
                                                                self.start, self.speed, dt, nsub, steps)
            span = lattice.track
        else:
            span, self.spans["rest"] = ring_windows(self.columns, self.profile, self.radius, self.start,
                                                    track_positions(self.start, self.speed, dt, nsub, np.arange(steps)))
        self.spans[dt, nsub] = self._centred(span, width, np.arange(steps))
        self.spans["deepest"] = self.deepest

    def _cells(self, models) -> list[tuple[np.ndarray, np.ndarray]]:
        """``(heightfield, road)`` per model and corner: the heightfield's ``(rows, width)`` view of the
        MjModel's ``hfield_data``, and the corner's whole road in the heightfield's units (float32; one array
        per corner and elevation: the models' fields differ in their elevation at most)."""
        scaled, out = {}, []
        for m in models:
            for j, f in enumerate(self.fields):
                rows, width, elevation = int(m.hfield_nrow[f]), int(m.hfield_ncol[f]), float(m.hfield_size[f][2])
                if (j, elevation) not in scaled:
                    scaled[j, elevation] = ((self.profile[:, j] - self.floor[j]) / elevation).astype(np.float32)
                adr = m.hfield_adr[f]
                out.append((m.hfield_data[adr:adr + rows * width].reshape(rows, width), scaled[j, elevation]))
        return out

    def compiled_road(self, models, dt: float, nsub: int) -> dict:
        """What the compiled loop needs to move the roads of simulations on ``models`` (an ``MjModel`` each,
        not shared) as :meth:`advance` moves them and to guard their rings as :meth:`guard` does
        (``_closedloop.c``'s ``cl_road``): arrays by name, and ``cells``, ``roads`` per simulation and
        corner (the ring's heightfields to write, the roads to copy windows from)."""
        steps = len(self.heights) - 1
        n, corners = len(models), len(self.mocap)
        vertical = self.tier != "ring" or self.ramp    # a contact road, the bench's plate: heights alone
        x0 = self.base[:, :, 0] - self.start if self.rolling else self.base[:, :, 0]
        z = self.base[:, :, 2] if vertical else self.base[:, :, 2] + self.floor
        out = dict(ncorner=corners, vertical=int(vertical), ramp=int(self.ramp), rolling=int(self.rolling),
                   windowed=int(self.windowed), nrows=0, width=0,
                   nsensor=int(models[0].nsensordata), stride=0, pad=0, surge_q=0, surge_v=0, h=0.0, half=0.0,
                   start=float(self.start), speed=float(self.speed), deepest=0.0,
                   mocap=np.array(self.mocap, np.intc), at_tread=np.asarray(self.tread, np.intc),
                   at_length=np.asarray(self.length, np.intc), window=np.zeros(max(steps, 1), np.intc),
                   columns=np.ascontiguousarray(self.columns, float),
                   heights=np.ascontiguousarray(self.heights, float), x0=np.ascontiguousarray(x0),
                   z=np.ascontiguousarray(z),
                   fraction=(np.arange(nsub) + 0.5) / nsub, rest=np.zeros((max(steps, 1), corners)),
                   cells=[[] for _ in range(n)], roads=[[] for _ in range(n)])
        if self.rolling and self.surge:
            out.update(surge_q=self.surge[0], surge_v=self.surge[1])
        if self.windowed:
            self._compiled_window(out, models, dt, nsub)
        return out

    def _compiled_window(self, out: dict, models, dt: float, nsub: int) -> None:
        """:meth:`compiled_road`'s window: each simulation's heightfields and roads, every control step's
        window, the rigid rings' heights for the guard (a rolling car's: its lattice's bound)."""
        self._plan(dt, nsub)
        corners = len(self.mocap)
        for at, (cells, road) in enumerate(self._cells(models)):   # model by model, a corner each
            out["cells"][at // corners].append(cells)
            out["roads"][at // corners].append(road)
        out.update(nrows=int(out["cells"][0][0].shape[0]), width=self.spans["width"], half=self.spans["half"],
                   deepest=float(self.spans["deepest"]), window=np.ascontiguousarray(self.spans[dt, nsub], np.intc))
        if self.rolling:
            lattice = self.spans["lattice"]
            out.update(stride=lattice.stride, pad=lattice.pad, h=lattice.h, rest=np.ascontiguousarray(lattice.highest))
        else:
            out["rest"] = np.ascontiguousarray(self.spans["rest"])

    def off_track_window(self, x: float, v: float, k: int, dt: float) -> int:
        """Rolling ring, windowed: the first column of control step ``k``'s window for a car at ``x`` (m from
        its start) at speed ``v`` off its track (:meth:`relay`'s, for one car)."""
        span = self.spans["lattice"].window(np.array([x]), np.array([v]), dt)
        return int(self._centred(np.array([span]), self.spans["width"], [k])[0])

    def car_sunk(self, x: float, sensordata: np.ndarray) -> float:
        """Rolling ring, windowed: how deep (m) the ring of a car at ``x`` with these sensors sank below its
        rigid ring there (:meth:`guard`'s, for one car)."""
        at_tread, at_length = self._sensors()[1:]
        bottom = sensordata[at_length] + sensordata[at_tread]
        return float((self.spans["lattice"].heights(np.array([x]))[0] - bottom).max())

    def _centred(self, span: np.ndarray, width: int, steps) -> np.ndarray:
        """The first column of each control step's window of ``width`` columns, centred on its ``span``
        (:func:`ring_windows`); a span wider than the window is a one-line error."""
        wide = np.flatnonzero(span[:, 1] - span[:, 0] + 1 > width)
        if wide.size:
            stray = (f" (a rolling car strays from v t by more than {ROLLING_STRAY * 1e3:g} mm?)"
                     if self.rolling else "")
            raise SuspensionSimError(f"the ring's road window holds {width} columns; control step "
                                     f"{steps[wide[0]]} touches {span[wide[0], 1] - span[wide[0], 0] + 1}{stray}",
                                     key="physics.road_window")
        first = span[:, 0] - (width - (span[:, 1] - span[:, 0] + 1)) // 2
        return np.clip(first, 0, len(self.columns) - width)

    def too_deep(self, alive: np.ndarray) -> list[tuple[int, str]]:
        """Ring, windowed: ``(simulation, why)`` of each ``alive`` one whose ring sank, at the last :meth:`guard`,
        deeper below its rigid ring than its road window allows for: its contacts may then lie outside the
        window, so its run stops there, as a diverged one does (the others go on)."""
        if self.spans.get("sunk") is None:    # none sank so deep at the last guard (or no window)
            return []
        sunk, deepest = self.spans["sunk"], self.spans["deepest"]
        return [(int(i), self.sunk_reason(float(sunk[i]))) for i in np.flatnonzero(alive & (sunk > deepest))]

    def sunk_reason(self, sunk: float) -> str:
        """Why a simulation whose ring sank ``sunk`` (m) was stopped (:meth:`too_deep`)."""
        return (f"stopped: a ring sank {sunk * 1e3:.3g} mm into the road, deeper than its road window allows "
                f"for ({self.spans['deepest'] * 1e3:.3g} mm; physics.road_window): its contact is unstable at "
                f"this physics step or the road is too violent for it")

    def _rest(self, k: int) -> np.ndarray:
        """The rigid rings' height at the end of control step ``k`` (a rolling car's: the highest within
        :data:`ROLLING_STRAY` of its track, or, off it, its own)."""
        if not self.rolling:
            return self.spans["rest"][k]
        lattice = self.spans["lattice"]
        return lattice.highest[k] if self.spans["on track"] else lattice.heights(self._car(None)[0])

    def _car(self, batch, ids=None) -> tuple[np.ndarray, np.ndarray]:
        """A rolling car's x (m, from its start) and speed (m/s) now, in the simulations ``ids`` (all: None)."""
        if "car" not in self.spans:
            self.spans["car"] = batch.bind("qpos"), batch.bind("qvel")
        qpos, qvel = self.spans["car"]
        rows = slice(None) if ids is None else ids
        return qpos[rows, self.surge[0]], qvel[rows, self.surge[1]]

    def place(self, mocap_pos: np.ndarray, k: int, fraction: float, dt: float, shift: float | None = None) -> None:
        """Put every simulation's roads where they are ``fraction`` of the way through control step ``k``
        (``shift``: the window's offset, :meth:`relay`)."""
        at = self._mocap_at()
        if self.tier == "ring" and not self.ramp:
            if "strips" not in self.spans:
                self.spans["strips"] = self.base[:, :, 0] - self.start, self.base[:, :, 2] + self.floor
            if self.rolling:    # the strips stand still but for the window's offset
                x, z = self.spans["strips"]
            else:
                s = self.start + self.speed * (k + fraction) * dt
                x, z = self.base[:, :, 0] - s, self.spans["strips"][1]
            mocap_pos[:, at, 0] = x if shift is None else x + shift
            mocap_pos[:, at, 2] = z
            return
        w = self.heights[k]
        if self.ramp:
            w = w + fraction * (self.heights[k + 1] - w)
        mocap_pos[:, at, 2] = self.base[:, :, 2] + w

    def advance(self, batch, mocap_pos: np.ndarray, k: int, nsub: int, dt: float, ids) -> None:
        """Control step ``k``: ``nsub`` physics steps with the roads moving as they should.

        Then ``mj_forward`` at the new state (:data:`SENSOR_STAGE`), with a moving road put where it is at
        the end of the step, for the sensors; it leaves the trajectory bit for bit as it was (the next
        step puts the road back mid-step; ``tests/test_tyres.py``).
        """
        if not self.per_physics_step:
            shift = self.relay(batch, k, nsub, dt, ids) if self.windowed else None
            if not self.rolling or self.spans.get("placed", ()) != shift:   # a rolling car's strips move by cells
                self.place(mocap_pos, k, 0.0, dt, shift)
                self.spans["placed"] = shift
            batch.step(ids=ids, nstep=nsub, stage=SENSOR_STAGE)
            return
        shift = self.relay(batch, k, nsub, dt) if self.windowed else None
        # the roads' mid-step positions are known ahead: MuJoCo's C loop sets them before each physics step
        batch.rollout(nsub, control=self.track(mocap_pos, k, nsub, dt, ids, shift), control_spec=MOCAP_SPEC,
                      record=(), ids=ids)
        self.place(mocap_pos, k, 1.0, dt, shift)
        batch.forward(ids=ids, stage=SENSOR_STAGE)

    def track(self, mocap_pos: np.ndarray, k: int, nsub: int, dt: float, ids=None,
              shift: float | None = None) -> np.ndarray:
        """``(n, nsub, 3 nmocap)``: every mocap body's position at the middle of each physics step of control
        step ``k`` (:meth:`place`'s, bit for bit), for ``mujoco.batch.Batch.rollout``."""
        rows = slice(None) if ids is None else ids
        if self.ramp:    # the bench's plate, at its height ramp's
            base = self.base[rows]
            fraction = (np.arange(nsub) + 0.5) / nsub
            out = np.repeat(mocap_pos[rows][:, None], nsub, axis=1)
            w = self.heights[k] + fraction[:, None] * (self.heights[k + 1] - self.heights[k])
            out[:, :, self.mocap, 2] = base[:, None, :, 2] + w[None]
            return out.reshape(len(out), nsub, -1)
        # the thesis cars' strips, under the wheels: only x moves (a buffer per batch, the rest kept)
        key = ("track", nsub, None if ids is None else tuple(ids))
        if key not in self.spans:
            base, at = self.base[rows], self._mocap_at()
            out = np.repeat(mocap_pos[rows][:, None], nsub, axis=1)
            out[:, :, at, 2] = (base[:, :, 2] + self.floor)[:, None, :]
            self.spans[key] = out, out.reshape(len(out), nsub, -1), base[:, None, :, 0], (np.arange(nsub) + 0.5) / nsub, at
        out, flat, x0, fraction, at = self.spans[key]
        x = x0 - (self.start + self.speed * (k + fraction) * dt)[None, :, None]
        if shift is not None:
            x += shift
        out[:, :, at, 0] = x
        return flat

    def guard(self, sensordata: np.ndarray, k: int) -> None:
        """Ring, windowed: how deep each ring is at the end of control step ``k``, for :meth:`too_deep`."""
        if self.tier != "ring" or self.ramp or not self.windowed:
            return
        at_tread, at_length = self._sensors()[1:]
        bottom = sensordata[:, at_length] + sensordata[:, at_tread]   # the ring's bottom, over a flat road's
        sunk = self._rest(k) - bottom
        deep = float(sunk.max()) > self.spans["deepest"]
        if deep and self.rolling and self.spans["on track"]:   # that was a bound: now the cars' own
            sunk = self.spans["lattice"].heights(self._car(None)[0]) - bottom
        self.spans["sunk"] = sunk.max(axis=1) if deep else None

    def tyres(self, sensordata: np.ndarray, k0: int = 0) -> tuple[np.ndarray, np.ndarray]:
        """``(tyre force, tyre length)``, ``(steps, nsim, n_corners)`` each, from the sensors ``(steps, nsim,
        nsensordata)`` read at the end of control steps ``k0, k0 + 1, ...``.

        A contact tyre with impedance ``d`` carries the spring-damper's force on a wheel of mass ``(1 -
        d) M_w`` (:func:`~suspension_sim.model.build_spec`); the point tyre's force on the wheel of mass
        ``M_w`` is that plus ``d M_w (z'' + g)``, the accelerometer's reading, which is added while
        the tyre touches (an airborne tyre's force stays exactly 0).
        """
        at_force, at_tread, at_length = self._sensors()
        force = -sensordata[..., at_force]      # the sensor gives the tyre's force on the road
        if self.tier == "ring" and not self.ramp:
            return force, self.heights[k0:k0 + len(sensordata), None, :] - sensordata[..., at_tread]
        if self.tier == "ring":    # the bench: the wheel's height, as on its point and contact tiers
            return force, sensordata[..., at_length]
        touching = force > 0                    # exactly 0 when airborne, and so it stays
        return (np.where(touching, force + self.virtual * sensordata[..., self.acc], 0.0),
                sensordata[..., at_length])

    def _mocap_at(self) -> slice | np.ndarray:
        """The roads' mocap ids, as a basic slice where they allow (asked every control step)."""
        if "mocap" not in self.spans:
            self.spans["mocap"] = _as_slice(np.array(self.mocap, int))
        return self.spans["mocap"]

    def _sensors(self) -> tuple:
        """The sensordata addresses of the tyres' force, tread and length: basic slices where they allow."""
        if "sensors" not in self.spans:     # asked every control step
            self.spans["sensors"] = tuple(_as_slice(a) for a in (self.force, self.tread, self.length))
        return self.spans["sensors"]


def _as_slice(index: np.ndarray) -> slice | np.ndarray:
    """``index`` as an equal basic slice if its entries step evenly upwards (a view, not a copy), else itself."""
    if len(index) < 2:
        return slice(int(index[0]), int(index[0]) + 1) if len(index) else index
    step = int(index[1] - index[0])
    if step > 0 and np.array_equal(index, index[0] + step * np.arange(len(index))):
        return slice(int(index[0]), int(index[-1]) + 1, step)
    return index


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
        tread = np.array([adr(n, 0) for n in names("tread")])
    if tier == "ring" and not m.na:   # the thesis cars' strips (the bench's plate is moved as on the contact tier)
        if road is None:
            raise SuspensionSimError("the ring tyre needs the scenario's road to lay its heightfield", key="road")
        fields = tuple(mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_HFIELD, n) for n in names("road"))
        columns, start, speed, profile = ring_road(first.options, road)   # every corner's strip: these columns
        radius = float(m.geom_size[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, names("tyre")[0]), 0])
        surge = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "surge")
        ring = dict(fields=fields, profile=profile, floor=np.minimum(profile.min(axis=0), 0.0), columns=columns,
                    radius=radius, models=tuple(models),
                    surge=(int(m.jnt_qposadr[surge]), int(m.jnt_dofadr[surge])) if surge >= 0 else ())
    elif tier == "contact":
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
