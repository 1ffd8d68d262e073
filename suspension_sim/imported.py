"""Controllers designed elsewhere: linear time-invariant, continuous or discrete.

An imported controller is ``xi' = A xi + B y, u = C xi + D y`` (continuous)
or ``xi[k+1] = A xi[k] + B y[k], u[k] = C xi[k] + D y[k]`` (discrete, sample
time ``dt``).  Its inputs ``y`` are measured signals chosen by name (see
:mod:`suspension_sim.plants.outputs`; the same names
:meth:`Plant.to_statespace` exports), its outputs the model's actuators.

The command's unit and sign are part of the controller, never guessed:
``unit`` is ``"N"`` or ``"kN"`` and ``sign`` is ``+1`` when a positive command
pushes the body up and the wheel down (this project's convention) or ``-1``
when it pulls.  The loop multiplies by ``sign * unit`` once.

It comes from a python-control ``StateSpace`` or ``TransferFunction``
(:func:`from_control`), from ``.npz`` or MATLAB ``.mat`` files with the
variables ``A, B, C, D`` (and ``dt``, ``inputs``, ``outputs``, ``unit``,
``sign``), or from the checked JSON artifact :func:`save` writes, which
records its source file and SHA-256.

In the loop a continuous controller is discretized at the control rate by
a zero-order hold on ``y`` (exact for the sampled input the loop gives it);
a discrete one must have ``dt`` equal to the control step.  A signal that
depends on the command (``body_acc``) is sampled just before the new
command, with the held one, from MuJoCo's accelerations (``qacc`` after
``mj_forward`` at the sample), so it is the acceleration of the physics
that runs, off-nominal and nonlinear; the pre-run check, which uses the
linear plant, carries the held command as one more state of the law
instead (:meth:`ImportedLaw.linear_law`).  The road ahead
(``road_ahead_<d>``) is sampled from the scenario's road.
"""
from __future__ import annotations

import hashlib
import importlib
import inspect
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, ClassVar, Mapping, Sequence

import numpy as np

from .errors import SuspensionSimError
from .files import write_text
from .lti import zoh
from .plants.base import Plant
from .plants.outputs import PREVIEW, Preview, Signal

FORMAT = "suspension_sim.lti_controller"
FORMAT_VERSION = 1
UNITS = {"N": 1.0, "kN": 1000.0}
SIGNS = {1: "a positive command pushes the body up and the wheel down",
         -1: "a positive command pulls the body down and the wheel up"}


@dataclass(frozen=True)
class LTIController:
    """A linear controller from measured signals to strut commands.

    Attributes
    ----------
    A, B, C, D : ndarray
        The realization; ``A`` may be ``0 x 0`` (a static gain ``D``).
    dt : float or None
        Sample time (s) of a discrete controller; None for continuous time.
    inputs : tuple of str
        Measured signal names, in the order of ``y``.
    outputs : tuple of str
        Actuator names of the model, in the order of ``u``.
    unit : {"N", "kN"}
        Unit of the command ``u``.
    sign : {1, -1}
        ``+1`` if a positive command pushes the body up (this project's convention).
    name : str
    source : dict
        Where it came from: ``{"kind": "npz" | "mat" | "python-control" | "json", "file", "sha256"}``.
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    dt: float | None
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    unit: str = "N"
    sign: int = 1
    name: str = "lti"
    source: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self):
        _check(self)

    @property
    def n_states(self) -> int:
        return self.A.shape[0]

    @property
    def scale(self) -> float:
        """Newtons, in this project's sign, per unit of the controller's command."""
        return self.sign * UNITS[self.unit]

    def to_json(self) -> dict:
        return {"format": FORMAT, "format_version": FORMAT_VERSION, "name": self.name,
                "A": self.A.tolist(), "B": self.B.tolist(), "C": self.C.tolist(), "D": self.D.tolist(),
                "dt": self.dt, "inputs": list(self.inputs), "outputs": list(self.outputs),
                "unit": self.unit, "sign": self.sign, "sign_means": SIGNS[self.sign],
                "source": dict(self.source)}


def _where(c) -> str | None:
    source = getattr(c, "source", {})
    return source.get("artifact") or source.get("file")


def _check(c: LTIController) -> None:
    where = _where(c)
    n, ny, nu = c.A.shape[0] if c.A.ndim == 2 else -1, len(c.inputs), len(c.outputs)
    expected = {"A": (n, n), "B": (n, ny), "C": (nu, n), "D": (nu, ny)}
    for key, shape in expected.items():
        M = getattr(c, key)
        if M.shape != shape:
            raise SuspensionSimError(f"has shape {M.shape}, expected {shape} for {ny} input(s) "
                                     f"{list(c.inputs)} and {nu} output(s) {list(c.outputs)}", file=where, key=key)
        if not np.all(np.isfinite(M)):
            raise SuspensionSimError("has a non-finite entry", file=where, key=key)
    if c.dt is not None and not (math.isfinite(c.dt) and c.dt > 0):
        raise SuspensionSimError(f"must be a finite sample time > 0 (or absent for continuous time), got {c.dt!r}",
                                 file=where, key="dt")
    if c.unit not in UNITS:
        raise SuspensionSimError(f"must be one of {', '.join(map(repr, UNITS))}, got {c.unit!r}", file=where, key="unit")
    if c.sign not in SIGNS:
        raise SuspensionSimError(f"must be 1 (positive pushes the body up) or -1, got {c.sign!r}",
                                 file=where, key="sign")
    if ny == 0 or nu == 0:
        raise SuspensionSimError("needs at least one input and one output", file=where, key="inputs")
    if len(set(c.inputs)) != ny:
        raise SuspensionSimError(f"names a signal twice: {list(c.inputs)}", file=where, key="inputs")


# ---------------------------------------------------------------- sources

def from_control(sys, inputs: Sequence[str] | None = None, outputs: Sequence[str] | None = None,
                 unit: str = "N", sign: int = 1, name: str = "lti") -> LTIController:
    """An :class:`LTIController` from a python-control ``StateSpace`` or ``TransferFunction``.

    Parameters
    ----------
    sys : control.StateSpace or control.TransferFunction
        Continuous, or discrete with a numeric sample time (kept as ``dt``).
    inputs, outputs : sequence of str, optional
        Measured signal names and the model's actuators; default the system's own signal labels, so
        a controller designed on :meth:`Plant.to_statespace` keeps its names.
    unit : {"N", "kN"}
    sign : {1, -1}
        1 if a positive command pushes the body up and the wheel down.
    name : str

    Returns
    -------
    LTIController

    Raises
    ------
    SuspensionSimError
        ``dt=True`` (a discrete system without a sample time), or what :class:`LTIController` checks.

    Examples
    --------
    >>> import control
    >>> K = control.tf([-500.0], [0.01, 1.0], inputs="travel", outputs="u")
    >>> c = from_control(K, unit="N", sign=1)
    >>> c.n_states, c.dt, c.inputs
    (1, None, ('travel',))
    """
    import control

    ss = control.ss(sys)
    if ss.dt is True:
        raise SuspensionSimError("a discrete system needs a numeric sample time (dt=True is unspecified)", key="dt")
    dt = None if not ss.dt else float(ss.dt)
    inputs = tuple(ss.input_labels if inputs is None else inputs)
    outputs = tuple(ss.output_labels if outputs is None else outputs)
    return LTIController(*(np.atleast_2d(np.asarray(M, float)) for M in (ss.A, ss.B, ss.C, ss.D)),
                         dt=dt, inputs=inputs, outputs=outputs, unit=unit, sign=sign, name=name,
                         source={"kind": "python-control"})


def load(path: str | Path, name: str | None = None) -> LTIController:
    """Read an imported controller from ``.json`` (see :func:`save`), ``.npz`` or ``.mat``.

    Parameters
    ----------
    path : str or Path
        ``.npz``/``.mat`` with ``A, B, C, D`` (a static gain needs ``D`` only), ``dt`` (absent or 0:
        continuous), ``inputs``, ``outputs``, ``unit`` and ``sign``; or the ``.json`` of :func:`save`.
    name : str, optional
        Default the file's ``name``, else its stem.

    Returns
    -------
    LTIController
        With ``source``: the file's kind, path and SHA-256 (a ``.json`` keeps the original's).

    Raises
    ------
    SuspensionSimError
        A missing or unreadable file, an unknown type or key, a missing ``unit``/``sign``/``D``, a
        wrong shape or a non-finite entry; one line naming the file and key.

    Examples
    --------
    >>> c = load("controller.mat")                # doctest: +SKIP
    >>> c.source["kind"], len(c.source["sha256"])  # doctest: +SKIP
    ('mat', 64)
    """
    path = Path(path)
    readers = {".json": _read_json, ".npz": _read_npz, ".mat": _read_mat}
    if path.suffix not in readers:
        raise SuspensionSimError(f"unknown controller file type {path.suffix!r} (.json, .npz or .mat)", file=str(path))
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        raise SuspensionSimError("file not found", file=str(path)) from None
    except OSError as exc:
        raise SuspensionSimError(f"cannot read ({exc.strerror})", file=str(path)) from None
    fields_ = readers[path.suffix](path, raw)
    source = fields_.pop("source", None) or {"kind": path.suffix[1:], "file": str(path),
                                             "sha256": hashlib.sha256(raw).hexdigest()}
    if path.suffix == ".json":     # keep the original source; say where this copy was read
        source = dict(source, artifact=str(path))
    return _build(fields_, name or fields_.pop("name", None) or path.stem, source, str(path))


def save(controller: LTIController, path: str | Path) -> Path:
    """Write the checked JSON artifact atomically (a temporary file renamed into place).

    Parameters
    ----------
    controller : LTIController
    path : str or Path

    Returns
    -------
    Path
        Where it was written; :func:`load` reads it back equal, with the original source.

    Raises
    ------
    OSError
        The directory cannot be written.

    Examples
    --------
    >>> save(load("controller.mat"), "controller.json")   # doctest: +SKIP
    PosixPath('controller.json')
    """
    path = Path(path)
    body = controller.to_json()
    body["source"] = {k: v for k, v in body["source"].items() if k != "artifact"}
    return write_text(path, json.dumps(body, indent=1) + "\n")   # complete, or the previous file


KEYS = ("A", "B", "C", "D", "dt", "inputs", "outputs", "unit", "sign", "name")


def _build(f: dict, name: str, source: dict, where: str) -> LTIController:
    unknown = [k for k in f if k not in KEYS]
    if unknown:
        raise SuspensionSimError("unknown key", file=where, key=unknown[0])
    for key in ("D", "inputs", "outputs"):
        if key not in f:
            raise SuspensionSimError("missing", file=where, key=key)
    inputs, outputs = _names(f["inputs"], "inputs", where), _names(f["outputs"], "outputs", where)
    D = _matrix(f["D"], "D", where)
    ny, nu = len(inputs), len(outputs)
    A = _matrix(f.get("A", np.zeros((0, 0))), "A", where, empty=(0, 0))
    B = _matrix(f.get("B", np.zeros((0, ny))), "B", where, empty=(0, ny))
    C = _matrix(f.get("C", np.zeros((nu, 0))), "C", where, empty=(nu, 0))
    dt = f.get("dt")
    if dt is not None:
        dt = _scalar(dt, "dt", where)
        dt = None if dt == 0 else dt       # MATLAB's Ts = 0 is continuous time
    sign = f.get("sign", None)
    if sign is None:
        raise SuspensionSimError("missing: 1 if a positive command pushes the body up, -1 if it pulls",
                                 file=where, key="sign")
    sign = _scalar(sign, "sign", where)
    unit = f.get("unit")
    if unit is None:
        raise SuspensionSimError("missing: the command's unit, \"N\" or \"kN\"", file=where, key="unit")
    return LTIController(A, B, C, D, dt, inputs, outputs,
                         unit=str(unit), sign=int(sign) if float(sign) in (1.0, -1.0) else sign, name=name,
                         source=source)


def _matrix(value, key: str, where: str, empty=None) -> np.ndarray:
    try:
        M = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise SuspensionSimError(f"must be a numeric matrix, got {str(value)[:40]!r}", file=where, key=key) from None
    if M.size == 0 and empty is not None:
        return np.zeros(empty)
    if M.ndim == 0:
        M = M.reshape(1, 1)
    if M.ndim != 2:
        raise SuspensionSimError(f"must be a matrix (2-D), got {M.ndim}-D", file=where, key=key)
    return M


def _scalar(value, key: str, where: str) -> float:
    M = _matrix(value, key, where)
    if M.size != 1:
        raise SuspensionSimError(f"must be one number, got shape {M.shape}", file=where, key=key)
    v = float(M.ravel()[0])
    if not math.isfinite(v):
        raise SuspensionSimError(f"must be finite, got {v!r}", file=where, key=key)
    return v


def _names(value, key: str, where: str) -> tuple[str, ...]:
    if isinstance(value, str):
        value = [value]
    arr = np.asarray(value, dtype=object).ravel()
    names = []
    for v in arr:
        if isinstance(v, np.ndarray):     # MATLAB cell arrays of char
            v = v.ravel()[0] if v.size else ""
        if not isinstance(v, (str, np.str_)):
            raise SuspensionSimError(f"must be a list of signal names, got {value!r}", file=where, key=key)
        names.append(str(v).strip())
    return tuple(names)


def _read_json(path: Path, raw: bytes) -> dict:
    try:
        data = json.loads(raw.decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise SuspensionSimError(f"not a JSON controller ({exc})", file=str(path)) from None
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise SuspensionSimError(f"not an imported-controller artifact (format {FORMAT!r})", file=str(path),
                                 key="format")
    if data.get("format_version") != FORMAT_VERSION:
        raise SuspensionSimError(f"format version {data.get('format_version')!r}, this build reads {FORMAT_VERSION}",
                                 file=str(path), key="format_version")
    body = {k: v for k, v in data.items() if k not in ("format", "format_version", "sign_means")}
    source = body.pop("source", {})
    if not isinstance(source, dict):
        raise SuspensionSimError("must be a table", file=str(path), key="source")
    body["source"] = source
    return body


def _read_npz(path: Path, raw: bytes) -> dict:
    import io
    import zipfile

    try:
        with np.load(io.BytesIO(raw), allow_pickle=False) as z:
            return {k: z[k] for k in z.files}
    except (ValueError, OSError, zipfile.BadZipFile, EOFError) as exc:
        raise SuspensionSimError(f"not a readable .npz file ({exc})", file=str(path)) from None


def _read_mat(path: Path, raw: bytes) -> dict:
    import io

    import scipy.io

    try:
        data = scipy.io.loadmat(io.BytesIO(raw), squeeze_me=False, chars_as_strings=True)
    except (ValueError, TypeError, OSError, NotImplementedError) as exc:
        raise SuspensionSimError(f"not a readable MATLAB .mat file ({exc})", file=str(path)) from None
    out = {k: v for k, v in data.items() if not k.startswith("__")}
    for key in ("unit", "name"):
        if key in out:
            out[key] = _names(out[key], key, str(path))[0]
    return out


# ---------------------------------------------------------------- in the loop

@dataclass(frozen=True)
class ImportedLaw:
    """An :class:`LTIController` wired to one model's signals: a loop controller.

    ``plant`` gives the signal maps (nominal values); the loop's state is the
    plant's state.
    """

    controller: LTIController
    plant: Plant

    @property
    def name(self) -> str:
        return self.controller.name

    def law(self, n_states: int, control_step: float):
        """The loop's law: accelerations measured from MuJoCo, the road ahead from the road."""
        from .controllers import Law   # the loop's type; controllers registers this module's kinds

        M, W, acc = loop_measurement(self.controller, self.plant)
        Ad, Bd, Cd, Dd = discrete(self.controller, control_step)
        s = self.controller.scale
        return Law(M, W if np.any(W) else None, s * Dd, Ad, Bd, s * Cd, acc=acc,
                   preview=previews(self.controller, self.plant))

    def linear_law(self, n_states: int, control_step: float):
        """The law on the linear plant (the pre-run check, :mod:`.linearity`): ``body_acc`` by its
        linear map ``M x + W w + G u[k-1]``, the held command carried as one more state."""
        from .controllers import Law

        M, W, G = measurement(self.controller, self.plant)
        Ad, Bd, Cd, Dd = discrete(self.controller, control_step)
        s = self.controller.scale
        if not np.any(G):
            return Law(M, W if np.any(W) else None, s * Dd, Ad, Bd, s * Cd)
        # y[k] = M x + W w + G u[k-1]: carry u[k-1] as a state z = [xi; u_prev]
        nu = Dd.shape[0]
        A2 = np.block([[Ad, Bd @ G], [s * Cd, s * Dd @ G]])
        B2 = np.vstack([Bd, s * Dd])
        C2 = np.hstack([s * Cd, s * Dd @ G])
        assert A2.shape[0] == Ad.shape[0] + nu
        return Law(M, W if np.any(W) else None, s * Dd, A2, B2, C2)


def measurement(c: LTIController, plant: Plant) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The linear maps of the controller's measured signals on ``plant``.

    Parameters
    ----------
    c : LTIController or CallableController
        Its ``inputs`` name the signals, its ``outputs`` must be the plant's actuators in order.
    plant : Plant

    Returns
    -------
    M, W, G : ndarray
        ``y = M x + W w + G u``; a ``road_ahead_<d>`` row is zero (the road ahead is no function of
        them: see :func:`previews`).

    Raises
    ------
    SuspensionSimError
        An unknown signal name, or outputs that are not the plant's actuators.

    Examples
    --------
    >>> from suspension_sim.plants import build_plant
    >>> c = from_control(__import__("control").ss([], [], [], [[1.0, 0.0]], inputs=["travel", "road_ahead_1"],
    ...                  outputs=["u"]), unit="N", sign=1)
    >>> M, W, G = measurement(c, build_plant("thesis-quarter"))
    >>> M.tolist(), G.tolist()
    ([[-1.0, 1.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0]], [[0.0], [0.0]])
    """
    known = plant.signals()
    unknown = [s for s in c.inputs if s not in known and plant.preview(s) is None]
    if unknown:
        raise SuspensionSimError(f"unknown signal {unknown[0]!r} for {plant.model}; measurable: "
                                 f"{', '.join(known)}, {PREVIEW}_<metres>", file=_where(c), key="inputs")
    if tuple(c.outputs) != tuple(plant.actuators):
        raise SuspensionSimError(f"outputs {list(c.outputs)} must be {plant.model}'s actuators "
                                 f"{list(plant.actuators)}, in that order", file=_where(c), key="outputs")
    nw, nu = plant.B1.shape[1], plant.B2.shape[1]
    none = Signal("", "", np.zeros(plant.n_states), np.zeros(nw), np.zeros(nu))
    rows = [known.get(s, none) for s in c.inputs]
    return (np.array([r.C for r in rows]).reshape(len(rows), plant.n_states),
            np.array([r.Dw for r in rows]).reshape(len(rows), nw),
            np.array([r.Du for r in rows]).reshape(len(rows), nu))


def loop_measurement(c, plant: Plant) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """The maps of the controller's signals as the loop measures them, accelerations from MuJoCo.

    An acceleration (a signal with ``rate_of``) is the time derivative of a velocity, measured from
    MuJoCo's ``qacc``: its row of ``M`` and ``W`` is zero and its row of ``acc`` is the velocity's ``C``.

    Parameters
    ----------
    c : LTIController or CallableController
    plant : Plant

    Returns
    -------
    M, W : ndarray
        ``y = M x + W w + acc dx/dt``.
    acc : ndarray or None
        None when nothing is measured from ``qacc``.

    Raises
    ------
    SuspensionSimError
        As :func:`measurement`.

    Examples
    --------
    >>> from suspension_sim.plants import build_plant
    >>> c = from_control(__import__("control").ss([], [], [], [[1.0]], inputs=["body_acc"], outputs=["u"]),
    ...                  unit="N", sign=1)
    >>> M, W, acc = loop_measurement(c, build_plant("thesis-quarter"))
    >>> M.tolist(), acc.tolist()
    ([[0.0, 0.0, 0.0, 0.0]], [[0.0, 0.0, 0.0, 1.0]])
    """
    M, W, _ = measurement(c, plant)
    known = plant.signals()
    acc = np.zeros_like(M)
    for i, name in enumerate(c.inputs):
        rate = known[name].rate_of if name in known else None
        if rate is not None:
            M[i], W[i], acc[i] = 0.0, 0.0, rate
    return M, W, (acc if np.any(acc) else None)


def previews(c, plant: Plant) -> tuple[Preview, ...]:
    """The controller's ``road_ahead_<d>`` inputs.

    Parameters
    ----------
    c : LTIController or CallableController
    plant : Plant

    Returns
    -------
    tuple of Preview
        For each: the row of ``y``, the road column (the plant's disturbance) and the distance (m).

    Examples
    --------
    >>> from suspension_sim.plants import build_plant
    >>> c = from_control(__import__("control").ss([], [], [], [[1.0, 0.5]], inputs=["travel", "road_ahead_2"],
    ...                  outputs=["u"]), unit="N", sign=1)
    >>> previews(c, build_plant("thesis-quarter"))
    (Preview(row=1, column=0, distance=2.0),)
    """
    out = []
    for i, name in enumerate(c.inputs):
        found = None if name in plant.signals() else plant.preview(name)
        if found is not None:
            out.append(Preview(i, *found))
    return tuple(out)


def discrete(c: LTIController, control_step: float) -> tuple[np.ndarray, ...]:
    """The controller at the control rate: ZOH of a continuous one, or a discrete one as it is.

    Parameters
    ----------
    c : LTIController
    control_step : float
        Seconds.

    Returns
    -------
    A, B, C, D : ndarray
        ``xi[k+1] = A xi[k] + B y[k]``, ``u[k] = C xi[k] + D y[k]``, in the controller's own unit.

    Raises
    ------
    SuspensionSimError
        A discrete controller whose sample time is not the control step.

    Examples
    --------
    >>> import control
    >>> c = from_control(control.tf([1.0], [1.0, 1.0], inputs="travel", outputs="u"), unit="N", sign=1)
    >>> A, B, C, D = discrete(c, 1e-3)
    >>> round(float(A[0, 0]), 9)
    0.9990005
    """
    if c.dt is None:
        if c.n_states == 0:
            return c.A, c.B, c.C, c.D
        Ad, Bd = zoh(c.A, c.B, control_step)
        return Ad, Bd, c.C, c.D
    if abs(c.dt - control_step) > 1e-9 * control_step:
        raise SuspensionSimError(f"the controller's sample time {c.dt:g} s differs from the control step "
                                 f"{control_step:g} s: set timing.control_step = {c.dt:g}",
                                 file=_where(c), key="dt")
    return c.A, c.B, c.C, c.D


def closed_loop_radius(c: LTIController, plant: Plant, control_step: float, lag: float | None = None,
                       delay: bool = False, measured_on: Plant | None = None) -> float:
    """Spectral radius of the sampled-data loop of ``c`` with the linear ``plant`` (road still).

    The plant, with the actuators' first-order ``lag`` (s) where the physics
    has one, is discretized by ZOH at the control step; the controller is
    as the loop runs it on the linear plant (:meth:`ImportedLaw.linear_law`),
    its command applied at the sample or, with ``delay``, one sample late.

    Parameters
    ----------
    c : LTIController
    plant : Plant
        The plant at the point checked.
    control_step : float
    lag : float, optional
        The actuators' first-order lag (s).
    delay : bool
        The command one control sample late.
    measured_on : Plant, optional
        The plant whose signal maps the controller's measurement uses (the nominal one); default ``plant``.

    Returns
    -------
    float
        Below 1: asymptotically stable.

    Raises
    ------
    SuspensionSimError
        As :func:`measurement` and :func:`discrete`.

    Examples
    --------
    >>> import control
    >>> from suspension_sim.plants import build_plant
    >>> skyhook = from_control(control.ss([], [], [], [[-2000.0]], inputs=["body_vel"], outputs=["u"]),
    ...                        unit="N", sign=1)
    >>> closed_loop_radius(skyhook, build_plant("thesis-quarter", passive=True), 1e-3) < 1
    True
    """
    law = ImportedLaw(c, measured_on or plant).linear_law(plant.n_states, control_step)
    n, nu = plant.n_states, plant.B2.shape[1]
    A, B, Cx = plant.A, plant.B2, np.eye(n)
    if lag is not None:   # force f' = (u - f) / lag: one more state per actuator
        A = np.block([[A, B], [np.zeros((nu, n)), -np.eye(nu) / lag]])
        B = np.vstack([np.zeros((n, nu)), np.eye(nu) / lag])
        Cx = np.hstack([Cx, np.zeros((n, nu))])
    Ap, Bp = zoh(A, B, control_step)
    npl = Ap.shape[0]
    nz = 0 if law.A is None else law.A.shape[0]
    Az = law.A if nz else np.zeros((0, 0))
    Bz = law.B if nz else np.zeros((0, law.M.shape[0]))
    Cz = law.C if nz else np.zeros((nu, 0))
    My = law.M @ Cx                     # y = M x of the plant's own states
    if not delay:
        Acl = np.block([[Ap + Bp @ law.D @ My, Bp @ Cz], [Bz @ My, Az]])
    else:
        Acl = np.block([[Ap, np.zeros((npl, nz)), Bp],
                        [Bz @ My, Az, np.zeros((nz, nu))],
                        [law.D @ My, Cz, np.zeros((nu, nu))]])
    return float(np.max(np.abs(np.linalg.eigvals(Acl))))


def vertex_radii(law: ImportedLaw, models, control_step: float, delay: bool = False) -> list[float]:
    """:func:`closed_loop_radius` at every simulation's parameter point.

    Parameters
    ----------
    law : ImportedLaw
        The controller wired to the nominal plant (whose signal maps it measures through).
    models : sequence of CompiledModel
        One per simulation; each gives its own linear plant and actuator lag.
    control_step : float
    delay : bool

    Returns
    -------
    list of float
        One spectral radius per model.

    Raises
    ------
    SuspensionSimError
        As :func:`closed_loop_radius`.

    Examples
    --------
    >>> r = api.build("quarter_step_lqr_20", controller=skyhook)                  # doctest: +SKIP
    >>> vertex_radii(r.controller, r.models, 1e-3)                               # doctest: +SKIP
    """
    from .plants import build_plant

    out = []
    for m in models:
        plant = build_plant(m.name, m.values, passive=m.options.passive)
        out.append(closed_loop_radius(law.controller, plant, control_step, lag=m.options.actuator_lag,
                                      delay=delay, measured_on=law.plant))
    return out


# ---------------------------------------------------------------- Python callables

Law_ = Callable[[float, np.ndarray], np.ndarray]


@dataclass(frozen=True)
class CallableController:
    """``u = law(t, y)``: a nonlinear controller written in Python (MPC, a neural policy, ...).

    ``factory()`` returns a fresh ``law`` for each simulation of a batch, so
    a law may keep its own state between calls.  ``y`` holds the measured
    ``inputs`` (signal names, as for :class:`LTIController`) at the sample;
    ``law`` returns the command for ``outputs`` in ``unit`` and ``sign``.

    It runs on the numpy engine, one Python call per simulation and control
    sample, so it is slower than a linear law (which the loop folds or runs
    in C).  The log records ``target`` (``"module:attribute"`` naming the
    factory) and the SHA-256 of its module's source: replay imports the same
    target and refuses a changed one.
    """

    factory: Callable[[], Law_]
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    unit: str = "N"
    sign: int = 1
    name: str = "callable"
    target: str | None = None

    def __post_init__(self):
        if not callable(self.factory):
            raise SuspensionSimError(f"factory must be callable, got {type(self.factory).__name__}", key="target")
        if self.unit not in UNITS:
            raise SuspensionSimError(f"must be one of {', '.join(map(repr, UNITS))}, got {self.unit!r}", key="unit")
        if self.sign not in SIGNS:
            raise SuspensionSimError(f"must be 1 (positive pushes the body up) or -1, got {self.sign!r}", key="sign")
        if not self.inputs or not self.outputs:
            raise SuspensionSimError("needs at least one input and one output", key="inputs")

    @property
    def scale(self) -> float:
        return self.sign * UNITS[self.unit]

    @property
    def fingerprint(self) -> str | None:
        """SHA-256 of the source of the module defining ``target`` (None without a target)."""
        if self.target is None:
            return None
        module = importlib.import_module(self.target.partition(":")[0])
        try:
            text = inspect.getsource(module)
        except (OSError, TypeError):
            return None
        return hashlib.sha256(text.encode()).hexdigest()


def resolve_target(target: str) -> Callable[[], Law_]:
    """The factory ``"package.module:attribute"`` names, imported now.

    Parameters
    ----------
    target : str
        ``"module:attribute"``; the attribute may be dotted (``"pkg.mod:Class.factory"``).

    Returns
    -------
    callable
        The object named, which must be callable.

    Raises
    ------
    SuspensionSimError
        A malformed target, a module that does not import, a missing or non-callable attribute.

    Examples
    --------
    >>> resolve_target("math:hypot")(3.0, 4.0)
    5.0
    """
    module_name, _, attr = target.partition(":")
    if not module_name or not attr:
        raise SuspensionSimError(f"must be \"module:attribute\", got {target!r}", key="controller.target")
    try:
        module = importlib.import_module(module_name)
    except ImportError as exc:
        raise SuspensionSimError(f"cannot import {module_name!r} ({exc})", key="controller.target") from None
    obj = module
    for part in attr.split("."):
        if not hasattr(obj, part):
            raise SuspensionSimError(f"{module_name!r} has no attribute {attr!r}", key="controller.target")
        obj = getattr(obj, part)
    if not callable(obj):
        raise SuspensionSimError(f"{target!r} is not callable", key="controller.target")
    return obj


@dataclass(frozen=True)
class CallableLaw:
    """A :class:`CallableController` wired to one model's signals: a loop controller."""

    controller: CallableController
    plant: Plant

    @property
    def name(self) -> str:
        return self.controller.name

    def law(self, n_states: int, control_step: float):
        from .controllers import Law

        M, W, acc = loop_measurement(self.controller, self.plant)
        ny, nu = M.shape[0], len(self.controller.outputs)
        return Law(M, W if np.any(W) else None, np.zeros((nu, ny)), python=self.controller, acc=acc,
                   preview=previews(self.controller, self.plant))


# ---------------------------------------------------------------- scenario [controller] kinds

@dataclass(frozen=True)
class LTIConfig:
    """``kind = "lti"``: a controller designed elsewhere, at ``path`` (.json from ``import``, .npz or .mat).

    ``controller``: the controller itself, already read (the Python API, a
    campaign job); None reads ``path`` when the run is built.
    """

    path: Path | None
    controller: LTIController | None = None
    kind: ClassVar[str] = "lti"

    @classmethod
    def parse(cls, t, base_dir: Path) -> "LTIConfig":
        return cls((base_dir / t.get("path", str)).resolve())

    def build(self, first):
        if self.controller is not None:
            c = self.controller
        elif self.path is None or not self.path.is_file():
            raise SuspensionSimError("file not found", file=str(self.path), key="controller.path")
        else:
            c = load(self.path)
        return ImportedLaw(c, _nominal_plant(first)), None


@dataclass(frozen=True)
class CallableConfig:
    """``kind = "callable"``: ``target = "module:factory"`` returns ``u = law(t, y)`` (see :class:`CallableController`).

    Keys: ``target``, ``inputs`` (signal names), ``unit`` ("N" or "kN"),
    ``sign`` (1 or -1).  The outputs are the model's actuators.
    """

    target: str | None
    inputs: tuple[str, ...] = ()
    unit: str = "N"
    sign: int = 1
    controller: CallableController | None = None
    kind: ClassVar[str] = "callable"

    @classmethod
    def parse(cls, t, base_dir: Path) -> "CallableConfig":
        inputs = t.get("inputs", list)
        if not inputs or not all(isinstance(v, str) for v in inputs):
            raise t.error("inputs", f"must be a non-empty list of signal names, got {inputs!r}")
        unit = t.get("unit", str, choices=tuple(UNITS))
        sign = t.get("sign", int, choices=tuple(SIGNS))
        return cls(t.get("target", str), tuple(inputs), unit, sign)

    def build(self, first):
        c = self.controller
        if c is None:
            c = CallableController(resolve_target(self.target), self.inputs, tuple(first.actuators), self.unit,
                                   self.sign, name=self.target.rpartition(":")[2], target=self.target)
        return CallableLaw(c, _nominal_plant(first)), None


def _nominal_plant(first) -> Plant:
    from .plants import build_plant

    return build_plant(first.name, first.values, passive=first.options.passive)
