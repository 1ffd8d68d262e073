"""The fixed-step closed loop, over a batch of simulations at C speed.

Every simulation of a batch is one parameter point (nominal and polytope
vertices) of one model, stepped together by :class:`mujoco.batch.Batch`.
The controller runs every ``control_step``, a whole multiple ``nsub`` of
the physics step: it reads the plant state at the sample, and its command
is held (zero-order hold, optionally one sample late) over the next
``nsub`` physics steps, which one ``Batch.step(nstep=nsub)`` runs at C
speed.  The road is sampled at the same instants and held likewise (the
bench's road stage, a velocity input, moves at the constant speed that
reaches each sample's height exactly).  Signals are recorded at the control
rate; forces are those MuJoCo applied in the last physics step of each
interval.

A simulation whose state becomes non-finite or exceeds ``runaway``, whose
command (any ctrl value) becomes non-finite or exceeds ``command_limit``, or
that MuJoCo reset after a warning (its clock went back), is stopped at the
first such control sample, on either engine, and reported; the others go on.
"""
from __future__ import annotations

import copy
import os
from dataclasses import dataclass, field, replace

import mujoco
import mujoco.batch
import numpy as np

from . import compiled, tyres
from .actuator import ActuatorSettings, ActuatorStage
from .controllers import Controller
from .errors import SuspensionSimError
from .model import CompiledModel



@dataclass(frozen=True)
class LoopSettings:
    """Rates and the controller's view of the plant.

    Attributes
    ----------
    duration : float
        Simulated seconds.
    control_step : float
        Seconds between controller samples; a whole multiple of the physics step.
    delay : bool
        Apply each command one control sample late.
    controller_start : float
        Time (s) from which the controller acts; before it the command is 0.
    noise : float or tuple of float
        Standard deviation of Gaussian noise on each measured signal.
    seed : int
        Seed of the noise.
    runaway : float
        A simulation with ``|x_i| > runaway`` (m, m/s, rad) is stopped.
    command_limit : float
        A simulation whose ctrl (strut commands in N, road inputs) is non-finite or past
        ``command_limit`` in magnitude is stopped before it is applied: 1e8 N is 10^4 times any
        shipped model's static force, and MuJoCo itself zeroes a ctrl past 1e10.
    """

    duration: float
    control_step: float
    delay: bool = False
    controller_start: float = 0.0
    noise: float | tuple[float, ...] = 0.0
    seed: int = 0
    runaway: float = 100.0
    command_limit: float = 1e8

    @property
    def samples(self) -> int:
        """``N``, the control samples of a run: ``duration / control_step`` (a scenario checks it is whole)."""
        return int(round(self.duration / self.control_step))


@dataclass(frozen=True)
class Status:
    ok: bool
    stopped_at: float | None = None
    reason: str = ""


@dataclass
class Trajectories:
    """A batch's recorded signals, at the control rate, ``(nsim, samples, ...)``.

    ``t`` has ``N + 1`` samples; states (``x``, ``qpos``, ``qvel``, ``act``)
    are at each of them; inputs (``road``, ``command``, ``ctrl``,
    ``rate_limited``) hold over ``[t_k, t_{k+1})`` and forces
    (``strut_force``, ``tyre_force``, ``tyre_length``) are those of the last
    physics step of that interval; they have ``N`` samples.  ``command`` is
    the controller's output, ``ctrl`` the strut ctrl after rate limit,
    faults and feedforward.  ``road`` is ``(N, n_road)``, shared.
    """

    labels: list[str]
    parameters: list[dict]
    physics_step: float
    control_step: float
    t: np.ndarray
    x: np.ndarray
    qpos: np.ndarray
    qvel: np.ndarray
    act: np.ndarray
    road: np.ndarray
    command: np.ndarray
    ctrl: np.ndarray
    strut_force: np.ndarray
    tyre_force: np.ndarray
    tyre_length: np.ndarray
    rate_limited: np.ndarray
    status: list[Status] = field(default_factory=list)
    interrupted: bool = False   # Ctrl-C: the records stop where the run did
    engine: str = "batch"       # who stepped it: "compiled" or "batch" (see run_batch)

    @property
    def nsim(self) -> int:
        return len(self.labels)


def substeps(control_step: float, physics_step: float) -> int:
    """``control_step / physics_step``, which must be a whole number >= 1."""
    n = round(control_step / physics_step)
    if n < 1 or abs(n * physics_step - control_step) > 1e-9 * control_step:
        raise SuspensionSimError(f"control step {control_step:g} s is not a whole multiple of the "
                                 f"physics step {physics_step:g} s", key="timing.control_step")
    if n > _MAX_INT:
        raise SuspensionSimError(f"control step {control_step:g} s is {n:.3g} physics steps of {physics_step:g} s, "
                                 f"past {_MAX_INT}", key="timing.control_step")
    return n


_MAX_INT = 2 ** 31 - 1   # the C loop counts samples and physics steps in int


def road_controls(compiled: CompiledModel, heights: np.ndarray, dt: float) -> np.ndarray:
    """ctrl values of each road input per control step, ``(N, n_road)``.

    Thesis models take the height at the start of the step; the bench's
    road stage takes the velocity whose exact integral over the step is the
    height increment.
    """
    if compiled.name == "quanser-bench":
        return np.diff(heights, axis=0) / dt
    return heights[:-1]


_CHECK_EVERY = 1   # control samples between divergence checks: every one (the first bad sample stops)


class _Gate:
    """Cheap per-sample tests for the numpy loops: when one fails, the full checks find who and why.

    ``||s_T||_2 <= bound`` implies ``|x_i| <= runaway`` (``bound = runaway / max ||T||_inf``), ``s_T`` the
    entries of ``s`` that ``T`` reads (not, say, a rolling car's travel or wheel spin, which grow with time);
    the ctrl's 2-norm bounds its largest entry; the clocks' sum is each alive clock at ``t`` plus the stopped
    ones (a reset clock restarts at 0, at least one physics step behind).  NaN or inf anywhere in ``s``
    fails every test.
    """

    def __init__(self, sim, settings):
        norm = float(np.abs(sim.T).sum(axis=2).max(initial=0.0))
        bound = settings.runaway / norm if norm > 0 else np.inf
        # 1 where T reads an entry of s; elsewhere 1e-200, which adds nothing to the test below 1e90 but lets
        # an inf there fail it (0 * inf would be NaN, and warn)
        self.read = np.where(np.abs(sim.T).sum(axis=(0, 1)) > 0, 1.0, 1e-200)
        self.state2 = min(bound * bound, 1e300)
        self.ctrl2 = min(settings.command_limit ** 2, 1e300)
        self.slack = 0.5 * sim.physics_step
        self.time = sim.time.reshape(-1)
        self.alive, self.frozen = sim.nsim, 0.0
        self.rows = None   # the alive simulations, once some have stopped

    def update(self, alive) -> None:
        """After a full check: the stopped simulations are left out, and their clocks no longer move."""
        self.alive = int(alive.sum())
        self.frozen = float(self.time[~alive].sum())
        self.rows = None if alive.all() else np.flatnonzero(alive)

    def _flat(self, a: np.ndarray) -> np.ndarray:
        return a.reshape(-1) if self.rows is None else a[self.rows].reshape(-1)

    def states(self, s: np.ndarray, t: float) -> bool:
        """``s`` (nsim, ns) at time ``t``: certainly within the runaway bound, and no clock reset."""
        s = s if self.rows is None else s[self.rows]
        return bool(np.vdot(s * self.read, s) <= self.state2) and \
            abs(self.time.sum() - self.alive * t - self.frozen) <= self.slack

    def ctrl(self, c: np.ndarray) -> bool:
        """``c`` (nsim, nctrl): certainly finite and within the command limit."""
        f = self._flat(c)
        return bool(np.dot(f, f) <= self.ctrl2)


def _state_slice(qpos: np.ndarray, n: int) -> np.ndarray | None:
    """``[qpos; qvel; act]`` of every simulation as one view of the batch's state rows, if contiguous.

    ``Batch.bind`` gives state fields as views of the rows, which follow
    ``mjtState`` order (time, qpos, qvel, act, ...); None if that ever changes.
    """
    rows = qpos.base
    if rows is None or rows.ndim != 2 or rows.dtype != qpos.dtype:
        return None
    start = (qpos.__array_interface__["data"][0] - rows.__array_interface__["data"][0]) // rows.itemsize
    if start < 0 or start + n > rows.shape[1] or qpos.strides != rows.strides:
        return None
    return rows[:, start:start + n]


class _BatchModels:
    """What the loop needs to know of the models, whichever engine steps them."""

    def __init__(self, models: list[CompiledModel]):
        first = models[0]
        m = first.model
        self.nsim = len(models)
        self.nq, self.nv, self.na, self.nctrl = m.nq, m.nv, m.na, m.nu
        self.qpos_eq = np.array([c.qpos_eq for c in models])
        self.T = np.array([c.T for c in models])
        self.feedforward = np.array([c.feedforward for c in models])
        self.struts = list(first.actuator_ctrl)
        self.roads = [list(idx) for idx in first.road_ctrl]
        self.physics_step = m.opt.timestep
        self.s_offset = np.zeros(m.nq + m.nv + m.na)   # raw [qpos; qvel; act] = s + s_offset
        self.s_offset[:m.nq] = first.qpos_eq


class _Batch(_BatchModels):
    """The MuJoCo side on ``mujoco.batch.Batch``: its bound state and the ctrl layout (and on a contact
    tier, its roads and tyre sensors: ``drive``)."""

    def __init__(self, layout: _BatchModels, models: list[CompiledModel], threads: int | None = None,
                 drive: tyres.RoadDrive | None = None):
        vars(self).update(vars(layout))   # the layout run_batch already built
        first = models[0]
        m = first.model
        threads = threads or min(self.nsim, os.cpu_count() or 1)
        # persistent: each simulation keeps its MjData, so its warning counters can be read
        self.batch = mujoco.batch.Batch(m, self.nsim, nthread=threads, persistent=True)
        if self.nsim > 1:
            self.batch.set_models([c.model for c in models])
        self.batch.reset(keyframe=first.key)
        self.qpos, self.qvel = self.batch.bind("qpos"), self.batch.bind("qvel")
        self.act = self.batch.bind("act") if m.na else np.zeros((self.nsim, 0))
        self.time = self.batch.bind("time")
        self.ctrl = self.batch.bind("ctrl")
        self.force = self.batch.bind("actuator_force")
        self.length = self.batch.bind("actuator_length")
        self.row = _state_slice(self.qpos, m.nq + m.nv + m.na)
        self.drive = drive
        if drive is not None:
            self.mocap, self.sensors = self.batch.bind("mocap_pos"), self.batch.bind("sensordata")

    def set_initial(self, s0: np.ndarray) -> None:
        nq, nv = self.nq, self.nv
        self.qpos[:] += s0[:, :nq]
        self.qvel[:] = s0[:, nq:nq + nv]
        self.act[:] += s0[:, nq + nv:]
        self.batch.forward()

    def warnings(self) -> np.ndarray:
        return np.array([[w.number for w in self.batch.get_data(i).warning] for i in range(self.nsim)])


class _Compiled(_BatchModels):
    """The MuJoCo side as one MjData per simulation, stepped by the C loop (:mod:`.compiled`)."""

    def __init__(self, layout: _BatchModels, models: list[CompiledModel], threads: int | None = None,
                 drive: tyres.RoadDrive | None = None):
        vars(self).update(vars(layout))   # the layout run_batch already built
        self.drive = drive
        threads = threads or min(self.nsim, os.cpu_count() or 1)
        self.sims = compiled.CompiledSims([c.model for c in models], models[0].key, threads)

    @property
    def sensors(self) -> np.ndarray:
        return self.sims.sensordata()

    def set_initial(self, s0: np.ndarray) -> None:
        self.sims.set_state_offsets(s0)

    def warnings(self) -> np.ndarray:
        return self.sims.warnings()


ENGINES = ("auto", "compiled", "batch")


def run_batch(models: list[CompiledModel], heights: np.ndarray, controller: Controller,
              settings: LoopSettings, actuator: ActuatorSettings = ActuatorSettings(),
              labels: list[str] | None = None, initial_state: np.ndarray | None = None,
              progress=None, threads: int | None = None, engine: str = "auto", road=None,
              on_chunk=None, chunk: float | None = None,
              preview: np.ndarray | None = None) -> Trajectories:
    """Run ``controller`` on every model of ``models`` over the road ``heights``.

    Parameters
    ----------
    models : list of CompiledModel
        One per simulation, compiled from one model with different values.
    heights : ndarray
        ``(N + 1, n_road)`` road heights at the control samples ``0, dt, ..., N dt``.
    controller : Controller
    settings : LoopSettings
    actuator : ActuatorSettings
    labels : list of str, optional
    initial_state : ndarray, optional
        ``(nsim, nq + nv + na)`` offsets of ``[qpos - qpos_eq; qvel; act]``
        from the equilibrium keyframe at t = 0, or one row for every
        simulation.
    progress : callable, optional
        Called as ``progress(fraction)`` about every 5% of the run, and with 1.0 at its end.
    threads : int, optional
        Threads; default one per simulation, up to the CPU count.
    engine : {"auto", "compiled", "batch"}
        Who steps the simulations.  ``"compiled"``: the C loop of
        :mod:`.compiled`, for a static law on a shared state map without delay
        or rate limit (the folded law); ``"batch"``: numpy between
        ``mujoco.batch.Batch`` steps; ``"auto"``: compiled where it applies
        and is built, else batch.  Both give the same trajectories, up to
        the rounding of the law's sums, on every tyre tier (both move the roads as :mod:`.tyres` says).
    road : Road, optional
        The scenario's road: the ring tyre lays its heightfield from it.
    on_chunk : callable, optional
        Called as ``on_chunk(trajectories)`` while the run goes on, after each chunk of samples, with
        what has been simulated so far (a :class:`Trajectories` of samples ``0..k``: states up to ``k``,
        inputs up to ``k - 1``; the same values the finished run will hold).  It runs in the loop's
        thread: the time it takes is the run's (a live view may pace the run with it).
    chunk : float, optional
        Simulated seconds between ``on_chunk`` calls (and progress reports); default 5% of the run.
    preview : ndarray, optional
        ``(N + 1, n_preview)``: the road ahead at the control samples, one column per
        ``Law.preview`` entry (:func:`~suspension_sim.scenario.sample_preview`); needed when the
        controller measures ``road_ahead_<d>``.
    """
    first = models[0]
    dt = settings.control_step
    nsub = substeps(dt, first.model.opt.timestep)
    N = settings.samples
    if N >= _MAX_INT:
        raise SuspensionSimError(f"{N:.3g} control samples, past {_MAX_INT - 1}", key="timing.duration")
    if heights.shape != (N + 1, len(first.disturbances)):
        raise ValueError(f"heights must be {(N + 1, len(first.disturbances))}, got {heights.shape}")
    if engine not in ENGINES:
        raise ValueError(f"engine must be one of {ENGINES}, got {engine!r}")
    layout = _BatchModels(models)
    stage = ActuatorStage(actuator, first.actuators, layout.nsim, dt)
    plan = _Plan(layout, first, heights, controller, settings, actuator, stage, N, preview)
    folds = plan.folds and not settings.delay and stage.max_step is None
    drive = tyres.drive(models, heights, road)
    use_c = folds and engine != "batch" and not compiled.unavailable()
    if engine == "compiled" and not use_c:
        why = compiled.unavailable() or "the law does not fold (dynamic, delayed, rate-limited or per-simulation)"
        raise SuspensionSimError(f"the compiled loop cannot run this: {why}", key="engine")
    engine = "compiled" if use_c else "batch"
    if drive is not None:
        drive.lay(models)
    sim = (_Compiled if use_c else _Batch)(layout, models, threads, drive)
    if initial_state is not None:
        ns = len(layout.s_offset)
        s0 = np.asarray(initial_state, float)
        if s0.shape not in ((ns,), (1, ns), (sim.nsim, ns)):
            raise ValueError(f"initial_state must be ({sim.nsim}, {ns}), (1, {ns}) or ({ns},), got {s0.shape}")
        sim.set_initial(np.broadcast_to(s0, (sim.nsim, ns)))
    rec = _Recorder(sim, N)
    status = [Status(True) for _ in range(sim.nsim)]
    alive = np.ones(sim.nsim, bool)
    fast = folds and (use_c or sim.row is not None)
    loop = _compiled_loop if use_c else _fast_loop if fast else _loop
    every = max(1, N // 20) if chunk is None else max(1, int(round(chunk / dt)))
    report = _Reporter(progress, on_chunk, rec, plan if fast else None, sim, first, models, heights, labels,
                       settings, status, engine, N)
    try:
        loop(sim, plan, rec, stage, settings, status, alive, N, nsub, report, every)
    except _Interrupted as stop:   # keep what was simulated; the caller logs it and exits
        k = stop.k
        for i in range(sim.nsim):
            if status[i].ok:
                status[i] = Status(False, k * dt, "interrupted")
        rec.truncate(k)
        rec.settle(sim, k)
        if fast:
            rec.unfold(plan, sim, report.unfolded)
        return rec.finish(sim, first, models, heights[:k + 1], labels, settings, status, engine, interrupted=True)
    if fast:
        rec.unfold(plan, sim, report.unfolded)
    rec.settle(sim, N)
    _check_warnings(sim, status, N * dt)
    return rec.finish(sim, first, models, heights, labels, settings, status, engine)


class _Reporter:
    """Progress and the ``on_chunk`` hook: ``at(k)`` once the states of samples ``0..k`` are recorded.

    For the hook, each chunk's new samples are converted once (as :meth:`_Recorder.finish` does, sample by
    sample, so to the same values) into a run-long :class:`Trajectories`, of which it gets the prefix.
    """

    def __init__(self, progress, on_chunk, rec, plan, sim, first, models, heights, labels, settings, status,
                 engine, N):
        self.progress, self.on_chunk, self.rec, self.plan, self.sim = progress, on_chunk, rec, plan, sim
        self.finish_args = (first, models, heights, labels, settings, status, engine)
        self.N = N
        self.unfolded = 0   # fast loops: samples whose raw records are unfolded (only for on_chunk)
        self.out: Trajectories | None = None
        self.converted = 0  # samples whose states are in self.out (their inputs too, but the last one's)

    def at(self, k: int, fraction: float | None = None) -> None:
        """``fraction``: the progress to report, if not ``k / N``."""
        if self.progress is not None:
            self.progress(fraction if fraction is not None else k / self.N if self.N else 1.0)
        if self.on_chunk is None:
            return
        if self.plan is not None:   # raw records: unfold the new ones first, as the end of the run would
            self.rec.unfold(self.plan, self.sim, self.unfolded, k + 1)
            self.unfolded = k + 1
        self.rec.settle(self.sim, k)    # the tyres of steps 0..k - 1
        self.on_chunk(self._prefix(k))

    def _prefix(self, k: int) -> Trajectories:
        """The run so far: states of samples ``0..k``, inputs ``0..k - 1``."""
        first, models, heights, labels, settings, status, engine = self.finish_args
        k0 = max(self.converted - 1, 0)   # the last converted sample's inputs were not recorded yet
        part = copy.copy(self.rec)
        part.s = self.rec.s[k0:k + 1]
        for name in _Recorder.INPUTS:
            setattr(part, name, getattr(self.rec, name)[k0:k])
        new = part.finish(self.sim, first, models, heights[k0:k + 1], labels, settings, status, engine)
        if self.out is None:
            self.out = copy.copy(new)
            for name in _STATES + _INPUTS:
                a = getattr(new, name)
                n = self.N + 1 if name in _STATES else self.N
                setattr(self.out, name, np.zeros((a.shape[0], n) + a.shape[2:], a.dtype))
        for name in _STATES + _INPUTS:
            a = getattr(new, name)
            getattr(self.out, name)[:, k0:k0 + a.shape[1]] = a
        self.converted = k + 1
        view = {name: getattr(self.out, name)[:, :k + 1] for name in _STATES}
        view.update({name: getattr(self.out, name)[:, :k] for name in _INPUTS})
        return replace(self.out, t=np.arange(k + 1) * settings.control_step, road=heights[:k],
                       status=list(status), **view)


_STATES = ("x", "qpos", "qvel", "act")
_INPUTS = ("command", "ctrl", "strut_force", "tyre_force", "tyre_length", "rate_limited")


class _Interrupted(Exception):
    def __init__(self, k: int):
        self.k = k


def _loop(sim, plan, rec, stage, settings, status, alive, N, nsub, report, every) -> None:
    """Any law: dynamic controllers, delay, rate limits, per-simulation state maps."""
    dt = settings.control_step
    nq, nv = sim.qpos.shape[1], sim.qvel.shape[1]
    held = np.zeros((sim.nsim, len(sim.struts)))
    qpos, qvel, act, qpos_eq, ctrl = sim.qpos, sim.qvel, sim.act, sim.qpos_eq, sim.ctrl
    qacc = sim.batch.bind("qacc") if plan.acc is not None else None
    all_alive, k = True, 0
    gate = _Gate(sim, settings)
    try:
        for k in range(N + 1):
            s = rec.s[k]   # [qpos - qpos_eq; qvel; act], written in place
            np.subtract(qpos, qpos_eq, out=s[:, :nq])
            s[:, nq:nq + nv] = qvel
            s[:, nq + nv:] = act
            if not gate.states(s, k * dt):
                _check(sim, s, alive, status, k * dt, settings)
                all_alive = bool(alive.all())
                gate.update(alive)
            if k == N or k % every == 0 and k:
                report.at(k)
            if k == N:
                break
            u = rec.command[k]
            if qacc is not None and k >= plan.start:   # the accelerations now, with the held command
                sim.batch.forward()
            if plan.dynamic_law and k >= plan.start:
                plan.dynamic_command(k, s, u, qacc)
            elif k >= plan.start:
                if plan.shared:
                    np.matmul(s, plan.HT, out=u)
                else:
                    np.einsum("kij,kj->ki", plan.H, s, out=u)
                u += plan.offset[k]
            if settings.delay:
                u[:], held = held, u.copy()
            if stage.max_step is not None:
                u[:], rec.limited[k] = stage.shape(u)
            c = rec.ctrl[k]
            np.matmul(u * plan.dynamic[k], plan.place, out=c)
            c += plan.base_ctrl[k]
            if not gate.ctrl(c):
                _check_ctrl(c, alive, status, k * dt, settings)
                all_alive = bool(alive.all())
                gate.update(alive)
            ctrl[:] = c
            _advance(sim, k, nsub, dt, alive, all_alive)
            rec.record(sim, k)
            if _stop_sunk_rings(sim, alive, status, (k + 1) * dt):
                all_alive = False
                gate.update(alive)
    except KeyboardInterrupt:
        raise _Interrupted(k) from None


def _advance(sim, k: int, nsub: int, dt: float, alive: np.ndarray, all_alive: bool) -> None:
    """Control step ``k`` of the living simulations: ``nsub`` physics steps (moving the roads on a contact tier)."""
    ids = None if all_alive else np.flatnonzero(alive)
    if ids is not None and not ids.size:
        return
    if sim.drive is None:
        sim.batch.step(ids=ids, nstep=nsub)
    else:
        sim.drive.advance(sim.batch, sim.mocap, k, nsub, dt, ids)


def _stop_sunk_rings(sim, alive: np.ndarray, status: list, t: float) -> bool:
    """Ring tier, windowed road: stop each simulation whose ring sank deeper than its window allows for
    (:meth:`~suspension_sim.tyres.RoadDrive.too_deep`), as a diverged one is stopped; whether any was."""
    if sim.drive is None or sim.drive.tier != "ring":
        return False
    deep = sim.drive.too_deep(alive)
    for i, why in deep:
        status[i] = Status(False, t, why)
        alive[i] = False
    return bool(deep)


def _fast_loop(sim, plan, rec, stage, settings, status, alive, N, nsub, report, every) -> None:
    """A static law on a shared state map: ``ctrl = raw F[k] + c[k]``, four numpy calls a step.

    ``raw`` is MuJoCo's ``[qpos; qvel; act]``, one slice of each simulation's
    state row; the law, faults, feedforward, road and noise are folded into
    ``F`` and ``c`` beforehand, and the commands are recovered afterwards.
    """
    dt = settings.control_step
    F, cbase = plan.fold()
    raw_view, ctrl = sim.row, sim.ctrl
    step, force, length = sim.batch.step, sim.force, sim.length
    rs, rctrl, rforce, rlength = rec.s, rec.ctrl, rec.force, rec.length
    drive = sim.drive
    all_alive, k = True, 0
    gate = _Gate(sim, settings)
    s = np.empty_like(rs[0])
    try:
        for k in range(N + 1):
            raw = rs[k]
            raw[:] = raw_view
            np.subtract(raw, sim.s_offset, out=s)
            if not gate.states(s, k * dt):
                _check(sim, s, alive, status, k * dt, settings)
                all_alive = bool(alive.all())
                gate.update(alive)
            if k == N or k % every == 0 and k:
                report.at(k)
            if k == N:
                break
            c = rctrl[k]
            np.matmul(raw, F[k], out=c)
            c += cbase[k]
            if not gate.ctrl(c):
                _check_ctrl(c, alive, status, k * dt, settings)
                all_alive = bool(alive.all())
                gate.update(alive)
            ctrl[:] = c
            if drive is not None:
                _advance(sim, k, nsub, dt, alive, all_alive)
                rec.record(sim, k)
                if _stop_sunk_rings(sim, alive, status, (k + 1) * dt):
                    all_alive = False
                    gate.update(alive)
                continue
            if all_alive:
                step(nstep=nsub)
            elif alive.any():
                step(ids=np.flatnonzero(alive), nstep=nsub)
            rforce[k] = force
            rlength[k] = length
    except KeyboardInterrupt:
        raise _Interrupted(k) from None


def _compiled_loop(sim, plan, rec, stage, settings, status, alive, N, nsub, report, every) -> None:
    """The fast loop's folded law in C (:mod:`.compiled`), in chunks of ``every`` samples.

    Between chunks Python notes the simulations stopped, reports (progress, ``on_chunk``) and takes Ctrl-C.
    """
    dt = settings.control_step
    F, cbase = plan.fold()
    road = None
    if sim.drive is not None:
        road = sim.drive.compiled_road(sim.sims.models, dt, nsub) | {"rec_sensors": rec.sensors}
    run = sim.sims.loop(N=N, nsub=nsub, dt=dt, runaway=settings.runaway, command_limit=settings.command_limit,
                        check_every=_CHECK_EVERY, F=F,
                        c=cbase, s_offset=sim.s_offset, T=np.ascontiguousarray(sim.T), rec_s=rec.s,
                        rec_ctrl=rec.ctrl, rec_force=rec.force, rec_length=rec.length, road=road,
                        on_event=lambda run, i, kind, k: _ring_event(sim, rec, dt, run, i, kind, k))
    done = 0   # samples whose states (and inputs, below N) are all recorded
    interrupted = False

    def note_stops(last: int) -> None:
        for i in np.flatnonzero(alive & (run.stopped_at >= 0) & (run.stopped_at <= last)):
            t, reason = float(run.stopped_at[i] * dt), int(run.reason[i])
            status[i] = (Status(False, t, sim.drive.sunk_reason(float(run.sunk[i]))) if reason == _SUNK
                         else _stopped(t, reason, settings))
            alive[i] = False

    try:
        while done <= N:
            k1 = min(done + every, N + 1)
            run.run(done, k1)
            done = k1
            note_stops(done - 1)
            report.at(done - 1, min(done, N) / N if N else 1.0)   # progress counts the chunk's inputs too
    except KeyboardInterrupt:   # a chunk that finished but was not counted is dropped, with its stops
        interrupted = True
    finally:
        run.close()
    last = N if not interrupted else max(done - 1, 0)
    if done == 0:
        rec.s[0] = sim.sims.raw_states()
    note_stops(last)
    if interrupted:
        raise _Interrupted(last)


_SUNK = 6   # the compiled loop's reason for a ring that sank deeper than its window allows for


def _ring_event(sim, rec, dt: float, run, i: int, kind: int, k: int) -> None:
    """What the compiled loop leaves to Python on the ring tier (:meth:`.compiled.CompiledSims.loop`)."""
    d = sim.sims.datas[i]
    q, v = sim.drive.surge
    if kind == 2:     # a rolling car off its track: its window from where it is
        run.override_k[i] = k
        run.override_j0[i] = sim.drive.off_track_window(float(d.qpos[q]), float(d.qvel[v]), k, dt)
        return
    sunk = sim.drive.car_sunk(float(d.qpos[q]), rec.sensors[k - 1, i])   # after step k - 1
    if sunk > sim.drive.spans["deepest"]:
        run.stopped_at[i], run.reason[i], run.sunk[i] = k, _SUNK, sunk


class _Plan:
    """Everything about the loop that can be computed before it starts.

    A static law folds into ``H = D M T`` (per simulation, or shared when
    every simulation has the same ``T``), and the road, noise and
    change-of-variables terms into one offset per step, so a control step
    is ``u = H s + offset[k]``.  Fault schedules become per-step factors.
    """

    def __init__(self, sim, first, heights, controller, settings, actuator, stage, N, preview=None):
        dt = settings.control_step
        law = controller.law(sim.T.shape[1], dt)
        self.law = law
        self.s_offset = sim.s_offset
        nu = len(sim.struts)
        # y = G s + yoff[k], G = M T; a static law folds D in: u = H s + offset[k]
        self.G = np.einsum("ij,kjl->kil", law.M, sim.T)
        yoff = np.zeros((N, sim.nsim, law.n_measured))
        if law.W is not None:
            yoff += (heights[:N] @ law.W.T)[:, None, :]
        if law.preview:
            if preview is None or preview.shape != (N + 1, len(law.preview)):
                raise SuspensionSimError("the controller measures the road ahead: run it through a scenario, "
                                         "whose road gives it", key="controller.inputs")
            for j, p in enumerate(law.preview):
                yoff[:, :, p.row] += preview[:N, j, None]
        # measured accelerations: y += acc_map qacc, (nsim, ny, nv), from MuJoCo at each sample
        self.acc = None if law.acc is None else \
            np.einsum("ij,kjl->kil", law.acc, sim.T)[:, :, sim.nq:sim.nq + sim.nv]
        std = np.atleast_1d(np.asarray(settings.noise, float))
        if np.any(std != 0):
            if std.size not in (1, law.n_measured):
                raise SuspensionSimError(f"noise has {std.size} values, the controller measures "
                                         f"{law.n_measured}", key="controller.noise")
            yoff += np.random.default_rng(settings.seed).standard_normal(yoff.shape) * std
        self.yoff = yoff
        self.shared = bool(np.all(sim.T == sim.T[0]))
        self.H = np.einsum("ij,kjl->kil", law.D, self.G)
        self.HT = np.ascontiguousarray(self.H[0].T)
        self.offset = yoff @ law.D.T
        self.dynamic_law = law.dynamic or law.python is not None or self.acc is not None
        if law.dynamic:
            self.xi = np.zeros((sim.nsim, law.A.shape[0]))
        if law.python is not None:   # each simulation its own law (it may keep state)
            self.python = [law.python.factory() for _ in range(sim.nsim)]
            self.python_scale = law.python.scale
            self.dt = dt
        self.start = int(np.ceil(settings.controller_start / dt - 1e-9))
        dyn, stat = _fault_factors(stage, actuator, N, dt, nu)
        self.faults = bool(actuator.faults)
        self.folds = self.shared and not self.dynamic_law
        self.dynamic = dyn
        nctrl = sim.nctrl
        self.place = np.zeros((nu, nctrl))
        self.place[np.arange(nu), sim.struts] = 1.0
        base = np.zeros((N, sim.nsim, nctrl))
        base[:, :, sim.struts] = stat[:, None, :] * sim.feedforward[None]
        roads = road_controls(first, heights, dt)
        for j, idx in enumerate(sim.roads):
            base[:, :, idx] = roads[:, j, None, None]
        self.base_ctrl = base

    def fold(self) -> tuple[np.ndarray, np.ndarray]:
        """``F[k]``, ``c[k]`` with ``ctrl = raw F[k] + c[k]`` for ``raw = s + s_offset``.

        ``u = (raw - s_offset) H' + offset`` from ``start`` on (0 before), scaled by the
        fault factors and placed on the struts, plus the road and static ctrl.
        """
        N = len(self.base_ctrl)
        on = (np.arange(N) >= self.start)[:, None, None]
        scaled = self.dynamic[:, :, None] * self.place                      # (N, nu, nctrl)
        F = on * np.einsum("in,knc->kic", self.HT, scaled)                  # (N, ns, nctrl)
        u0 = self.offset - (self.s_offset @ self.HT)[None]                  # (N, nsim, nu)
        c = self.base_ctrl + on * np.einsum("ksn,knc->ksc", u0, scaled)
        return np.ascontiguousarray(F), np.ascontiguousarray(c)

    def dynamic_command(self, k: int, s: np.ndarray, u: np.ndarray, qacc: np.ndarray | None = None) -> None:
        """``y = G s + yoff (+ acc qacc)``; ``u = C xi + D y``; ``xi <- A xi + B y``."""
        law = self.law
        y = np.einsum("kij,kj->ki", self.G, s) + self.yoff[k]
        if self.acc is not None:
            y += np.einsum("kij,kj->ki", self.acc, qacc)
        if law.python is not None:
            self.python_command(k, y, u)
            return
        if not law.dynamic:   # a static law that measures accelerations
            u[:] = y @ law.D.T
            return
        u[:] = self.xi @ law.C.T + y @ law.D.T
        self.xi = self.xi @ law.A.T + y @ law.B.T


    def python_command(self, k: int, y: np.ndarray, u: np.ndarray) -> None:
        """``u_i = scale * law_i(t, y_i)`` for each simulation; a wrong shape is an error, a
        non-finite command is left for the divergence check to stop."""
        t = k * self.dt
        for i, law in enumerate(self.python):
            out = np.asarray(law(t, y[i].copy()), dtype=float).reshape(-1)
            if out.shape != (u.shape[1],):
                raise SuspensionSimError(f"the Python controller returned {out.size} value(s), the model has "
                                         f"{u.shape[1]} actuator(s)", key="controller")
            u[i] = self.python_scale * out


def _check_warnings(sim, status: list[Status], t: float) -> None:
    """A simulation that raised any MuJoCo warning is not ok, whatever its state looks like."""
    counts = sim.warnings()
    for i in range(sim.nsim):
        if not status[i].ok:
            continue
        raised = [(mujoco.mjtWarning(j).name, int(n)) for j, n in enumerate(counts[i]) if n]
        if raised:
            what = ", ".join(f"{name} x{n}" for name, n in raised)
            status[i] = Status(False, t, f"MuJoCo warning: {what}")


def _fault_factors(stage, actuator, N, dt, nu) -> tuple[np.ndarray, np.ndarray]:
    """Per-step ``(dynamic, static)`` efficiency of each actuator, ``(N, nu)`` each."""
    dyn, stat = np.ones((N, nu)), np.ones((N, nu))
    for k0 in sorted({int(np.ceil(f.time / dt - 1e-9)) for f in actuator.faults}):
        if k0 < N:
            dyn[k0:], stat[k0:] = stage.factors(k0 * dt)
    return dyn, stat


def _check(sim, s, alive, status, t, settings) -> None:
    """Stop simulations that diverged, or that MuJoCo reset after a warning (their clock went back)."""
    x = np.einsum("kij,kj->ki", sim.T, s)
    finite = np.isfinite(s).all(axis=1)
    bad = alive & ~(finite & (np.abs(x).max(axis=1, initial=0.0) <= settings.runaway))
    # MuJoCo restarts the clock when it resets a simulation; half a physics step of slack absorbs the
    # clock's own rounding, which passes 1e-9 s within a minute of simulated time
    reset = alive & ~bad & (np.abs(sim.time.reshape(-1) - t) > 0.5 * sim.physics_step)
    for i in np.flatnonzero(bad):
        status[i] = _stopped(t, _NON_FINITE if not finite[i] else _RUNAWAY, settings)
    for i in np.flatnonzero(reset):
        status[i] = _stopped(t, _RESET, settings)
    alive &= ~(bad | reset)


def _check_ctrl(c, alive, status, t, settings) -> None:
    """Stop simulations whose ctrl is non-finite or past the command limit, before it is applied."""
    finite = np.isfinite(c).all(axis=1)
    bad = alive & ~(finite & (np.abs(c).max(axis=1, initial=0.0) <= settings.command_limit))
    for i in np.flatnonzero(bad):
        status[i] = _stopped(t, _BAD_COMMAND if not finite[i] else _HUGE_COMMAND, settings)
    alive &= ~bad


_NON_FINITE, _RUNAWAY, _RESET, _BAD_COMMAND, _HUGE_COMMAND = 1, 2, 3, 4, 5   # as _closedloop.c's reason codes


def _stopped(t: float, reason: int, settings: LoopSettings) -> Status:
    runaway, command_limit = settings.runaway, settings.command_limit
    text = {_NON_FINITE: "diverged: non-finite state",
            _RUNAWAY: f"diverged: a plant state beyond {runaway:g}",
            _RESET: "stopped: MuJoCo warning (bad acceleration); it reset the simulation",
            _BAD_COMMAND: "diverged: non-finite command",
            _HUGE_COMMAND: f"diverged: a command beyond {command_limit:g}"}[reason]
    return Status(False, t, text)


class _Recorder:
    """Preallocated ``(samples, nsim, ...)`` records, transposed at the end."""

    INPUTS = ("command", "ctrl", "limited", "force", "length", "tyre_force", "tyre_length", "sensors")   # N samples

    def __init__(self, sim: _Batch, N: int):
        n, nu = sim.nsim, len(sim.struts)
        self.s = np.zeros((N + 1, n, sim.T.shape[2]))
        self.command = np.zeros((N, n, nu))
        self.ctrl = np.zeros((N, n, sim.nctrl))
        self.limited = np.zeros(self.command.shape, bool)
        self.force = np.zeros((N, n, sim.nctrl))
        self.length = np.zeros((N, n, sim.nctrl))
        corners = 0 if sim.drive is None else len(sim.drive.mocap)
        self.tyre_force = np.zeros((N, n, corners))    # contact tiers: from the tyre sensors
        self.tyre_length = np.zeros((N, n, corners))
        # contact tiers: each step's sensors, turned into tyre forces and lengths a chunk at a time (settle)
        self.sensors = np.zeros((N, n, 0 if sim.drive is None else sim.sensors.shape[1]))
        self.settled = 0

    def record(self, sim, k: int) -> None:
        """The forces of control step ``k``'s last physics step (and a contact tier's sensors, its ring's
        depth guarded)."""
        self.force[k] = sim.force
        self.length[k] = sim.length
        if sim.drive is not None:
            self.sensors[k] = sim.sensors
            sim.drive.guard(sim.sensors, k)

    def settle(self, sim, k: int) -> None:
        """A contact tier's tyre forces and lengths of control steps ``settled..k - 1`` from their sensors
        (:meth:`~suspension_sim.tyres.RoadDrive.tyres`: the values a step at a time, in one go)."""
        if sim.drive is None or k <= self.settled:
            return
        k0 = self.settled
        self.tyre_force[k0:k], self.tyre_length[k0:k] = sim.drive.tyres(self.sensors[k0:k], k0)
        self.settled = k

    def unfold(self, plan, sim, k0: int = 0, k1: int | None = None) -> None:
        """After the fast loop: raw states of samples ``[k0, k1)`` (default: to the end) back to ``s``, and
        the commands it never formed; the same values in one go or in chunks (matmul works sample by sample)."""
        k1 = len(self.s) if k1 is None else k1
        self.s[k0:k1] -= sim.s_offset
        N = self.command.shape[0]
        j1 = min(k1, N)
        if j1 > k0:
            on = (np.arange(k0, j1) >= plan.start)[:, None, None]
            self.command[k0:j1] = on * (self.s[k0:j1] @ plan.HT + plan.offset[k0:j1])

    def truncate(self, k: int) -> None:
        """Keep samples ``0..k`` of the states and ``0..k-1`` of the rest."""
        self.s = self.s[:k + 1]
        for name in self.INPUTS:
            setattr(self, name, getattr(self, name)[:k])

    def finish(self, sim, first, models, heights, labels, settings, status, engine: str,
               interrupted: bool = False) -> Trajectories:
        sw = lambda a: np.ascontiguousarray(a.swapaxes(0, 1))
        struts = list(first.actuator_ctrl)
        if sim.drive is None:
            point = [idx[0] for idx in first.road_ctrl]
            tyre_force, tyre_length = self.force[:, :, point], self.length[:, :, point]
        else:
            tyre_force, tyre_length = self.tyre_force, self.tyre_length
        N = self.command.shape[0]
        m = first.model
        s = sw(self.s)
        return Trajectories(
            labels=labels or [f"sim {i}" for i in range(len(models))],
            parameters=[dict(c.values) for c in models], physics_step=m.opt.timestep,
            control_step=settings.control_step, t=np.arange(N + 1) * settings.control_step,
            x=np.einsum("kij,ktj->kti", sim.T, s), qpos=s[:, :, :m.nq] + sim.qpos_eq[:, None],
            qvel=s[:, :, m.nq:m.nq + m.nv], act=s[:, :, m.nq + m.nv:], road=heights[:-1],
            command=sw(self.command), ctrl=sw(self.ctrl[:, :, struts]), strut_force=sw(self.force[:, :, struts]),
            tyre_force=sw(tyre_force), tyre_length=sw(tyre_length),
            rate_limited=sw(self.limited), status=status, interrupted=interrupted, engine=engine)
