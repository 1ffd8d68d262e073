"""The runner's static-law loop in C (``_closedloop.c``), through ctypes.

Each simulation is one :class:`mujoco.MjData`, as in a persistent
``mujoco.batch.Batch``; the C loop steps it with MuJoCo's own ``mj_step``
and applies the folded law between control samples, so no Python runs
between physics steps.  ctypes releases the GIL for the call, so threads run
disjoint groups of simulations on the cores.

On a contact tyre tier the loop also moves each simulation's road as
:class:`~suspension_sim.tyres.RoadDrive` moves it on ``Batch`` (the roads'
heights; the ring's windows of road into its own heightfields and its
strips' mocap bodies; one ``mj_forward`` a control step for the sensors;
the ring's depth guard), so the two engines give the same trajectories,
bit for bit where the law's sums are (``tests/test_tyres.py``,
``tests/test_tyres_rolling.py``).  What needs Python (a rolling
car off its track, a rolling ring that may have sunk too deep) ends a
simulation's C call with an event the runner answers.

The extension is optional (``setup.py``); :func:`unavailable` says why it
cannot be used, and the runner then uses its numpy loop.

Limit: MuJoCo warnings (divergence, bad accelerations, which reset a
simulation) are seen here as in ``Batch``, but a MuJoCo *error*
(``mju_error``, e.g. an exhausted arena) inside the C loop would end the
process, where ``Batch`` reports it per simulation.  None of the shipped
models can raise one in ``mj_step``; a model that might should run with
``engine="batch"``.
"""
from __future__ import annotations

import copy
import ctypes
import importlib
from concurrent.futures import ThreadPoolExecutor

import mujoco
import numpy as np

_P = ctypes.POINTER
_D = _P(ctypes.c_double)
_I = _P(ctypes.c_int)


_F = _P(ctypes.c_float)


class _SimRoad(ctypes.Structure):
    _fields_ = [("mocap_pos", _D), ("sensordata", _D), ("cells", _P(_F)), ("profile", _P(_F))]


class _Sim(ctypes.Structure):
    _fields_ = [("m", ctypes.c_void_p), ("d", ctypes.c_void_p), ("qpos", _D), ("qvel", _D), ("act", _D),
                ("ctrl", _D), ("force", _D), ("length", _D), ("road", _P(_SimRoad))]


class _Road(ctypes.Structure):
    _fields_ = [("forward", ctypes.c_void_p)] + [(n, ctypes.c_int) for n in (
        "ncorner", "vertical", "ramp", "rolling", "windowed", "nrows", "width", "nsensor", "stride", "pad", "surge_q",
        "surge_v")] + [(n, ctypes.c_double) for n in ("h", "half", "start", "speed", "deepest")] + [
        (n, _I) for n in ("mocap", "at_tread", "at_length", "window")] + [
        (n, _D) for n in ("columns", "heights", "x0", "z", "fraction", "rest", "rec_sensors")] + [
        (n, _I) for n in ("event", "resume", "laid", "override_k", "override_j0")] + [("sunk", _D)]

ROAD_SCALARS = ("ncorner", "vertical", "ramp", "rolling", "windowed", "nrows", "width", "nsensor", "stride", "pad",
                "surge_q", "surge_v", "h", "half", "start", "speed", "deepest")
ROAD_INTS = ("mocap", "at_tread", "at_length", "window")
ROAD_DOUBLES = ("columns", "heights", "x0", "z", "fraction", "rest")


class _Loop(ctypes.Structure):
    _fields_ = [("step", ctypes.c_void_p), ("get_state", ctypes.c_void_p), ("time_sig", ctypes.c_int),
                ("N", ctypes.c_int), ("nsub", ctypes.c_int),
                ("nsim", ctypes.c_int), ("nq", ctypes.c_int), ("nv", ctypes.c_int), ("na", ctypes.c_int),
                ("nctrl", ctypes.c_int), ("nact", ctypes.c_int), ("nx", ctypes.c_int),
                ("check_every", ctypes.c_int), ("dt", ctypes.c_double), ("runaway", ctypes.c_double),
                ("command_limit", ctypes.c_double),
                ("F", _D), ("c", _D), ("s_offset", _D), ("T", _D), ("rec_s", _D), ("rec_ctrl", _D),
                ("rec_force", _D), ("rec_length", _D), ("stopped_at", _I), ("reason", _I), ("road", _P(_Road))]


class MujocoInternals:
    """The one place that reaches past MuJoCo's public Python API, for the C loop.

    The loop needs the C functions ``mj_step``, ``mj_forward`` and ``mj_getState`` of the very
    ``libmujoco`` the bindings loaded (a second copy of the library would be a
    different MuJoCo), and the C addresses of ``MjModel``/``MjData``.  The
    bindings expose neither publicly (checked in MuJoCo 4.1: no library
    handle, path or function-pointer API; ``mujoco.HEADERS_DIR`` is for
    compiling, not loading), so this class uses two private names:

    * ``mujoco._functions``, the bindings' own extension module: it links
      libmujoco, so ``dlsym`` on it finds the functions in that library;
    * ``MjModel._address`` / ``MjData._address`` (the struct's C address).

    If a MuJoCo release drops either, :meth:`load` raises ``ImportError``
    naming it, the runner falls back to its numpy loop (:func:`unavailable`
    says why), and ``tests/test_compiled.py`` fails.
    """

    def __init__(self, library: ctypes.CDLL):
        self.mj_step = ctypes.cast(library.mj_step, ctypes.c_void_p)
        self.mj_forward = ctypes.cast(library.mj_forward, ctypes.c_void_p)
        self.mj_getState = ctypes.cast(library.mj_getState, ctypes.c_void_p)

    @classmethod
    def load(cls) -> "MujocoInternals":
        """Find MuJoCo's C functions in the library the bindings loaded."""
        path = getattr(getattr(mujoco, "_functions", None), "__file__", None)
        if path is None:
            raise ImportError(f"mujoco {mujoco.__version__} has no mujoco._functions extension module: "
                              "the compiled loop cannot find mj_step")
        try:
            return cls(ctypes.CDLL(path))
        except AttributeError as exc:     # a symbol ctypes cannot find
            raise ImportError(f"mujoco {mujoco.__version__}: {exc}") from None

    @staticmethod
    def address(struct: mujoco.MjModel | mujoco.MjData) -> int:
        """The C address of an ``MjModel`` or ``MjData``."""
        try:
            return int(struct._address)
        except AttributeError:
            raise ImportError(f"mujoco {mujoco.__version__}: {type(struct).__name__} has no _address; "
                              "the compiled loop cannot pass it to C") from None


def _load() -> tuple[ctypes.CDLL | None, MujocoInternals | None, str]:
    try:
        module = importlib.import_module("suspension_sim._closedloop")
    except ImportError as exc:
        return None, None, f"the C extension is not built ({exc}); reinstall with a C compiler"
    lib = ctypes.CDLL(module.__file__)
    lib.cl_run.argtypes = [_P(_Loop), _P(_Sim), ctypes.c_int, ctypes.c_int, ctypes.c_int, ctypes.c_int]
    lib.cl_run.restype = ctypes.c_int
    for name in ("cl_sizeof_loop", "cl_sizeof_sim"):
        getattr(lib, name).restype = ctypes.c_size_t
    if lib.cl_sizeof_loop() != ctypes.sizeof(_Loop) or lib.cl_sizeof_sim() != ctypes.sizeof(_Sim):
        return None, None, "the C extension's structs do not match compiled.py; rebuild it"
    try:
        internals = MujocoInternals.load()
        MujocoInternals.address(mujoco.MjModel.from_xml_string("<mujoco/>"))
    except ImportError as exc:
        return None, None, str(exc)
    return lib, internals, ""


_LIB, _MUJOCO, _WHY = _load()


def unavailable() -> str:
    """Why the compiled loop cannot run here, or ``""`` if it can."""
    return _WHY


def _ptr(a: np.ndarray, kind=_D):
    return a.ctypes.data_as(kind)


class CompiledSims:
    """One :class:`mujoco.MjData` per model, at its equilibrium keyframe, and the C loop over them.

    Parameters
    ----------
    models : list of mujoco.MjModel
    key : int
        The keyframe to reset to.
    threads : int
        Threads to split the simulations over.
    """

    def __init__(self, models: list[mujoco.MjModel], key: int, threads: int):
        if _WHY:
            raise RuntimeError(_WHY)
        # a model shared by two simulations is copied: the ring tier writes each one's heightfields
        seen: set[int] = set()
        models = [m if id(m) not in seen and not seen.add(id(m)) else copy.copy(m) for m in models]
        self.models = models
        self.datas = [mujoco.MjData(m) for m in models]
        for m, d in zip(models, self.datas):
            mujoco.mj_resetDataKeyframe(m, d, key)
            _forward(m, d)
        self.threads = max(1, min(threads, len(models)))
        self._sims = (_Sim * len(models))()
        for s, m, d in zip(self._sims, models, self.datas):
            s.m, s.d = MujocoInternals.address(m), MujocoInternals.address(d)
            s.qpos, s.qvel, s.act, s.ctrl = _ptr(d.qpos), _ptr(d.qvel), _ptr(d.act), _ptr(d.ctrl)
            s.force, s.length = _ptr(d.actuator_force), _ptr(d.actuator_length)

    def set_state_offsets(self, s0: np.ndarray) -> None:
        """Add ``s0`` (``(nsim, nq + nv + na)``) to ``[qpos; qvel; act]``, then forward."""
        if s0.shape[0] != len(self.datas):
            raise ValueError(f"initial state has {s0.shape[0]} rows for {len(self.datas)} simulations")
        for m, d, row in zip(self.models, self.datas, s0):
            d.qpos[:] += row[:m.nq]
            d.qvel[:] = row[m.nq:m.nq + m.nv]
            d.act[:] += row[m.nq + m.nv:]
            _forward(m, d)

    def raw_states(self) -> np.ndarray:
        """``[qpos; qvel; act]`` of every simulation, ``(nsim, nq + nv + na)``."""
        return np.array([np.concatenate([d.qpos, d.qvel, d.act]) for d in self.datas])

    def warnings(self) -> np.ndarray:
        """``(nsim, mjNWARNING)`` warning counters."""
        return np.array([[w.number for w in d.warning] for d in self.datas])

    def sensordata(self) -> np.ndarray:
        """``(nsim, nsensordata)``: every simulation's sensors now."""
        return np.array([d.sensordata for d in self.datas])

    def loop(self, *, N, nsub, dt, runaway, command_limit, check_every, F, c, s_offset, T, rec_s, rec_ctrl,
             rec_force, rec_length, road: dict | None = None, on_event=None) -> "_Run":
        """Bind the arrays of one run; :meth:`_Run.run` then steps samples ``[k0, k1)``.

        ``road``: a contact tier's road (:meth:`~suspension_sim.tyres.RoadDrive.compiled_road`, with
        ``rec_sensors``, ``(N, nsim, nsensordata)``, the record of each step's sensors); ``on_event(run, i,
        kind, k)`` is then called for what the loop leaves to Python, before simulation ``i`` goes on from
        sample ``k``: ``kind`` 2, its car is off its track at sample ``k`` (set ``run.override_k[i] = k`` and
        ``run.override_j0[i]`` to its window); 1, guard its ring after step ``k - 1`` (set
        ``run.stopped_at[i] = k``, ``run.reason[i] = 6`` and ``run.sunk[i]`` if it sank too deep).
        """
        m = self.models[0]
        return _Run(self, N=N, nsub=nsub, dt=dt, runaway=runaway, command_limit=command_limit,
                    check_every=check_every,
                    nq=m.nq, nv=m.nv, na=m.na, nctrl=m.nu, nx=T.shape[1],
                    arrays=dict(F=F, c=c, s_offset=s_offset, T=T, rec_s=rec_s, rec_ctrl=rec_ctrl,
                                rec_force=rec_force, rec_length=rec_length), road=road, on_event=on_event)


def _forward(m: mujoco.MjModel, d: mujoco.MjData) -> None:
    """``mj_forward`` with the checks ``Batch.forward`` and ``Batch.reset`` make: a bad state warns and
    MuJoCo resets it, as it would in ``Batch``."""
    mujoco.mj_checkPos(m, d)
    mujoco.mj_checkVel(m, d)
    mujoco.mj_forward(m, d)
    mujoco.mj_checkAcc(m, d)


def _wait_all(jobs) -> None:
    """Wait for every job, through any Ctrl-C: their C threads write into arrays Python would free.
    Then raise the interrupt, if there was one."""
    interrupted = False
    for job in jobs:
        while True:
            try:
                job.result()
                break
            except KeyboardInterrupt:
                interrupted = True
    if interrupted:
        raise KeyboardInterrupt


def _checked(name: str, a: np.ndarray, dtype) -> np.ndarray:
    if not (a.flags.c_contiguous and a.dtype == dtype):
        raise ValueError(f"{name} must be C-contiguous {np.dtype(dtype).name}")
    return a


class _Run:
    def __init__(self, sims: CompiledSims, *, N, nsub, dt, runaway, command_limit, check_every, nq, nv, na,
                 nctrl, nx, arrays, road=None, on_event=None):
        n = len(sims.models)
        self.sims = sims
        for name, a in arrays.items():
            _checked(name, a, np.float64)
        self.arrays = arrays     # kept alive while C holds their addresses
        self.stopped_at = np.full(n, -1, np.intc)
        self.reason = np.zeros(n, np.intc)
        L = _Loop(step=_MUJOCO.mj_step, get_state=_MUJOCO.mj_getState,
                  time_sig=int(mujoco.mjtState.mjSTATE_TIME), N=N, nsub=nsub, nsim=n, nq=nq, nv=nv,
                  na=na, nctrl=nctrl, nact=nctrl, nx=nx, check_every=check_every, dt=dt, runaway=runaway,
                  command_limit=command_limit)
        for name, a in arrays.items():
            setattr(L, name, _ptr(a))
        L.stopped_at, L.reason = _ptr(self.stopped_at, _I), _ptr(self.reason, _I)
        self.road, self.on_event = None, on_event
        if road is not None:
            self._bind_road(L, road, n)
        self.L = L
        t = sims.threads
        bounds = np.linspace(0, n, t + 1).round().astype(int)
        self.groups = [(int(a), int(b)) for a, b in zip(bounds[:-1], bounds[1:]) if b > a]
        self.pool = ThreadPoolExecutor(len(self.groups)) if len(self.groups) > 1 else None

    def _bind_road(self, L: _Loop, road: dict, n: int) -> None:
        """A contact tier's road (:meth:`CompiledSims.loop`) into ``L`` and each simulation's ``_Sim``."""
        R = _Road(forward=_MUJOCO.mj_forward, **{k: road[k] for k in ROAD_SCALARS})
        kept = {k: _checked(k, road[k], np.intc) for k in ROAD_INTS}
        kept |= {k: _checked(k, road[k], np.float64) for k in ROAD_DOUBLES + ("rec_sensors",)}
        self.event, self.resume = np.zeros(n, np.intc), np.zeros(n, np.intc)
        self.laid, self.override_k = np.full(n, -1, np.intc), np.full(n, -1, np.intc)
        self.override_j0, self.sunk = np.zeros(n, np.intc), np.zeros(n)
        for k in ("event", "resume", "laid", "override_k", "override_j0", "sunk"):
            kept[k] = getattr(self, k)
        for k, a in kept.items():
            setattr(R, k, _ptr(a, _I if a.dtype == np.intc else _D))
        self.road = (R, kept, [])   # kept alive while C holds their addresses
        for s, d, cells, roads in zip(self.sims._sims, self.sims.datas, road["cells"], road["roads"]):
            cells = [_checked("cells", c, np.float32) for c in cells]
            roads = [_checked("roads", r, np.float32) for r in roads]
            at = (_F * max(len(cells), 1))(*[_ptr(c, _F) for c in cells])
            of = (_F * max(len(roads), 1))(*[_ptr(r, _F) for r in roads])
            sim_road = _SimRoad(mocap_pos=_ptr(d.mocap_pos), sensordata=_ptr(d.sensordata),
                                cells=ctypes.cast(at, _P(_F)), profile=ctypes.cast(of, _P(_F)))
            self.road[2].append((cells, roads, at, of, sim_road))
            s.road = ctypes.pointer(sim_road)
        L.road = ctypes.pointer(R)

    def run(self, k0: int, k1: int) -> None:
        """Control samples ``[k0, k1)`` of every simulation (``k1 <= N + 1``)."""
        L, sims = ctypes.byref(self.L), self.sims._sims
        if self.pool is None:
            _LIB.cl_run(L, sims, 0, len(sims), k0, k1)
        else:   # each job holds this _Run, so its arrays outlive the threads that write them
            _wait_all([self.pool.submit(self._run_group, L, sims, a, b, k0, k1) for a, b in self.groups])
        if self.road is None:
            return
        while self.event.any():   # what the loop left to Python, a simulation at a time
            for i in np.flatnonzero(self.event).tolist():
                kind, k = int(self.event[i]), int(self.resume[i])
                self.event[i] = 0
                self.on_event(self, i, kind, k)
                _LIB.cl_run(L, sims, i, i + 1, k, k1)

    def _run_group(self, L, sims, i0, i1, k0, k1) -> None:
        _LIB.cl_run(L, sims, i0, i1, k0, k1)

    def close(self) -> None:
        """End the threads; every job has finished by now (:meth:`run` waits for them)."""
        if self.pool is not None:
            self.pool.shutdown(wait=False)
