"""MuJoCo models of the suspension plants, built from the parameter tables.

Each plant name maps to an MJCF directory under ``mjcf/`` (``thesis-quarter``
-> ``quarter_car``, ``thesis-half`` -> ``half_car``, ``thesis-full`` ->
``full_car``, ``quanser-bench`` -> ``quanser_bench``).  The XML carries the
nominal values, so it opens on its own in MuJoCo; :func:`build_spec` loads it
into an :class:`mujoco.MjSpec` and sets every mass, inertia, stiffness,
damping, gain, static force and offset again from a parameter dict (the output
of :func:`suspension_sim.plants.nominal_values`), so ``parameters.py`` stays
the single source (``tests/test_model.py`` holds the nominal file and the
built model equal, bit for bit).

Conventions shared by all models (see each model's README.md):

* Gravity on; joint zero is the static equilibrium (keyframe
  ``"equilibrium"``, whose ``ctrl`` holds the static feedforward).
* The body is on a ``heave`` slide (plus ``roll``/``pitch`` hinges); each
  wheel is its child on a ``travel`` slide along the body z axis, with
  optional bump stops (joint range + soft limit).
* Tyre ``i`` is an actuator on the true vertical position ``z`` of the wheel
  centre (site transmission, world reference site):
  ``force = K_p (w - z) - B_us z' + F_static``, clamped to ``[0, inf)``
  (unilateral) unless disabled.  Thesis models: ``ctrl = w``, the road
  height.  Quanser bench: ``ctrl = dz_r`` (the plant's disturbance, road
  velocity), integrated into ``act = z_r`` (``dyntype="integrator"``); a
  second actuator ``road_damper`` on the same ctrl adds ``B_us dz_r``.
* Suspension actuator ``i`` (``strut``) is a force on the travel joint:
  positive ctrl pushes the body up and the wheel down; its gain is the
  actuator efficiency.  Where no passive spring carries the weight (thesis
  active models), ``CompiledModel.feedforward`` is the static ctrl to add.

MuJoCo's state is ``s = [qpos - qpos_eq; qvel; act]``; the plant's is
``x = T s`` (``T`` exact for the quarter car and bench, the linearization of
the true rotations for the half and full car).
"""
from __future__ import annotations

import copy
from dataclasses import dataclass, field
from typing import Mapping, Sequence

import mujoco
import numpy as np

from . import resources
from .errors import SuspensionSimError
from .lti import zoh
from .parameters import efficiency_key
from .plants import Plant, get_model, nominal_values

MJCF_ROOT = resources.folder("mjcf")
WHEEL_INERTIA = 1e-9     # kg m^2: wheel rotational inertia, negligible but > 0
TYRE_FORCE_MAX = 1e10    # N: upper end of the unilateral tyre's forcerange
_INTEGRATORS = {"RK4": mujoco.mjtIntegrator.mjINT_RK4, "Euler": mujoco.mjtIntegrator.mjINT_EULER,
                "implicit": mujoco.mjtIntegrator.mjINT_IMPLICIT,
                "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST}
# RK4 integrates a plain filter to O(h^5); "filterexact" is exact for the Euler-type
# integrators only (under RK4 its time constant comes out a few % long).
_LAG_DYN = {"RK4": mujoco.mjtDyn.mjDYN_FILTER, "Euler": mujoco.mjtDyn.mjDYN_FILTEREXACT,
            "implicit": mujoco.mjtDyn.mjDYN_FILTEREXACT, "implicitfast": mujoco.mjtDyn.mjDYN_FILTEREXACT}
_ON = {True: mujoco.mjtLimited.mjLIMITED_TRUE, False: mujoco.mjtLimited.mjLIMITED_FALSE}
TYRES = ("point", "contact", "ring")
RING_STIFFNESS = 100.0   # the ring's contact stiffness per contact, in units of K_p (quarter_car_ring.xml)
RING_DAMPING = 0.1       # the ring's contact damping, as a fraction of critical at one contact
RING_MAX_STEP = 2e-4     # s: the ring's mode, sqrt(n K_c / m_t) with n <= 5, is stable under RK4 up to here
# rolling ring (PhysicsOptions.rolling): the car on a longitudinal slide, each ring on a spin hinge
SURGE_ARMATURE = 1e7     # kg on the car's slide: its speed changes by the longitudinal impulse over this
SPIN_INERTIA = 1.0       # kg m^2: a passenger car's wheel and tyre about its axle (typically 0.8-1.2)
# the bench's ring contact, in units of RING_STIFFNESS: its one contact (a sphere on the plate) as stiff as
# the two a car's ring rests on at a grid vertex, so that the ring's compliance is the same 0.5% of the tyre's
RING_ON_PLATE = 2.0


@dataclass(frozen=True)
class _ModelTopology:
    directory: str
    corners: tuple[str, ...]     # corner labels, in the plant's disturbance/actuator order
    angles: tuple[str, ...]      # body hinge joints, in the plant's angle order
    travel_limit: float          # default bump-stop position, +- (m)


LAYOUTS: Mapping[str, _ModelTopology] = {
    "thesis-quarter": _ModelTopology("quarter_car", ("",), (), 0.08),
    "thesis-half": _ModelTopology("half_car", ("d", "t"), ("pitch",), 0.08),
    "thesis-full": _ModelTopology("full_car", ("de", "dd", "te", "td"), ("roll", "pitch"), 0.08),
    "quanser-bench": _ModelTopology("quanser_bench", ("",), (), 0.04),
}


@dataclass(frozen=True)
class PhysicsOptions:
    """Switches of the MuJoCo physics that the linear plants do not have.

    Attributes
    ----------
    unilateral_tyre : bool
        Tyres push but never pull (``forcerange = [0, inf)``): wheels can lift off.
    travel_limits : bool
        Bump stops at ``+-travel_limit`` on every travel joint.
    travel_limit : float or None
        Bump-stop position (m); None is the model's default (README.md).
    stop_solref, stop_solimp : tuple of float
        MuJoCo ``solreflimit``/``solimplimit`` of the bump stops.
    actuator_force_limit : float or None
        ``|force| <= limit`` (N) for each suspension actuator (including its
        static feedforward); None is unlimited.
    actuator_lag : float or None
        First-order lag time constant (s) of each suspension actuator, as a
        MuJoCo filter activation (``act' = (ctrl - act) / lag``, force =
        gain * act; ``filter`` under RK4, ``filterexact`` otherwise); None is
        an ideal force source.
    passive : bool
        Thesis models: add the passive springs/dampers (the plants'
        ``passive=True`` variant; the springs then carry the weight).  The
        Quanser bench always has its springs.
    integrator : str
        ``"RK4"``, ``"Euler"``, ``"implicit"`` or ``"implicitfast"``.
    timestep : float
        Seconds.
    tyre : str
        The tyre's physics tier (:data:`TYRES`): ``"point"``, the actuator
        that follows the road height at the wheel centre (the linear plants'
        tyre, and the reference); ``"contact"``, one MuJoCo contact between a
        sphere on the wheel and a road surface on a mocap body, with the
        tyre's stiffness and damping (``<model>_contact.xml``; see each
        model's README); ``"ring"``, a light rigid ring on each tyre spring,
        touching a heightfield road that moves under the car (the bench: its
        road plate; ``<model>_ring.xml``).  Contact tyres are unilateral by
        construction.
    road_grid : float
        Ring tier: the heightfield's spacing along the road (m).
    road_length : float
        Ring tier: the heightfield's length (m), centred on the wheel at rest
        (a scenario sizes it to its run: :func:`suspension_sim.tyres.run_physics`).
    speed : float or None
        Ring tier: the car's speed over the road (m/s), for roads that have
        none of their own (step, square, CSV); None takes the road's.
    rolling : bool
        Ring tier, thesis cars: the roads stay still and the car rolls over
        them at ``speed`` (a longitudinal slide ``surge`` on the body, each
        ring spinning on a hinge ``spin_<c>``, friction through its pair;
        :func:`_set_rolling`); False moves the roads under a still car.
        Needs ``speed`` (:func:`suspension_sim.tyres.run_physics` fills it in).
    road_window : float or None
        Ring tier: the heightfield strip's length (m) when the runner lays
        only a window of the ``road_length`` of road under each wheel, moved
        along every control step (:func:`suspension_sim.tyres.run_physics`
        sizes it); None holds the whole road.
    """

    unilateral_tyre: bool = True
    travel_limits: bool = True
    travel_limit: float | None = None
    stop_solref: tuple[float, float] = (0.02, 1.0)
    stop_solimp: tuple[float, float, float] = (0.9, 0.95, 0.001)
    actuator_force_limit: float | None = None
    actuator_lag: float | None = None
    passive: bool = False
    integrator: str = "RK4"
    timestep: float = 1e-3
    tyre: str = "point"
    road_grid: float = 0.02
    road_length: float = 60.0
    speed: float | None = None
    rolling: bool = False
    road_window: float | None = None


@dataclass(frozen=True)
class CompiledModel:
    """A compiled MuJoCo model and how its signals map to the plant's.

    Attributes
    ----------
    name : str
        Plant registry name.
    model : mujoco.MjModel
    values : Mapping[str, float]
        Parameter values it was built from.
    options : PhysicsOptions
    road_ctrl : tuple of tuple of int
        For each plant disturbance, the ctrl indices that receive it (all of
        them get the same value; two on the bench: tyre and road damper).
    actuator_ctrl : tuple of int
        For each plant actuator, its ctrl index.
    feedforward : ndarray
        Static ctrl per plant actuator, added to the controller's output so
        the keyframe is an equilibrium (0 where springs carry the weight or
        the actuator has efficiency 0).
    T : ndarray
        ``x = T s``, ``s = [qpos - qpos_eq; qvel; act]``.
    qpos_eq : ndarray
        ``qpos`` at the equilibrium keyframe.
    key : int
        Id of the ``"equilibrium"`` keyframe.
    road_mocap : tuple of int
        Mocap id of the road visual of each disturbance (-1 if none).
    road_base : ndarray
        Their positions at zero road height.
    states, disturbances, actuators : tuple of str
        The plant's signal names.
    """

    name: str
    model: mujoco.MjModel
    values: Mapping[str, float]
    options: PhysicsOptions
    road_ctrl: tuple[tuple[int, ...], ...]
    actuator_ctrl: tuple[int, ...]
    feedforward: np.ndarray
    T: np.ndarray
    qpos_eq: np.ndarray
    key: int
    road_mocap: tuple[int, ...]
    states: tuple[str, ...]
    disturbances: tuple[str, ...]
    actuators: tuple[str, ...]
    road_base: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))


def _n(base: str, corner: str) -> str:
    return f"{base}_{corner}" if corner else base


def _layout(name: str) -> _ModelTopology:
    try:
        return LAYOUTS[name]
    except KeyError:
        raise SuspensionSimError(f"unknown model {name!r}; known: {', '.join(sorted(LAYOUTS))}",
                                 key="plant.model") from None


# ---------------------------------------------------------------- physical values per model

def corner_positions(name: str, v: Mapping[str, float]) -> dict[str, tuple[float, float]]:
    """Wheel position (x forward, y left) relative to the body CoM."""
    if name == "thesis-half":
        return {"d": (v["l_d"], 0.0), "t": (-v["l_t"], 0.0)}
    if name == "thesis-full":
        ld, lt, bc = v["l_d"], v["l_t"], v["b_c"]
        return {"de": (ld, bc), "dd": (ld, -bc), "te": (-lt, bc), "td": (-lt, -bc)}
    return {"": (0.0, 0.0)}


def _masses(name: str, v: Mapping[str, float]):
    """``(body mass, body diaginertia or None, {corner: wheel mass})``."""
    if name == "thesis-quarter":
        return v["M_c"], None, {"": v["M_s"]}
    if name == "quanser-bench":
        return v["M_s"], None, {"": v["M_us"]}
    if name == "thesis-half":   # only pitch (y) matters; the others just satisfy the triangle rule
        return v["M_c"], [v["I_xx"]] * 3, {"d": v["M_sd"], "t": v["M_st"]}
    roll, pitch = v["I_zz"], v["I_xx"]     # thesis: I_zz roll (MuJoCo x), I_xx pitch (MuJoCo y)
    return v["M_c"], [roll, pitch, roll + pitch], {c: v[f"M_{c}"] for c in ("de", "dd", "te", "td")}


def wheel_masses(name: str, v: Mapping[str, float]) -> dict[str, float]:
    """The unsprung mass ``M_w`` of each corner (kg)."""
    return _masses(name, v)[2]


def _corner_loads(name: str, v: Mapping[str, float], g: float) -> dict[str, float]:
    """Static suspension force at each corner (N, pushing the body up)."""
    if name == "thesis-half":
        L = v["l_d"] + v["l_t"]
        return {"d": v["M_c"] * g * v["l_t"] / L, "t": v["M_c"] * g * v["l_d"] / L}
    if name == "thesis-full":   # statically indeterminate: split evenly left/right
        L = v["l_d"] + v["l_t"]
        front, rear = v["M_c"] * g * v["l_t"] / (2 * L), v["M_c"] * g * v["l_d"] / (2 * L)
        return {"de": front, "dd": front, "te": rear, "td": rear}
    return {"": v["M_s" if name == "quanser-bench" else "M_c"] * g}


def _springs(name: str, v: Mapping[str, float], passive: bool) -> dict[str, tuple[float, float]]:
    """Passive ``(stiffness, damping)`` per corner (0 for the active models)."""
    if name == "quanser-bench":
        return {"": (v["k_s"], v["B_s"])}
    if not passive:
        return {c: (0.0, 0.0) for c in _layout(name).corners}
    if name == "thesis-quarter":
        return {"": (v["K_s"], v["C_s"])}
    return {c: (v["K_sd"], v["C_sd"]) if c.startswith("d") else (v["K_st"], v["C_st"])
            for c in _layout(name).corners}


def _tyre(name: str, v: Mapping[str, float]) -> tuple[float, float]:
    """``(stiffness, damping)`` of every tyre."""
    return (v["k_us"], v["B_us"]) if name == "quanser-bench" else (v["K_p"], 0.0)


def tyre_stiffness(name: str, v: Mapping[str, float]) -> float:
    """The tyre's stiffness (N/m; every corner's): the ring's contacts are :data:`RING_STIFFNESS` times it."""
    return _tyre(name, v)[0]


def _gains(name: str, v: Mapping[str, float]) -> list[float]:
    """Efficiency of each plant actuator (its strut's gain)."""
    acts = get_model(name).actuators
    return [v.get("actuator_efficiency", 1.0) * v.get(efficiency_key(a), 1.0) for a in acts]


# ---------------------------------------------------------------- spec editing

def build_spec(model_name: str, values: Mapping[str, float] | None = None,
               options: PhysicsOptions = PhysicsOptions(), scene: bool = True) -> mujoco.MjSpec:
    """The MjSpec of ``model_name`` with all physical values set from ``values``.

    Parameters
    ----------
    model_name : str
        Plant registry name.
    values : Mapping[str, float], optional
        Complete parameter dict (``nominal_values(model_name, overrides)``);
        None is the nominal values.
    options : PhysicsOptions
    scene : bool
        Load ``scene.xml`` (floor, light, road visuals) rather than the bare model.
    """
    lay = _layout(model_name)
    v = nominal_values(model_name, values)   # fills in what values leaves out, and checks it
    if options.rolling and model_name == "quanser-bench":
        raise SuspensionSimError("the Quanser bench is a shaker rig: its plate only moves vertically and "
                                 "nothing travels (rolling = true is for the thesis cars)", key="physics.rolling")
    spec = mujoco.MjSpec.from_file(str(model_file(model_name, options.tyre, scene)))
    _set_options(spec, options)
    g = -float(spec.option.gravity[2])
    _set_bodies(spec, model_name, lay, v)
    loads = _corner_loads(model_name, v, g)
    springs = _springs(model_name, v, options.passive)
    _set_travel(spec, lay, options, loads, springs)
    _set_tyres(spec, model_name, lay, v, options, loads, g)
    ff = _set_struts(spec, model_name, lay, v, options, loads, springs)
    _set_antiroll(spec, model_name, v)
    if options.rolling:
        _set_rolling(spec, lay, options)
    key = spec.key("equilibrium")
    key.ctrl = np.r_[np.zeros(len(spec.actuators) - len(ff)), ff]
    if options.actuator_lag is not None:   # lag states start at the static force
        key.act = np.r_[np.zeros(len(key.act)), ff]
    return spec


def model_file(model_name: str, tyre: str = "point", scene: bool = True):
    """The MJCF file of ``model_name``'s tyre tier: ``[<model>|scene][_contact].xml``."""
    lay = _layout(model_name)
    if tyre not in TYRES:
        raise SuspensionSimError(f"unknown tyre {tyre!r}; known: {', '.join(TYRES)}", key="physics.tyre")
    suffix = "" if tyre == "point" else f"_{tyre}"
    path = MJCF_ROOT / lay.directory / (f"scene{suffix}.xml" if scene else f"{lay.directory}{suffix}.xml")
    if not path.is_file():
        raise SuspensionSimError(f"the {tyre!r} tyre is not built for {model_name!r} (no {path.name})",
                                 key="physics.tyre")
    return path


def _set_options(spec: mujoco.MjSpec, o: PhysicsOptions) -> None:
    if o.integrator not in _INTEGRATORS:
        raise SuspensionSimError(f"unknown integrator {o.integrator!r}; known: {', '.join(_INTEGRATORS)}",
                                 key="physics.integrator")
    for key, value in (("timestep", o.timestep), ("travel_limit", o.travel_limit),
                       ("actuator_force_limit", o.actuator_force_limit),
                       ("actuator_lag", o.actuator_lag)):
        if value is not None and not value > 0:
            raise SuspensionSimError(f"must be > 0, got {value!r}", key=f"physics.{key}")
    if o.speed is not None and not o.speed > 0:
        raise SuspensionSimError(f"must be > 0, got {o.speed!r}", key="physics.speed")
    if o.road_window is not None and not o.road_window > 0:
        raise SuspensionSimError(f"must be > 0, got {o.road_window!r}", key="physics.road_window")
    for key in ("road_grid", "road_length"):
        if not getattr(o, key) > 0:
            raise SuspensionSimError(f"must be > 0, got {getattr(o, key)!r}", key=f"physics.{key}")
    if o.rolling and o.tyre != "ring":
        raise SuspensionSimError(f"rolling = true needs tyre = \"ring\" (the car rolls on its rings), "
                                 f"got {o.tyre!r}", key="physics.rolling")
    if o.rolling and o.speed is None:
        raise SuspensionSimError("rolling = true: give the car's speed (m/s)", key="physics.speed")
    if o.tyre != "point" and not o.unilateral_tyre:
        raise SuspensionSimError(f"a {o.tyre!r} tyre only pushes; unilateral_tyre = false needs the point tyre",
                                 key="physics.unilateral_tyre")
    spec.option.integrator = _INTEGRATORS[o.integrator]
    spec.option.timestep = o.timestep


def _set_bodies(spec, name, lay, v) -> None:
    mass, inertia, wheel_mass = _masses(name, v)
    body = spec.worldbody.first_body()
    body.mass = mass
    if inertia is not None:
        body.inertia = inertia
    xy = corner_positions(name, v)
    for c in lay.corners:
        wheel = spec.body(_n("wheel", c) if lay.angles else body.first_body().name)
        wheel.mass, wheel.inertia = wheel_mass[c], [WHEEL_INERTIA] * 3
        z = 0.0 if lay.angles else wheel.pos[2]   # rotating bodies: wheel at body CoM height
        wheel.pos = [xy[c][0], xy[c][1], z]
        spec.site(_n("road_ref", c)).pos = np.asarray(body.pos) + wheel.pos
        road = spec.body(_n("road", c))
        if road is not None:
            road.pos = [xy[c][0], xy[c][1], road.pos[2]]
    if lay.angles:   # visual: body box spanning the axles
        xs = [p[0] for p in xy.values()]
        geom = spec.geom("body")
        geom.pos = [(max(xs) + min(xs)) / 2, 0, 0]
        geom.size = [(max(xs) - min(xs)) / 2 + 0.4, geom.size[1], geom.size[2]]


def _set_travel(spec, lay, o, loads, springs) -> None:
    limit = lay.travel_limit if o.travel_limit is None else o.travel_limit
    for c in lay.corners:
        joint = spec.joint(_n("travel", c))
        joint.limited = _ON[bool(o.travel_limits)]
        joint.range = [-limit, limit]
        joint.solref_limit, joint.solimp_limit = list(o.stop_solref), [*o.stop_solimp, 0.5, 2.0][:5]
        k, c_s = springs[c]
        joint.stiffness, joint.damping = [k, 0.0, 0.0], [c_s, 0.0, 0.0]   # linear terms only
        joint.springref = -loads[c] / k if k > 0 else 0.0   # spring carries the static load at q = 0


def _set_tyres(spec, name, lay, v, o, loads, g) -> None:
    if o.tyre == "contact":
        _set_contact_tyres(spec, name, lay, v, loads, g)
        return
    if o.tyre == "ring":
        _set_ring_tyres(spec, name, lay, v, o, loads, g)
        return
    k, b = _tyre(name, v)
    _, _, wheel_mass = _masses(name, v)
    for c in lay.corners:
        tyre = spec.actuator(_n("tyre", c))
        tyre.gainprm = np.r_[k, np.zeros(9)]
        tyre.biasprm = np.r_[loads[c] + wheel_mass[c] * g, -k, -b, np.zeros(7)]
        tyre.forcelimited = _ON[bool(o.unilateral_tyre)]
        tyre.forcerange = [0.0, TYRE_FORCE_MAX]
    damper = spec.actuator("road_damper")
    if damper is not None:
        damper.gainprm = np.r_[b, np.zeros(9)]


def _set_contact_tyres(spec, name, lay, v, loads, g) -> None:
    """Contact tier: each pair ``tyre_<c>`` is the tyre spring and damper, each road at its static deflection.

    MuJoCo's soft contact with a constant impedance ``d`` (``solimp`` ``dmin =
    dmax``, the default class) makes the wheel's acceleration ``(1 - d) a0 +
    d a_ref``: a spring-damper ``a_ref`` plus a virtual mass ``d/(1 - d)`` on
    everything else.  With the exact inverse mass (``diagexact``) and direct
    ``solref = (-K_p/M_w, -B/M_w)``, a wheel of mass ``(1 - d) M_w`` then
    moves exactly as ``M_w z'' = K_p r + B r' + (other forces)``, the point
    tyre's law, with ``r`` the penetration, except that it weighs ``(1 - d)
    M_w g`` (MuJoCo has no negative gravity compensation to restore ``d M_w
    g``).  The road sits at the static deflection ``(F_static - d M_w g) /
    K_p``, so the keyframe is at rest.  Bench: the integrator actuator ``road`` keeps the road height as
    MuJoCo state (force 0) and ``road_damper`` adds ``B_us dz_r`` (a mocap road
    has no velocity for the contact to see).
    """
    k, b = _tyre(name, v)
    _, _, wheel_mass = _masses(name, v)
    for c in lay.corners:
        pair = spec.pair(_n("tyre", c))
        d = float(pair.solimp[0])
        if pair.solimp[1] != d:
            raise SuspensionSimError(f"pair {pair.name!r}: the contact tyre needs a constant impedance "
                                     f"(solimp dmin = dmax), got {list(pair.solimp[:2])}", key="physics.tyre")
        pair.solref = [-k / wheel_mass[c], -b / wheel_mass[c]]
        wheel = spec.body(spec.geom(_n("tyre", c)).parent.name)
        wheel.mass = (1 - d) * wheel_mass[c]
        radius = float(spec.geom(_n("tyre", c)).size[0])
        centre = float(spec.site(_n("road_ref", c)).pos[2])
        road = spec.body(_n("road", c))
        road.pos = [road.pos[0], road.pos[1], centre - radius + (loads[c] + wheel.mass * g) / k]
    damper = spec.actuator("road_damper")
    if damper is not None:
        damper.gainprm = np.r_[b, np.zeros(9)]


def _set_ring_tyres(spec, name, lay, v, o, loads, g) -> None:
    """Ring tier: each tread joint is the tyre's spring and damper, its ring's contacts ``RING_STIFFNESS``
    times stiffer than the spring.

    The ring (mass ``m_t`` from the file: the tread band) hangs below the
    wheel, which keeps the plant's unsprung mass ``M_w``: on a road smooth
    at the ring's scale the ring follows the road, so the wheel moves as on
    the point tyre (the ring's inertia shows only in the road's force).  The
    tyre's damping (the bench's ``B_us``; 0 on the thesis cars) is the tread
    joint's, on the ring's velocity, which follows the road's.  Each thesis
    corner's heightfield ``road_<c>`` has ``road_length / road_grid + 1``
    columns, flat at height 0 (:func:`set_road_profile` lays the road); the
    bench's road is its plate.  Each road sits where its ring's contacts
    carry the static load with the tread joint at 0.
    """
    if o.timestep > RING_MAX_STEP:
        raise SuspensionSimError(f"the ring tyre needs a physics step <= {RING_MAX_STEP:g} s (its ring's mode), "
                                 f"got {o.timestep:g}", key="physics.timestep")
    k, b = _tyre(name, v)
    masses = _masses(name, v)[2]
    columns = int(round((o.road_length if o.road_window is None else o.road_window) / o.road_grid)) + 1
    k_c = RING_STIFFNESS * k * (RING_ON_PLATE if name == "quanser-bench" else 1.0)
    rings = {}
    for c in lay.corners:
        m_t = float(spec.body(_n("tread", c)).mass)
        joint = spec.joint(_n("tread", c))
        joint.stiffness, joint.damping = [k, 0.0, 0.0], [b, 0.0, 0.0]
        joint.springref = -(loads[c] + masses[c] * g) / k     # the spring pushes wheel up, ring down
        spec.pair(_n("tyre", c)).solref = [-k_c / m_t, -RING_DAMPING * 2.0 * np.sqrt(k_c * m_t) / m_t]
        field = spec.hfield(_n("road", c))
        if field is not None:    # the thesis cars' road strip; the bench's is a plate
            field.ncol, field.nrow = columns, 2
            field.size = [(columns - 1) * o.road_grid / 2, field.size[1], field.size[2], field.size[3]]
            field.userdata = np.zeros(2 * columns).tolist()   # flat at height 0
        road = spec.body(_n("road", c))
        radius = float(spec.geom(_n("tyre", c)).size[0])
        ring = spec.body(_n("tread", c))
        centre = float(spec.site(_n("road_ref", c)).pos[2]) + float(ring.pos[2])
        weight = loads[c] + (masses[c] + m_t) * g
        road.pos = [road.pos[0], road.pos[1], centre - radius + weight / k_c]   # a first guess: one contact
        rings[c] = m_t
    for _ in range(6):      # each ring's acceleration is affine in its road's height at fixed contacts
        m = spec.compile()
        d = mujoco.MjData(m)
        mujoco.mj_resetDataKeyframe(m, d, 0)
        mujoco.mj_forward(m, d)
        for c, m_t in rings.items():
            tyre = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, _n("tyre", c))
            touching = sum(tyre in (d.contact.geom1[j], d.contact.geom2[j]) for j in range(d.ncon))
            falling = float(d.qacc[m.jnt_dofadr[m.joint(_n("tread", c)).id]])
            road = spec.body(_n("road", c))
            road.pos = [road.pos[0], road.pos[1], road.pos[2] - m_t * falling / (touching * k_c)]


# what _set_rolling keeps of a body joint it moves behind surge
_JOINT_FIELDS = ("name", "type", "axis", "pos", "ref", "range", "limited", "stiffness", "springref", "damping",
                 "armature", "frictionloss", "margin", "solref_limit", "solimp_limit", "group")


def _set_rolling(spec, lay, o) -> None:
    """Rolling ring: the car rolls forward over still roads at ``o.speed``, its rings spinning with friction.

    * ``surge``, a slide along the world x axis, becomes the body's first
      joint (a slide after the pitch hinge would move the car along its
      pitched axis), with :data:`SURGE_ARMATURE`: a prescribed motion in
      the limit of infinite longitudinal inertia; no actuator (the control
      law's ctrl is untouched) and no new mode for RK4; it adds no inertia to
      the vertical dofs, which are orthogonal to it at the equilibrium.
    * ``spin_<c>``, a hinge about y at each ring's centre, after its tread
      slide; the ring carries :data:`SPIN_INERTIA`.
    * each pair ``tyre_<c>`` takes the friction of the default class
      ``tyre_rolling`` (condim, friction, solreffriction): along the road
      only (the first tangent of these contacts is the lateral axis); the
      cone is elliptic, ``impratio`` keeps the longitudinal tangent's
      regularization an isotropic cone's (``mjcf/quarter_car/README.md``).
    * the keyframe starts rolling: ``surge`` at ``o.speed``, each ring at
      ``o.speed / R_eff``, ``R_eff = R - delta / 2`` with ``delta`` its static
      contact's penetration (MuJoCo's contact point is midway through it).
    """
    m0 = spec.compile()
    key = spec.key("equilibrium")
    qpos0 = {m0.joint(j).name: key.qpos[m0.jnt_qposadr[j]] for j in range(m0.njnt)}
    body = spec.body("body")
    held = [{a: copy.copy(getattr(j, a)) for a in _JOINT_FIELDS} for j in body.joints]
    for j in held:
        spec.delete(spec.joint(j["name"]))
    body.add_joint(name="surge", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[1.0, 0.0, 0.0], armature=SURGE_ARMATURE)
    for j in held:   # the body's own joints again, after surge, as they were
        body.add_joint(**j)
    friction = spec.find_default("tyre_rolling").pair
    d0 = mujoco.MjData(m0)
    mujoco.mj_resetDataKeyframe(m0, d0, mujoco.mj_name2id(m0, mujoco.mjtObj.mjOBJ_KEY, "equilibrium"))
    mujoco.mj_forward(m0, d0)
    spin = {}
    for c in lay.corners:
        tread = spec.body(_n("tread", c))
        tread.add_joint(name=_n("spin", c), type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0.0, 1.0, 0.0])
        tread.inertia = [SPIN_INERTIA / 2, SPIN_INERTIA, SPIN_INERTIA / 2]   # a thin ring's
        pair = spec.pair(_n("tyre", c))
        pair.condim, pair.friction, pair.solreffriction = friction.condim, friction.friction, friction.solreffriction
        geom = m0.geom(_n("tyre", c)).id
        depth = [-d0.contact.dist[j] for j in range(d0.ncon) if geom in (d0.contact.geom1[j], d0.contact.geom2[j])]
        spin[_n("spin", c)] = o.speed / (float(m0.geom_size[geom, 0]) - np.mean(depth) / 2)
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    # MuJoCo regularizes an elliptic cone's tangent i by R_0 mu_0^2 / (mu_i^2 impratio): this impratio keeps
    # the longitudinal direction (the second tangent) as soft as an isotropic cone's, the lateral one free
    spec.option.impratio = (friction.friction[0] / friction.friction[1]) ** 2
    m = spec.compile()
    qpos, qvel = np.zeros(m.nq), np.zeros(m.nv)
    for j in range(m.njnt):
        qpos[m.jnt_qposadr[j]] = qpos0.get(m.joint(j).name, 0.0)
        qvel[m.jnt_dofadr[j]] = spin.get(m.joint(j).name, 0.0)
    qvel[m.jnt_dofadr[m.joint("surge").id]] = o.speed
    key.qpos, key.qvel = qpos, qvel


def surge_qpos(compiled: "CompiledModel") -> tuple[int, ...]:
    """The qpos address of a rolling car's ``surge`` (its x, m), or none: a view riding with the car zeroes it."""
    j = mujoco.mj_name2id(compiled.model, mujoco.mjtObj.mjOBJ_JOINT, "surge")
    return (int(compiled.model.jnt_qposadr[j]),) if j >= 0 else ()


def _set_struts(spec, name, lay, v, o, loads, springs) -> np.ndarray:
    """Set strut gains and limits; return the static feedforward ctrl per actuator."""
    ff = []
    for c, gain in zip(lay.corners, _gains(name, v)):
        strut = spec.actuator(_n("strut", c))
        strut.gainprm = np.r_[gain, np.zeros(9)]
        if o.actuator_lag is not None:
            strut.dyntype = _LAG_DYN[o.integrator]
            strut.dynprm = np.r_[o.actuator_lag, np.zeros(9)]
        limited = o.actuator_force_limit is not None
        strut.forcelimited = _ON[limited]
        if limited:
            strut.forcerange = [-o.actuator_force_limit, o.actuator_force_limit]
        carried = springs[c][0] > 0
        ff.append(0.0 if carried or gain == 0 else loads[c] / gain)
    return np.array(ff)


def _set_antiroll(spec, name, v) -> None:
    if name != "thesis-full":
        return
    track = 2 * v["b_c"]
    for tendon, key in (("antiroll_front", "K_bd"), ("antiroll_rear", "K_bt")):
        t = spec.tendon(tendon)
        t.stiffness = [v[key] / track ** 2, 0.0, 0.0]
        t.springlength = [0.0, 0.0]


# ---------------------------------------------------------------- compiled model

def compile_model(model_name: str, values: Mapping[str, float] | None = None,
                  options: PhysicsOptions = PhysicsOptions(), scene: bool = True) -> CompiledModel:
    """Compile :func:`build_spec` and record the plant-signal maps."""
    v = nominal_values(model_name, values)   # fills in what values leaves out, and checks it
    spec = build_spec(model_name, v, options, scene)
    m = spec.compile()
    lay, plant = _layout(model_name), get_model(model_name)
    aid = lambda n: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, n)
    roads = _road_ctrl(m, lay)
    bid = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, _n("road", c)) for c in lay.corners]
    mocap = tuple(int(m.body_mocapid[b]) if b >= 0 else -1 for b in bid)
    key = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_KEY, "equilibrium")
    ff = np.asarray(m.key_ctrl[key][[aid(_n("strut", c)) for c in lay.corners]])
    return CompiledModel(
        name=model_name, model=m, values=v, options=options, road_ctrl=roads,
        actuator_ctrl=tuple(aid(_n("strut", c)) for c in lay.corners), feedforward=ff,
        T=state_map(m, model_name, v), qpos_eq=m.key_qpos[key].copy(), key=key, road_mocap=mocap,
        road_base=np.array([m.body_pos[b] if b >= 0 else np.zeros(3) for b in bid]),
        states=plant.states, disturbances=plant.disturbances, actuators=plant.actuators)


def _road_ctrl(m: mujoco.MjModel, lay: _ModelTopology) -> tuple[tuple[int, ...], ...]:
    """The ctrl indices that take each corner's road input: the tyre (point tier) or the bench's
    road integrator, and the bench's road damper; none where a contact tyre's road is a mocap body."""
    aid = lambda n: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, n)
    extra = tuple(i for i in (aid("road"), aid("road_damper")) if i >= 0)
    return tuple(tuple(i for i in (aid(_n("tyre", c)),) if i >= 0) + extra for c in lay.corners)


def state_map(m: mujoco.MjModel, model_name: str, v: Mapping[str, float]) -> np.ndarray:
    """``T`` with ``x = T [qpos - qpos_eq; qvel; act]`` (linear in the angles)."""
    lay = _layout(model_name)
    nv, na = m.nv, m.na
    adr = lambda n: int(m.jnt_dofadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n)])
    xy = corner_positions(model_name, v)
    rows = []
    for c in lay.corners:   # wheel height: heave + y roll - x pitch + travel
        r = np.zeros(nv)
        r[adr("heave")] += 1.0
        r[adr(_n("travel", c))] += 1.0
        if "roll" in lay.angles:
            r[adr("roll")] += xy[c][1]
        if "pitch" in lay.angles:
            r[adr("pitch")] -= xy[c][0]
        rows.append(r)
    for j in ("heave", *lay.angles):
        r = np.zeros(nv)
        r[adr(j)] = 1.0
        rows.append(r)
    P = np.array(rows)
    if model_name == "quanser-bench":   # x = [z_s - z_us, z_s', z_us - z_r, z_us']
        zs, zus = P[1], P[0]
        z, za = np.zeros(nv), np.zeros(na)
        road = np.zeros(2 * nv + na)
        integrator = _road_ctrl(m, lay)[0][0]   # the actuator whose activation is the road height
        road[2 * nv + m.actuator_actadr[integrator]] = -1.0
        return np.array([np.r_[zs - zus, z, za], np.r_[z, zs, za], np.r_[zus, z, za] + road,
                         np.r_[z, zus, za]])
    Z = np.zeros_like(P)
    return np.hstack([np.block([[P, Z], [Z, P]]), np.zeros((2 * len(P), na))])


@dataclass(frozen=True)
class Probes:
    """Where a run's measured signals live in MuJoCo's arrays, per corner.

    Attributes
    ----------
    names : tuple of str
        Corner labels, in the plant's actuator order.
    wheel_x, wheel_y : tuple of float
        Wheel position relative to the body CoM (m, x forward, y left).
    heave_dof : int
        dof of the body's vertical motion.
    travel_qpos : tuple of int
        qpos address of each suspension travel (wheel relative to body, m).
    tyre_actuator, strut_actuator : tuple of int
        Actuator ids (tyre: -1 for a contact tyre, see :func:`tyre_forces`).
    tyre_static : ndarray
        Static tyre load (N) of each corner.
    tyre_stiffness : ndarray
        The tyre's stiffness (N/m) of each corner.
    strut_static : ndarray
        Static strut force (N) at equilibrium (0 where springs carry the weight).
    travel_limit : float or None
        Bump-stop position (m), None if the stops are off.
    force_limit : float or None
        Strut force limit (N).
    body_velocity : ndarray
        ``(n_corners, nv)``: vertical velocity of the body at each corner, small-angle.
    """

    names: tuple[str, ...]
    wheel_x: tuple[float, ...]
    wheel_y: tuple[float, ...]
    heave_dof: int
    travel_qpos: tuple[int, ...]
    tyre_actuator: tuple[int, ...]
    strut_actuator: tuple[int, ...]
    tyre_static: np.ndarray
    tyre_stiffness: np.ndarray
    strut_static: np.ndarray
    travel_limit: float | None
    force_limit: float | None
    body_velocity: np.ndarray


def probes(compiled: CompiledModel) -> Probes:
    """The :class:`Probes` of ``compiled``."""
    m, lay, o = compiled.model, _layout(compiled.name), compiled.options
    jid = lambda n: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n)
    xy = corner_positions(compiled.name, compiled.values)
    body_velocity = np.zeros((len(lay.corners), m.nv))
    for i, c in enumerate(lay.corners):
        body_velocity[i, m.jnt_dofadr[jid("heave")]] = 1.0
        if "roll" in lay.angles:
            body_velocity[i, m.jnt_dofadr[jid("roll")]] = xy[c][1]
        if "pitch" in lay.angles:
            body_velocity[i, m.jnt_dofadr[jid("pitch")]] = -xy[c][0]
    point = o.tyre == "point"
    tyres = tuple(idx[0] if point else -1 for idx in compiled.road_ctrl)
    struts = compiled.actuator_ctrl
    g = -float(m.opt.gravity[2])
    # a contact tyre carries the corner's load and wheel, a ring also itself (the wheel's subtree)
    wheels = {c: m.jnt_bodyid[jid(_n("travel", c))] for c in lay.corners}
    unsprung = ({c: m.body_subtreemass[b] for c, b in wheels.items()} if o.tyre == "ring" else
                _masses(compiled.name, compiled.values)[2])
    static = (np.array([m.actuator_biasprm[t, 0] for t in tyres]) if point else
              np.array([f + unsprung[c] * g for c, f in _corner_loads(compiled.name, compiled.values, g).items()]))
    limit = lay.travel_limit if o.travel_limit is None else o.travel_limit
    return Probes(
        names=lay.corners, wheel_x=tuple(xy[c][0] for c in lay.corners),
        wheel_y=tuple(xy[c][1] for c in lay.corners), heave_dof=int(m.jnt_dofadr[jid("heave")]),
        travel_qpos=tuple(int(m.jnt_qposadr[jid(_n("travel", c))]) for c in lay.corners),
        tyre_actuator=tyres, strut_actuator=struts,
        tyre_static=static, tyre_stiffness=np.full(len(lay.corners), _tyre(compiled.name, compiled.values)[0]),
        strut_static=np.array([m.key_ctrl[compiled.key][a] * m.actuator_gainprm[a, 0] for a in struts]),
        travel_limit=limit if o.travel_limits else None, force_limit=o.actuator_force_limit,
        body_velocity=body_velocity)


def reset_to_equilibrium(compiled: CompiledModel, data: mujoco.MjData) -> None:
    """Load the equilibrium keyframe (feedforward in ctrl) and run mj_forward."""
    mujoco.mj_resetDataKeyframe(compiled.model, data, compiled.key)
    mujoco.mj_forward(compiled.model, data)


def plant_state(compiled: CompiledModel, data: mujoco.MjData) -> np.ndarray:
    """The plant's state ``x = T s`` of ``data``."""
    s = np.r_[data.qpos - compiled.qpos_eq, data.qvel, data.act]
    return compiled.T @ s


def set_controls(compiled: CompiledModel, data: mujoco.MjData,
                 w: Sequence[float], u: Sequence[float]) -> None:
    """Set ctrl from the plant's disturbance ``w`` and actuator command ``u`` (+ feedforward).

    A thesis model's contact tyre takes the road height as the position of
    its mocap road (moved here); the bench's road velocity stays a ctrl, and
    :func:`step` moves its road plate.
    """
    for idx, wi in zip(compiled.road_ctrl, np.asarray(w, float)):
        data.ctrl[list(idx)] = wi
    data.ctrl[list(compiled.actuator_ctrl)] = np.asarray(u, float) + compiled.feedforward
    if compiled.options.tyre != "point" and not compiled.model.na:
        for i, wi in enumerate(np.asarray(w, float)):
            data.mocap_pos[compiled.road_mocap[i]] = compiled.road_base[i] + [0.0, 0.0, wi]


def follows_road(compiled: CompiledModel) -> bool:
    """Whether stepping must move a road surface between physics steps (the bench's contact tyre)."""
    return compiled.options.tyre != "point" and compiled.model.na > 0


def step(compiled: CompiledModel, data: mujoco.MjData, nstep: int = 1) -> None:
    """``mj_step`` ``nstep`` times; on the bench's contact tier, with its road plate moving.

    The bench's road height is its integrator's activation ``z_r`` (ctrl =
    road velocity).  Before each physics step the plate is put at ``z_r +
    h dz_r / 2``, the height at the middle of the step, which the contact
    then sees for the whole step.
    """
    m = compiled.model
    if not follows_road(compiled):
        mujoco.mj_step(m, data, nstep=nstep)
        return
    integrator = compiled.road_ctrl[0][0]
    mocap, base = compiled.road_mocap[0], compiled.road_base[0]
    adr = m.actuator_actadr[integrator]
    for _ in range(nstep):
        height = data.act[adr] + 0.5 * m.opt.timestep * data.ctrl[integrator]
        data.mocap_pos[mocap] = base + [0.0, 0.0, height]
        mujoco.mj_step(m, data)


def set_road_profile(compiled: CompiledModel, x: np.ndarray, heights: np.ndarray, floor: float = 0.0,
                     field: int = 0) -> None:
    """Ring tier: write the road ``heights`` (m) at road positions ``x`` (m) into heightfield ``field``.

    The profile is sampled at the heightfield's columns (linear
    interpolation, held flat beyond ``x``); MuJoCo's heightfield is then the
    piecewise-linear surface through those samples.  The heightfield's
    bottom is at road height ``floor`` (<= 0: potholes; the road body must
    then be lowered by ``-floor``, as :class:`suspension_sim.tyres.RoadDrive` does);
    it holds ``[floor, floor + elevation]``.
    """
    m = compiled.model
    size = m.hfield_size[field]
    columns, rows = m.hfield_ncol[field], m.hfield_nrow[field]
    grid = np.linspace(-size[0], size[0], columns)
    sampled = np.interp(grid, np.asarray(x, float), np.asarray(heights, float)) - floor
    if sampled.min() < 0 or sampled.max() > size[2]:
        raise SuspensionSimError(f"road heights span [{sampled.min() + floor:g}, {sampled.max() + floor:g}] m; "
                                 f"the ring tier's heightfield holds [{floor:g}, {floor + size[2]:g}] m", key="road")
    start = m.hfield_adr[field]
    m.hfield_data[start:start + rows * columns] = np.tile(sampled / size[2], rows)


def road_columns(compiled: CompiledModel, field: int = 0) -> np.ndarray:
    """Ring tier: the road positions (m) of heightfield ``field``'s columns."""
    size, columns = compiled.model.hfield_size[field], compiled.model.hfield_ncol[field]
    return np.linspace(-size[0], size[0], columns)


def road_length_columns(options: PhysicsOptions) -> np.ndarray:
    """Ring tier: the road positions (m) of the columns of the whole ``road_length`` (those of
    :func:`road_columns` when the heightfield holds it all, ``road_window`` None)."""
    columns = int(round(options.road_length / options.road_grid)) + 1
    half = (columns - 1) * options.road_grid / 2
    return np.linspace(-half, half, columns)


def set_road_position(compiled: CompiledModel, data: mujoco.MjData, x: float) -> None:
    """Ring tier: move every corner's road under the car so that its wheel is over road position ``x`` (m)."""
    for mocap, base in zip(compiled.road_mocap, compiled.road_base):
        data.mocap_pos[mocap] = base + [-x, 0.0, 0.0]


def tyre_forces(compiled: CompiledModel, data: mujoco.MjData) -> np.ndarray:
    """Vertical tyre force of each corner (N, >= 0 pushing up; 0 when the wheel is airborne).

    Point tier: the tyre actuator's force.  Contact tier: the normal forces
    of the contacts of corner ``c``'s tyre geom (plus the bench's road damper).
    Ring tier: the ring's contact forces, which ripple with the
    heightfield's grid.
    """
    m = compiled.model
    if compiled.options.tyre == "point":
        return np.array([sum(data.actuator_force[i] for i in idx) for idx in compiled.road_ctrl])
    out = np.zeros(len(compiled.road_mocap))
    gid = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, _n("tyre", c)) for c in _layout(compiled.name).corners]
    wrench = np.zeros(6)
    for j in range(data.ncon):
        geoms = (data.contact.geom1[j], data.contact.geom2[j])
        for i, g in enumerate(gid):
            if g in geoms:   # the normal points from geom1 to geom2; the force pushes them apart
                mujoco.mj_contactForce(m, data, j, wrench)
                side = -1.0 if geoms[0] == g else 1.0
                out[i] += side * wrench[0] * data.contact.frame[j, 2]
    damper = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, "road_damper")
    if damper >= 0:
        out[0] += data.actuator_force[damper]
    return out


def sync_road_visual(compiled: CompiledModel, data: mujoco.MjData) -> None:
    """Move the road mocap patches to the current road heights (visual only)."""
    for i, (mocap, idx) in enumerate(zip(compiled.road_mocap, compiled.road_ctrl)):
        if mocap < 0:
            continue
        height = data.act[0] if compiled.model.na else data.ctrl[idx[0]]
        data.mocap_pos[mocap] = compiled.road_base[i] + [0, 0, height]


def transition_fd(compiled: CompiledModel, eps: float = 1e-6,
                  ctrl_eps: float = 1e-3) -> tuple[np.ndarray, np.ndarray]:
    """``mujoco.mjd_transitionFD`` at the equilibrium keyframe, in MuJoCo's coordinates.

    MuJoCo 4.0.1's ``mjd_transitionFD`` refuses RK4 ("RK4 integrator is not
    supported"), so this linearizes one step of semi-implicit Euler with
    implicit joint damping switched off (``mjDSBL_EULERDAMP``), whose map from
    the continuous dynamics is known exactly (see :func:`linearize`).  The
    model's own options are restored afterwards.  ``ctrl_eps`` (N, m or m/s)
    perturbs the controls: larger than ``eps`` because the dynamics are affine
    in ctrl and a 1e-6 N force is lost in round-off; it must keep the tyres
    in contact (1e-3 m of road height changes a tyre force by ~175 N).
    """
    m = compiled.model
    saved = (m.opt.integrator, m.opt.disableflags)
    m.opt.integrator = mujoco.mjtIntegrator.mjINT_EULER
    m.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_EULERDAMP
    try:
        d = mujoco.MjData(m)
        reset_to_equilibrium(compiled, d)
        n = 2 * m.nv + m.na
        A, B = np.zeros((n, n)), np.zeros((n, m.nu))
        mujoco.mjd_transitionFD(m, d, eps, True, A, None, None, None)
        mujoco.mjd_transitionFD(m, d, ctrl_eps, True, None, B, None, None)
    finally:
        m.opt.integrator, m.opt.disableflags = saved
    return A, B


def linearize(compiled: CompiledModel, eps: float = 1e-6,
              ctrl_eps: float = 1e-3) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Continuous-time ``(A, B1, B2)`` in the plant's coordinates, at the equilibrium keyframe.

    From :func:`transition_fd`.  Semi-implicit Euler advances
    ``v+ = v + h a(q, v, act, u)``, ``act+ = act + h act'``, ``q+ = q + h v+``,
    so the velocity and activation rows of the step Jacobian, less identity,
    over ``h``, are exactly the continuous Jacobians; ``q' = v`` (no quaternions
    here).  Mapped by ``T``: ``A = T A_mj T^+``, ``B1[:, j] = T sum(B_mj[:,
    road_ctrl[j]])``, ``B2 = T B_mj[:, actuator_ctrl]``.  ``T^+`` is exact because
    ``ker T`` (a uniform shift of bench and road) is invariant.
    """
    Ad, Bd = transition_fd(compiled, eps, ctrl_eps)
    m = compiled.model
    nv, h = m.nv, m.opt.timestep
    A = (Ad - np.eye(len(Ad))) / h
    B = Bd / h
    A[:nv] = 0.0
    A[:nv, nv:2 * nv] = np.eye(nv)
    B[:nv] = 0.0
    return _to_plant(compiled, A, B)


def step_jacobians(compiled: CompiledModel, eps: float = 1e-6,
                   ctrl_eps: float = 1e-3) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Discrete ``(A, B1, B2)`` of one ``mj_step`` with the model's own integrator (RK4).

    Centred finite differences of ``mj_step`` about the equilibrium keyframe
    (what ``mjd_transitionFD`` would return if it supported RK4), in the
    plant's coordinates.  Compare with :func:`discretize`: the two differ by
    RK4's truncation, ``(A h)^5 / 5!`` (~2.5e-7 relative at 1 ms here).
    """
    m = compiled.model
    d = mujoco.MjData(m)
    nv, na, nu = m.nv, m.na, m.nu
    n = 2 * nv + na

    def step(ds: np.ndarray, du: np.ndarray) -> np.ndarray:
        reset_to_equilibrium(compiled, d)
        d.qpos += ds[:nv]
        d.qvel += ds[nv:2 * nv]
        d.act += ds[2 * nv:]
        d.ctrl += du
        mujoco.mj_step(m, d)
        return np.r_[d.qpos, d.qvel, d.act]

    cols = lambda k, f, h: np.column_stack([(f(h * e) - f(-h * e)) / (2 * h) for e in np.eye(k)])
    A = cols(n, lambda ds: step(ds, np.zeros(nu)), eps)
    B = cols(nu, lambda du: step(np.zeros(n), du), ctrl_eps)
    return _to_plant(compiled, A, B)


def _to_plant(compiled: CompiledModel, A: np.ndarray, B: np.ndarray):
    T = compiled.T
    B1 = np.column_stack([T @ B[:, list(idx)].sum(axis=1) for idx in compiled.road_ctrl])
    return T @ A @ np.linalg.pinv(T), B1, T @ B[:, list(compiled.actuator_ctrl)]


def discretize(plant: Plant, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Zero-order-hold discretization ``(Ad, B1d, B2d)`` of ``plant`` (matrix exponential)."""
    n1 = plant.B1.shape[1]
    Ad, Bd = zoh(plant.A, np.hstack([plant.B1, plant.B2]), dt)
    return Ad, Bd[:, :n1], Bd[:, n1:]
