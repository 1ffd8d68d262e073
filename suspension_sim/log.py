"""Every run as one MCAP file, readable by Foxglove, and read back into arrays.

The layout of a log (format version ``FORMAT_VERSION`` = 3; every message protobuf):

* ``/signals`` (``suspension_sim.Signals``): one packed message per control
  tick, holding a ``suspension_sim.SimulationSignals`` per simulation (field
  ``<slug>``, ``sim_<slug>`` where the slug starts with a digit: run metadata
  ``signal_simulations``) of named scalar (double) fields (plant states by
  name, ``qpos_i``/``qvel_i``/``act_i``, ``road_<corner>``, ``command_<a>``,
  ``ctrl_<a>``, ``strut_force_<a>``, ``rate_limited_<a>``, ``tyre_force_<c>``,
  ``tyre_length_<c>``, ``travel_<c>``, ``lift_off_<c>``, ``body_acc``; flags
  are 0/1).  The last tick (``t = N dt``) holds the states; its inputs are
  NaN.  Foxglove's Plot panel plots ``/signals.nominal.body_acc``.  (Format
  2 had a topic ``/sim/<slug>/signals`` per simulation, its messages those of
  one simulation: a message per tick and simulation, 17 times as many
  messages for the full car's 17 simulations, which cost more to write than
  their bytes.)
* ``/sim/<slug>/tf`` (``foxglove.FrameTransforms``) and ``/sim/<slug>/scene``
  (``foxglove.SceneUpdate``): the 3D view (:mod:`.scene`: bodies, strut
  force arrows, the road line, airborne wheels), at >= 30 Hz (60 Hz in format 2).
* ``/sim/<slug>/events`` (``foxglove.Log``): faults, saturation and
  lift-off onsets, divergence or interruption.
* Metadata ``suspension_sim`` (format version, package versions, git
  revision, seed, engine, the tyre tier and whether its car rolls), ``scenario``, ``run`` (labels, slugs, steps,
  status, signal layout), ``parameters/<slug>``, ``metrics``.
* Attachments: the scenario file, the controller artifact (if any), the
  nominal model's MJCF (``MjSpec.to_xml``), and a CSV road's file
  (``road/<name>.csv``), so that ``suspension-sim replay`` needs nothing else.
* A run that raised before it had trajectories leaves a log of
  :func:`write_failure`: the metadata and attachments, no simulations, and
  a ``foxglove.Log`` error on ``/run/events`` saying why (``run`` metadata
  ``failed``).

``foxglove.*`` messages are built with Foxglove's protobuf classes
(``foxglove-schemas-protobuf``) and written with Foxglove's SDK
(``foxglove-sdk``: ``open_mcap``, channels, metadata, attachments); the
signals are packed by numpy into their own protobuf message, whose
descriptor is built with ``google.protobuf``.  ``benchmarks/log_overhead.py``
measures the alternatives.  Formats 1 (JSON ``foxglove.*`` messages, JSON
Schema) and 2 are still read.

Log time is simulation time: 0 ns is t = 0 (never wall-clock time).
Messages are built off the simulation loop: :func:`record` builds them for
every sink (this file, :mod:`.live`), after the run (:func:`write_run`) or
chunk by chunk while it runs (:class:`ChunkedRecording`, for the live
view).  ``suspension-sim run`` writes its log after the run: written while
the run ran, from a thread of its own, the log was measured no cheaper on
two cores (README, "logging's share").
"""
from __future__ import annotations

import contextlib
import functools
import json
import re
import struct
import subprocess
import zlib
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import foxglove
import numpy as np
from foxglove.mcap import MCAPCompression, MCAPWriteOptions
from foxglove_schemas_protobuf.Log_pb2 import Log as LogMessage
from google.protobuf import descriptor_pb2
from google.protobuf.message import DecodeError
from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap.records import Attachment, Channel, Chunk, ChunkIndex, DataEnd, Footer, Message, Metadata, Statistics
from mcap.stream_reader import StreamReader, breakup_chunk

from . import scene as scene3d
from .errors import SuspensionSimError
from .files import AtomicFile
from .metrics import CORNERS, corner_name
from .runner import Status, Trajectories

FORMAT = "suspension_sim.log"
FORMAT_VERSION = 3
READABLE_VERSIONS = ("1", "2", "3")
SCENE_RATE = scene3d.SCENE_RATE
INFO, WARNING, ERROR = LogMessage.INFO, LogMessage.WARNING, LogMessage.ERROR
LOG_SCHEMA = scene3d.schema(LogMessage)


# ---------------------------------------------------------------- the signals: protobuf, packed by numpy
#
# A simulation's tick is a proto3 message of doubles, one field per signal, all
# present, in field-number order.  Its wire format is fixed (a tag, then 8 bytes,
# per field), and so is that of a tick of the whole run (format 3: a field per
# simulation holding its message), so every tick of every simulation is one numpy
# array written with tobytes(): no per-message Python work but a slice (~1 us per
# tick, against ~50 us to fill and serialize a protobuf class of the same 80
# fields), and one message per tick to log, not one per tick and simulation.

SIGNALS_MESSAGE = "suspension_sim.Signals"              # format 3: a tick of the run; format 2: of one simulation
SIMULATION_MESSAGE = "suspension_sim.SimulationSignals"  # format 3: a tick of one simulation
SIGNALS_TOPIC = "/signals"


def _message(file, name: str, fields: list[str], type_name: str | None = None) -> None:
    F = descriptor_pb2.FieldDescriptorProto
    message = file.message_type.add(name=name)
    for i, n in enumerate(fields):
        if type_name is None:
            message.field.add(name=n, number=i + 1, type=F.TYPE_DOUBLE, label=F.LABEL_OPTIONAL)
        else:
            message.field.add(name=n, number=i + 1, type=F.TYPE_MESSAGE, type_name=type_name, label=F.LABEL_OPTIONAL)


def signals_schema(names: list[str], simulations: list[str] | None = None) -> bytes:
    """The ``FileDescriptorSet`` (proto3) of ``message Signals { double <name> = <i + 1>; ... }``, or with
    ``simulations`` (format 3) of ``message Signals { SimulationSignals <simulation> = <i + 1>; ... }`` and
    ``message SimulationSignals { double <name> = <i + 1>; ... }``."""
    file = descriptor_pb2.FileDescriptorProto(name="suspension_sim/signals.proto", package="suspension_sim",
                                              syntax="proto3")
    if simulations is None:
        _message(file, "Signals", names)
    else:
        _message(file, "Signals", simulations, type_name=f".{SIMULATION_MESSAGE}")
        _message(file, "SimulationSignals", names)
    return descriptor_pb2.FileDescriptorSet(file=[file]).SerializeToString()


def simulation_fields(slugs: list[str]) -> list[str]:
    """The field of each simulation in the run's signals message: its slug, ``sim_<slug>`` where the
    slug is not a protobuf name (starts with a digit)."""
    return _unique([s if re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", s) else f"sim_{s}" for s in slugs])


def _tag(number: int) -> list[int]:
    """The varint key of double field ``number`` (wire type 1)."""
    return scene3d.varint(number << 3 | 1)


@functools.cache   # a pure function of n, asked per pack (the live view packs every 50 ms)
def _blocks(n: int) -> tuple[tuple[int, int, int, np.ndarray], ...]:
    """The wire layout of ``n`` double fields, in blocks of equal tag length:
    ``(first field index, count, byte offset, tags (count, tag length))``.
    Fields 1-15 have 1-byte tags, 16-2047 2-byte tags."""
    if n > 2047:
        raise ValueError(f"{n} signals: at most 2047 fit this layout")
    out, at = [], 0
    for lo, hi in ((0, min(n, 15)), (15, n)):
        if hi <= lo:
            continue
        tags = np.array([_tag(i + 1) for i in range(lo, hi)], np.uint8)
        tags.flags.writeable = False
        out.append((lo, hi - lo, at, tags))
        at += (hi - lo) * (tags.shape[1] + 8)
    return tuple(out)


def _size(n: int) -> int:
    return sum(c * (t.shape[1] + 8) for _, c, _, t in _blocks(n))


def _pack_rows(a: np.ndarray) -> np.ndarray:
    """Rows of ``a`` (ticks x fields) as ``(ticks, bytes)`` uint8: each row a message of double fields."""
    rows, n = a.shape
    rec = np.tile(_template(1, n, False), (rows, 1))
    _write_values(rec, 0, a)
    return rec


def _write_values(rec: np.ndarray, at: int, a: np.ndarray) -> None:
    """Write ``a`` (ticks x fields) as the values of the message of double fields at byte ``at`` of each
    row of ``rec`` (its tags already there)."""
    for lo, count, offset, tags in _blocks(a.shape[1]):
        _view(rec, at + offset, count, tags.shape[1])["v"] = a[:, lo:lo + count]


@functools.cache   # a pure function of the layout
def _template(nsim: int, n: int, run: bool) -> np.ndarray:
    """One row of :func:`_pack_rows` (``run`` False, ``nsim`` 1) or of :func:`pack_run_signals`: every
    key and length in place, the values zero.  Tiled, then the values written: the keys are not
    written per row (writing them through the structured view costs more than the values)."""
    size = _size(n)
    message = np.zeros(size, np.uint8)
    for lo, count, at, tags in _blocks(n):
        _view(message[None], at, count, tags.shape[1])["k"] = tags
    if not run:
        message.flags.writeable = False
        return message
    total, layout = _run_layout(nsim, n)
    row = np.empty(total, np.uint8)
    for head, at in layout:
        row[at - len(head):at] = head
        row[at:at + size] = message
    row.flags.writeable = False
    return row


def _unpack_rows(rec: np.ndarray, n: int) -> np.ndarray:
    """Inverse of :func:`_pack_rows`; ValueError if a row is not in that exact layout."""
    values = np.empty((rec.shape[0], n))
    for lo, count, at, tags in _blocks(n):
        block = _view(rec, at, count, tags.shape[1])
        if not (block["k"] == tags).all():
            raise ValueError("signals message with unexpected field tags")
        values[:, lo:lo + count] = block["v"]
    return values


def _split(rec: np.ndarray) -> list[bytes]:
    return [row.tobytes() for row in rec]   # one copy per row (slicing one tobytes() copies twice)


def pack_signals(a: np.ndarray) -> list[bytes]:
    """Rows of ``a`` (ticks x fields) as protobuf messages (one simulation's, format 2)."""
    return _split(_pack_rows(a))


def unpack_signals(messages: list[bytes], n: int) -> np.ndarray:
    """Inverse of :func:`pack_signals`; ValueError if a message is not in that exact layout."""
    size = _size(n)
    if any(len(m) != size for m in messages):
        raise ValueError("signals message of unexpected length")
    return _unpack_rows(np.frombuffer(b"".join(messages), np.uint8).reshape(len(messages), size), n)


def _run_layout(nsim: int, n: int) -> tuple[int, list[tuple[np.ndarray, int]]]:
    """The wire layout of a tick of the run (format 3): its size, and per simulation its field's key
    and length (bytes) and where its message starts."""
    size, at, out = _size(n), 0, []
    for i in range(nsim):
        head = np.array(scene3d.varint((i + 1) << 3 | 2) + scene3d.varint(size), np.uint8)   # field i + 1, length-delimited
        out.append((head, at + len(head)))
        at += len(head) + size
    return at, out


def pack_run_signals(a: np.ndarray) -> list[bytes]:
    """``a`` (simulations x ticks x fields) as one Signals message per tick (format 3) holding every
    simulation's SimulationSignals."""
    nsim, rows, n = a.shape
    return _pack_run_parts([(0, 0, a)], nsim, rows, n)


def _pack_run_parts(parts: list[tuple[int, int, np.ndarray]], nsim: int, rows: int, n: int) -> list[bytes]:
    """:func:`pack_run_signals` of the array that ``parts`` (``(first tick, first field, (simulations x
    ticks x fields))``, :func:`_signal_parts`) tile: each part written straight into the messages,
    without the array."""
    _, layout = _run_layout(nsim, n)
    rec = np.tile(_template(nsim, n, True), (rows, 1))
    blocks = _blocks(n)
    for row, col, part in parts:
        r, w = part.shape[1], part.shape[2]
        for lo, count, offset, tags in blocks:   # the part's fields in each block of equal tag length
            c0, c1 = max(col, lo), min(col + w, lo + count)
            if c0 >= c1:
                continue
            step = tags.shape[1] + 8
            for i, (_, at) in enumerate(layout):
                view = _view(rec[row:row + r], at + offset + (c0 - lo) * step, c1 - c0, tags.shape[1])
                view["v"] = part[i, :, c0 - col:c1 - col]
    return _split(rec)


def unpack_run_signals(messages: list[bytes], nsim: int, n: int) -> np.ndarray:
    """Inverse of :func:`pack_run_signals`: ``(simulations, ticks, fields)``; ValueError if a message is
    not in that exact layout."""
    total, layout = _run_layout(nsim, n)
    if any(len(m) != total for m in messages):
        raise ValueError("signals message of unexpected length")
    rec = np.frombuffer(b"".join(messages), np.uint8).reshape(len(messages), total)
    size = _size(n)
    out = np.empty((nsim, len(messages), n))
    for i, (head, at) in enumerate(layout):
        if not (rec[:, at - len(head):at] == head).all():
            raise ValueError("signals message with unexpected simulation fields")
        out[i] = _unpack_rows(rec[:, at:at + size], n)
    return out


def _view(rec: np.ndarray, at: int, count: int, w: int) -> np.ndarray:
    """``(rows, count)`` records ``(tag bytes k, double v)`` at byte ``at`` of each row of ``rec``."""
    dt = np.dtype([("k", np.uint8, (w,)), ("v", "<f8")], align=False)
    return rec[:, at:at + count * dt.itemsize].view(dt)


# ---------------------------------------------------------------- the writer

class _Sink:
    """The file the SDK writes the MCAP to (``open_mcap`` takes a file-like object).

    The first failure (a full disk, an interrupt while the SDK writes) is kept, not raised: the SDK
    would report it on stderr for every message after it; :meth:`LogWriter.close` raises it, as one
    line.  After it nothing more is written (the file is discarded); the position stays consistent.
    """

    def __init__(self, file):
        self.file, self.error, self.position = file, None, 0

    def write(self, data) -> int:
        if self.error is None:
            try:
                self.file.write(data)
            except BaseException as exc:   # noqa: BLE001 - raised again by close()
                self.error = exc
        self.position += len(data)
        return len(data)

    def seek(self, offset: int, whence: int = 0) -> int:
        if self.error is None:
            try:
                self.position = self.file.seek(offset, whence)
                return self.position
            except BaseException as exc:   # noqa: BLE001 - raised again by close()
                self.error = exc
        self.position = offset if whence == 0 else self.position + offset if whence == 1 else self.position
        return self.position

    def flush(self) -> None:
        if self.error is None:
            try:
                self.file.flush()
            except BaseException as exc:   # noqa: BLE001 - raised again by close()
                self.error = exc


def write_options(compression: MCAPCompression | None = MCAPCompression.Lz4,
                  chunk_size: int = 4 << 20) -> MCAPWriteOptions:
    """The SDK's MCAP writer options of the log: LZ4 chunks of 4 MiB (``benchmarks/log_overhead.py
    --writers`` measures the alternatives end to end)."""
    return MCAPWriteOptions(compression=compression, chunk_size=chunk_size, profile="")


class LogWriter:
    """An MCAP file written through Foxglove's SDK (``open_mcap`` on a context of its own).

    A context manager writing to the path the caller gives; channels are
    protobuf, with the schema given by name and serialized ``FileDescriptorSet``.
    The SDK writes to a temporary file (:class:`_Sink`), renamed into place
    when the writer closes: the log is complete, or the previous file is left.
    ``options``: the SDK's writer options (:func:`write_options` unless given: the benchmark
    compares others).
    """

    def __init__(self, path: str | Path, options: MCAPWriteOptions | None = None):
        self.path = Path(path)
        self._context = foxglove.Context()
        self._channels: dict[str, foxglove.Channel] = {}
        options = write_options() if options is None else options
        self._writer = None
        self._out = AtomicFile(self.path)   # renamed into place by close(): complete, or the previous file
        self._sink = _Sink(self._out.file)
        try:
            self._writer = foxglove.open_mcap(self._sink, context=self._context, writer_options=options)
        except (OSError, RuntimeError) as exc:
            raise self._failed(exc) from None
        except BaseException:   # an interrupt before the with block owns the writer: no temporary file left
            self.abandon()
            raise

    def __enter__(self) -> "LogWriter":
        return self

    def __exit__(self, kind, exc, tb) -> None:
        if kind is None:
            self.close()
        elif isinstance(exc, (OSError, RuntimeError)) and _is_write_error(exc):
            raise self._failed(exc) from None
        else:   # an error or an interrupt while writing: no new file, the previous one untouched
            self.abandon()

    def close(self) -> None:
        """Finish the MCAP (summary, footer) and rename it into place; a failed write is one line."""
        if self._writer is None:
            return
        try:
            self._finish()
        except (OSError, RuntimeError) as exc:
            raise self._failed(exc) from None
        except BaseException:
            self.abandon()
            raise
        error = self._sink.error
        if isinstance(error, OSError):
            raise self._failed(error) from None
        if error is not None:   # an interrupt while the SDK wrote
            self.abandon()
            raise error
        self._out.commit()

    def _finish(self) -> None:
        if self._writer is not None:
            try:
                self._writer.close()
            finally:
                for ch in self._channels.values():
                    ch.close()
                self._writer = None

    def abandon(self) -> None:
        """No new file: the temporary one goes."""
        try:
            with contextlib.suppress(OSError, RuntimeError):
                self._finish()
        finally:
            self._out.discard()

    def _failed(self, exc) -> SuspensionSimError:
        self.abandon()
        reason = getattr(exc, "strerror", None) or (str(exc).splitlines() or ["?"])[0]
        return SuspensionSimError(f"cannot write ({reason})", file=str(self.path))

    def channel(self, topic: str, schema_name: str, schema: bytes) -> foxglove.Channel:
        """The channel of ``topic`` (protobuf ``schema_name``), registered the first time."""
        ch = self._channels.get(topic)
        if ch is None:
            ch = self._channels[topic] = foxglove.Channel(
                topic, schema=foxglove.Schema(name=schema_name, encoding="protobuf", data=schema),
                message_encoding="protobuf", context=self._context)
        return ch

    @staticmethod
    def write(channel: foxglove.Channel, time_ns: int, data: bytes) -> None:
        channel.log(data, log_time=time_ns)

    def metadata(self, name: str, data: dict[str, str]) -> None:
        self._writer.write_metadata(name, data)

    def attach(self, name: str, media_type: str, data: bytes) -> None:
        self._writer.attach(log_time=0, create_time=0, name=name, media_type=media_type, data=data)


def _is_write_error(what) -> bool:
    """The SDK's words for a failed write (its exception), or an OSError."""
    text = str(what)
    return "FoxgloveError" in text or "McapError" in text or isinstance(what, OSError)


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
class SignalColumns:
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
    def of(compiled, probes) -> "SignalColumns":
        m = compiled.model
        corners, acts = probes.names, compiled.actuators
        return SignalColumns(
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
    """The versions of the packages a log depends on."""
    return dict(_installed_versions())


@functools.cache   # a process's packages do not change while it runs
def _installed_versions() -> tuple[tuple[str, str], ...]:
    from importlib import metadata as md
    out = []
    for name in ("suspension-sim", "mujoco", "numpy", "mcap", "foxglove-sdk", "foxglove-schemas-protobuf"):
        try:
            out.append((name, _version(md.distribution(name))))
        except md.PackageNotFoundError:
            out.append((name, "unknown"))
    return tuple(out)


def _version(dist) -> str:
    """A distribution's ``Version:`` header, read from its METADATA without the email parser that
    ``importlib.metadata.version`` runs on the whole file (~4 ms a package, a quarter of a short log)."""
    text = dist.read_text("METADATA") or dist.read_text("PKG-INFO") or ""
    for line in text.splitlines():
        if not line.strip():   # the end of the headers
            break
        if line.startswith("Version:"):
            return line[len("Version:"):].strip()
    return dist.version   # an unusual file: the parser's answer


@functools.cache   # the code a process runs is the code it imported: asked once
def git_revision() -> str:
    """The commit of the checkout this package was imported from (``-dirty`` with uncommitted changes
    to tracked files), or ``unknown`` (an installed package, or no git)."""
    return _revision(_git_status())


@functools.cache   # started once, early (record() starts it): git runs while the log is built
def _git_status() -> tuple[subprocess.Popen, subprocess.Popen] | None:
    """``git rev-parse HEAD`` and ``git status`` started on the checkout holding this package, or None
    where there is none."""
    root = Path(__file__).resolve().parent.parent
    return _start_status(root)


def _start_status(root: Path) -> tuple[subprocess.Popen, subprocess.Popen] | None:
    """``git rev-parse HEAD`` and ``git status`` started (side by side) in ``root`` if ``root`` is a
    checkout (a ``.git`` there: a folder, or a worktree's file), else None: a package installed inside
    another project's repository (say a virtual environment in it) is not that project's checkout, and
    must not report its HEAD."""
    if not (root / ".git").exists():
        return None
    try:
        return tuple(subprocess.Popen(["git", *args], cwd=root, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL,
                                      text=True)
                     for args in (("rev-parse", "HEAD"), ("status", "--porcelain", "--untracked-files=no")))
    except OSError:   # no git
        return None


def _revision(status: tuple[subprocess.Popen, subprocess.Popen] | None) -> str:
    """The commit that ``status``'s ``git rev-parse`` names, ``-dirty`` if its ``git status`` lists a
    change; ``unknown`` if either fails or takes more than 5 s."""
    if status is None:
        return "unknown"
    commit, changes = (_answer(process) for process in status)
    if not commit or changes is None:
        return "unknown"
    return commit + ("-dirty" if changes else "")


def _answer(process: subprocess.Popen) -> str | None:
    """A started git command's output, stripped; None if it failed or took more than 5 s."""
    try:
        out, _ = process.communicate(timeout=5)
    except subprocess.TimeoutExpired:
        process.kill()
        process.communicate()
        return None
    return out.strip() if process.returncode == 0 else None


def log_message(time_ns: int, level: int, message: str) -> bytes:
    """A serialized ``foxglove.Log``."""
    m = LogMessage(level=level, message=message, name="suspension_sim")
    m.timestamp.seconds, m.timestamp.nanos = divmod(time_ns, 1_000_000_000)
    return m.SerializeToString()


def _corner(name: str) -> str:
    """A corner's name in full where it is one (``te`` -> ``rear left (te)``), else the name itself."""
    return corner_name(name) if name in CORNERS else name


def _events(scenario, tr: Trajectories, i: int, probes, actuators, dt: float, lo: int = 0,
            hi: int | None = None) -> list[tuple[int, int, str]]:
    """``(time_ns, level, message)`` of simulation ``i``, in time order; the saturation and lift-off
    onsets of ticks ``lo..hi - 1`` only (the rest: all)."""
    ev = []
    ns = lambda t: int(round(t * 1e9))
    w0 = max(lo - 1, 0)   # an onset at tick k is judged by tick k - 1
    for f in scenario.actuator.faults:
        what = "fails" if f.efficiency == 0 else f"derated to {f.efficiency:.0%}"
        ev.append((ns(f.time), WARNING, f"fault: actuator {_corner(f.actuator)} {what}"
                   + (" (static force lost too)" if f.static else "")))
    if probes.force_limit and tr.strut_force.shape[1]:
        sat = np.abs(tr.strut_force[i][w0:hi]) >= probes.force_limit * (1 - 1e-9)
        for j in range(sat.shape[1]):
            for k in w0 + np.flatnonzero(sat[:, j] & ~np.r_[False, sat[:-1, j]]):
                if k < lo:
                    continue
                ev.append((ns(k * dt), WARNING, f"saturation: actuator {_corner(actuators[j])} at its force limit "
                                                f"{probes.force_limit:g} N"))
    if tr.tyre_force.shape[1]:
        off = tr.tyre_force[i][w0:hi] <= 0
        for j in range(off.shape[1]):
            onsets = w0 + np.flatnonzero(off[:, j] & ~np.r_[False, off[:-1, j]])
            for k in onsets:
                if k < lo:
                    continue
                wheel = f"wheel {_corner(probes.names[j])}" if probes.names[j] else "the wheel"
                ev.append((ns(k * dt), WARNING, f"lift-off: {wheel} leaves the road"))
    st = tr.status[i]
    if not st.ok:
        level = INFO if st.reason == "interrupted" else ERROR
        ev.append((ns(st.stopped_at or 0.0), level, f"stopped at t = {st.stopped_at:g} s: {st.reason}"))
    ev.sort(key=lambda e: e[0])
    return ev


@dataclass(frozen=True)
class Topic:
    topic: str
    schema_name: str
    schema: bytes     # serialized FileDescriptorSet


@dataclass
class Recording:
    """A run's log content, built once for every sink: topics, messages by tick, metadata, attachments.

    The messages of control ticks ``span`` = ``(lo, hi)``: each simulation's signals (one per tick),
    its 3D frames (every ``stride`` ticks, :mod:`.scene`), and events.  :meth:`batches` yields them
    tick by tick (the live view paces them); :meth:`send` logs them all in the same order, in one loop.
    """

    topics: list[Topic]
    metadata: list[tuple[str, dict[str, str]]]
    attachments: list[tuple[str, str, bytes]]   # name, media type, data
    ticks_ns: list[int]
    span: tuple[int, int]
    # (topic, a message per tick from lo)
    signals: list[tuple[int, list[bytes]]] = field(default_factory=list)
    # (tf topic, tf per frame, scene per frame) per simulation, its scene topic the next; a frame every stride ticks
    frames: list[tuple[int, list[bytes], list[bytes]]] = field(default_factory=list)
    stride: int = 1
    # tick: [(topic, log time, data)]
    events: dict[int, list[tuple[int, int, bytes]]] = field(default_factory=dict)

    def _first_frame(self) -> int:
        return -(-self.span[0] // self.stride)

    def batches(self, start: int = 0) -> Iterator[tuple[int, list[tuple[int, int, bytes]]]]:
        """``(tick time ns, [(topic index, log time ns, data), ...])`` per control tick from ``start``, in
        log-time order; a tick's batch holds the events up to the next tick."""
        lo, hi = self.span
        f0 = self._first_frame()
        for k in range(max(start, lo), hi):
            tk = self.ticks_ns[k]
            out = [(i, tk, rows[k - lo]) for i, rows in self.signals]
            if k % self.stride == 0:
                j = k // self.stride - f0
                for i, tf, scene in self.frames:
                    out += [(i, tk, tf[j]), (i + 1, tk, scene[j])]
            out += self.events.get(k, [])
            yield tk, out

    def send(self, logs: list) -> None:
        """``logs[topic index](data, log_time=ns)`` for every message, in the order of :meth:`batches`:
        between the ticks that also have frames or events, the signals in a loop of their own."""
        lo, hi = self.span
        f0, stride, ticks, events = self._first_frame(), self.stride, self.ticks_ns, self.events
        signals = [(logs[i], rows) for i, rows in self.signals]
        frames = [(logs[i], logs[i + 1], tf, scene) for i, tf, scene in self.frames]
        special = sorted(set(range(f0 * stride, hi, stride) if frames else ()) | {k for k in events if lo <= k < hi})
        k = lo
        for s in special:
            _log_signals(signals, ticks, lo, k, s + 1)
            tk = ticks[s]
            if s % stride == 0:
                j = s // stride - f0
                for log_tf, log_scene, tf, scene in frames:
                    log_tf(tf[j], log_time=tk)
                    log_scene(scene[j], log_time=tk)
            for i, t_ns, data in events.get(s, ()):
                logs[i](data, log_time=t_ns)
            k = s + 1
        _log_signals(signals, ticks, lo, k, hi)


def _log_signals(signals: list, ticks: list[int], lo: int, k0: int, k1: int) -> None:
    """The signal messages of ticks ``k0..k1 - 1`` (``signals``: ``(log, a message per tick from lo)``)."""
    if len(signals) == 1:   # the log's one /signals topic
        ((log, rows),) = signals
        for tk, row in zip(ticks[k0:k1], rows[k0 - lo:k1 - lo]):
            log(row, log_time=tk)
        return
    for k in range(k0, k1):
        for log, rows in signals:
            log(rows[k - lo], log_time=ticks[k])


def record(scenario, run, trajectories: Trajectories, metrics=None, ticks: tuple[int, int] | None = None,
           reuse: dict | None = None) -> Recording:
    """Every message, metadata record and attachment of the log of ``run`` (see the module docstring).

    ``ticks = (k0, k1)``: only the messages of control ticks ``k0..k1 - 1`` (:class:`ChunkedRecording`,
    on the run so far: ``k1`` at most its last tick), and the metadata and attachments only where
    ``k1`` is the finished run's end (``N + 1``).  A tick's messages depend only on the run up to the
    next tick and on what is known before the run (scenario, road), so they equal the finished log's.
    ``reuse``: a dict kept between such calls on one run, for the parts that do not change (the road
    line, the 3D view's geometry and templates, the schemas).
    """
    from .model import probes as model_probes
    tr = trajectories
    dt = tr.control_step
    N = tr.command.shape[1]
    first = run.models[0]
    probes = None if reuse is None else reuse.get("probes")
    if probes is None:
        probes = [model_probes(c) for c in run.models]
        if reuse is not None:
            reuse["probes"] = probes
    layout = SignalColumns.of(first, probes[0])
    acts = list(first.actuators)
    slugs = _unique([slug(lab) for lab in tr.labels])
    stride = max(1, int(np.floor(1.0 / (SCENE_RATE * dt) + 1e-9)))
    tick_array = np.rint(np.arange(N + 1) * dt * 1e9).astype(np.int64)   # = round(k * dt * 1e9)
    ticks_ns = tick_array.tolist()
    lo, hi = ticks if ticks is not None else (0, N + 1)
    if not 0 <= lo <= hi <= N + 1:
        raise ValueError(f"ticks {ticks} outside the run's 0..{N}")
    if hi == N + 1:
        _git_status()   # git runs while the messages are built (the metadata asks for its answer)
    fields = _signal_fields(layout)
    sim_fields = simulation_fields(slugs)
    tf_schema = scene3d.schema(scene3d.FrameTransforms)
    scene_schema = scene3d.schema(scene3d.SceneUpdate)
    speed = scene3d.road_speed(run.road)
    frame_ticks = np.arange(-(-lo // stride) * stride, hi, stride)
    frame_times = [ticks_ns[k] for k in frame_ticks.tolist()]
    profile = run.heights if run.heights.shape[0] >= N + 1 else None   # the road, known before the run
    known_lines: list[tuple[np.ndarray, np.ndarray, list]] = []   # (road base, road, line): one per road
    datas = {} if reuse is None else reuse.setdefault("datas", {})   # MjData for the 3D poses

    signals = None if reuse is None else reuse.get("signals schema")
    if signals is None:
        signals = signals_schema(fields, sim_fields)
        if reuse is not None:
            reuse["signals schema"] = signals
    topics = [Topic(SIGNALS_TOPIC, SIGNALS_MESSAGE, signals)]
    rec = Recording(topics, [], [], ticks_ns, (lo, hi), stride=stride)
    parts = _signal_parts(tr, probes[0], lo, hi, len(fields))
    rec.signals.append((0, _pack_run_parts(parts, tr.nsim, hi - lo, len(fields))))
    deletion_templates = {} if reuse is None else reuse.setdefault("deletion", {})
    shared = scene3d.frames_at(frame_times, deletion_templates)   # the same for every simulation
    for i, sl in enumerate(slugs):
        c = run.models[i]
        road = scene3d.road_heights(c, tr, i) if profile is None else profile
        lines = None if reuse is None else reuse.get(("lines", i))
        if lines is None:
            lines = next((ln for base, h, ln in known_lines
                          if np.array_equal(base, c.road_base) and np.array_equal(h, road)), None)
        data = scene3d.data_for(c.model, datas)
        cache = {} if reuse is None else reuse.setdefault(("scene", i), {})
        if "names" not in cache:
            cache["names"] = scene3d.body_names(c)
        view = scene3d.build(c, probes[i], tr, i, sl, frame_ticks, frame_times,
                             scene3d.poses(c, tr, i, frame_ticks, data, cache["names"][0]), road, speed,
                             lines=lines, cache=cache, shared=shared)
        if lines is None:
            known_lines.append((c.road_base, road, view.lines))
        if reuse is not None:
            reuse[("lines", i)] = view.lines
        base = len(topics)
        topics += [Topic(f"/sim/{sl}/tf", "foxglove.FrameTransforms", tf_schema),
                   Topic(f"/sim/{sl}/scene", "foxglove.SceneUpdate", scene_schema),
                   Topic(f"/sim/{sl}/events", "foxglove.Log", LOG_SCHEMA)]
        rec.frames.append((base, view.tf, view.scene))
        events = [(min(max(t_ns, 0), ticks_ns[-1]), level, msg)
                  for t_ns, level, msg in _events(scenario, tr, i, probes[i], acts, dt, lo, hi)]
        at = np.searchsorted(tick_array, [e[0] for e in events], side="right") - 1
        for k, (t_ns, level, msg) in zip(at.tolist(), events):   # each event with the tick it follows
            k = max(k, 0)
            if lo <= k < hi:
                rec.events.setdefault(k, []).append((base + 2, t_ns, log_message(t_ns, level, msg)))

    if hi < N + 1:
        return rec
    rec.metadata = [("suspension_sim", _head(scenario, tr.engine)), ("scenario", _scenario_record(scenario)), ("run", {
        "labels": json.dumps(tr.labels), "slugs": json.dumps(slugs), "control_step": repr(tr.control_step),
        "physics_step": repr(tr.physics_step), **_step_record(run), "samples": str(N),
        "status": json.dumps([{"ok": s.ok, "stopped_at": s.stopped_at, "reason": s.reason} for s in tr.status]),
        "interrupted": json.dumps(bool(tr.interrupted)), "layout": json.dumps(layout.to_json()),
        "signal_fields": json.dumps(fields), "signal_simulations": json.dumps(sim_fields),
        "controller": run.controller.name, "road": json.dumps(run.road.describe(), default=str)})]
    for sl, params in zip(slugs, tr.parameters):
        rec.metadata.append((f"parameters/{sl}", {k: repr(float(v)) if isinstance(v, (int, float)) else str(v)
                                                  for k, v in params.items()}))
    if metrics:
        rec.metadata.append(("metrics", {sl: json.dumps(m.to_json()) for sl, m in zip(slugs, metrics)}))
    rec.attachments = _attachments(scenario, run, with_model=True)
    return rec


def _signal_fields(layout: SignalColumns) -> list[str]:
    """The signal fields, in field-number order: time, states, inputs, flags."""
    states = layout.states + layout.qpos + layout.qvel + layout.act + layout.travel
    inputs = (["body_acc"] + layout.road + layout.command + layout.ctrl + layout.strut_force
              + layout.tyre_force + layout.tyre_length)
    return ["t"] + states + inputs + layout.lift_off + layout.rate_limited


def _signal_values(tr: Trajectories, p0, lo: int, hi: int, n_fields: int) -> np.ndarray:
    """``(simulations, ticks lo..hi - 1, fields)``: the signals (:func:`_signal_fields` order).  The
    last tick (N) has states only (its inputs NaN)."""
    a = np.empty((tr.nsim, hi - lo, n_fields))
    for row, col, part in _signal_parts(tr, p0, lo, hi, n_fields):
        a[:, row:row + part.shape[1], col:col + part.shape[2]] = part
    return a


def _signal_parts(tr: Trajectories, p0, lo: int, hi: int, n_fields: int) -> list[tuple[int, int, np.ndarray]]:
    """:func:`_signal_values` as blocks ``(first tick - lo, first field, (simulations, ticks, fields))``
    that tile it, views of the trajectories where they can be (so that :func:`_pack_run_parts` writes
    each value once, into the messages)."""
    dt, N, nsim = tr.control_step, tr.command.shape[1], tr.nsim
    n, u = hi - lo, max(0, min(hi, N) - lo)   # ticks, of which those with inputs
    parts = [(0, 0, np.broadcast_to((np.arange(lo, hi) * dt)[None, :, None], (nsim, n, 1)))]
    travel_q = list(p0.travel_qpos)
    travel = tr.qpos[:, lo:hi][:, :, travel_q] - tr.qpos[:, :1][:, :, travel_q]
    states = [part[:, lo:hi] for part in (tr.x, tr.qpos, tr.qvel, tr.act)] + [travel]
    body_acc = np.diff(tr.qvel[:, lo:lo + u + 1, p0.heave_dof], axis=1)[:, :, None] / dt
    inputs = [body_acc, np.broadcast_to(tr.road[lo:lo + u], (nsim,) + tr.road[lo:lo + u].shape)]
    inputs += [getattr(tr, k)[:, lo:lo + u] for k in ("command", "ctrl", "strut_force", "tyre_force", "tyre_length")]
    inputs += [tr.tyre_force[:, lo:lo + u] <= 0, tr.rate_limited[:, lo:lo + u]]   # flags: 0/1
    col = 1
    for part in states:
        parts.append((0, col, part))
        col += part.shape[2]
    first_input = col
    for part in inputs:
        parts.append((0, col, part))
        col += part.shape[2]
    assert col == n_fields
    if u < n:   # the last tick's inputs
        parts.append((u, first_input, np.full((nsim, n - u, n_fields - first_input), np.nan)))
    return parts


class ChunkedRecording:
    """A run's log content chunk by chunk, as the runner reports the run (its ``on_chunk`` hook):
    :meth:`new` the messages of the ticks the run so far has finished, :meth:`rest` the rest once it has
    ended (the last ticks, metadata and attachments).  Their messages, in order, are :func:`record`'s on
    the finished run (the live view builds its messages here)."""

    def __init__(self, scenario, run):
        self.scenario, self.run = scenario, run
        self.sent = 0      # ticks recorded
        self.reuse: dict = {}

    def new(self, trajectories: Trajectories) -> Recording | None:
        """The messages of the ticks not yet recorded whose inputs the run so far holds (all but its
        last tick, whose messages need the next sample); None if there are none."""
        k1 = trajectories.command.shape[1]
        if k1 <= self.sent:
            return None
        rec = record(self.scenario, self.run, trajectories, ticks=(self.sent, k1), reuse=self.reuse)
        self.sent = k1
        return rec

    def rest(self, trajectories: Trajectories, metrics=None) -> Recording:
        """The finished (or interrupted) run's ticks not yet recorded, its metadata and attachments."""
        N = trajectories.command.shape[1]
        rec = record(self.scenario, self.run, trajectories, metrics, ticks=(min(self.sent, N + 1), N + 1),
                     reuse=self.reuse)
        self.sent = N + 1
        return rec


def write_recording(path: str | Path, rec: Recording, options: MCAPWriteOptions | None = None) -> Path:
    """Write ``rec`` to an MCAP file at ``path`` (``options``: :class:`LogWriter`'s)."""
    with LogWriter(path, options) as w:
        channels = [w.channel(t.topic, t.schema_name, t.schema) for t in rec.topics]
        rec.send([ch.log for ch in channels])
        for name, data in rec.metadata:
            w.metadata(name, data)
        for name, media_type, data in rec.attachments:
            w.attach(name, media_type, data)
    return Path(path)


def write_run(path: str | Path, scenario, run, trajectories: Trajectories, metrics=None) -> Path:
    """Write one MCAP file holding every simulation of ``run``; return its path."""
    return write_recording(path, record(scenario, run, trajectories, metrics))


def write_failure(path: str | Path, scenario, reason: str, run=None) -> Path:
    """A valid MCAP for a run that failed before its trajectories existed: metadata, attachments
    (scenario, and the controller artifact if ``run`` was built) and one ``foxglove.Log``
    error event on ``/run/events`` saying why; no signals.  :func:`read_log` reads it (no simulations,
    ``Log.failure`` set)."""
    empty = {k: [] for k in SignalColumns.__dataclass_fields__ if k != "extra"}
    metadata = [("suspension_sim", _head(scenario, None)), ("scenario", _scenario_record(scenario)), ("run", {
        "labels": "[]", "slugs": "[]", "control_step": repr(scenario.loop.control_step),
        "physics_step": repr(run.scenario.physics.timestep if run is not None else scenario.physics.timestep),
        **_step_record(run), "samples": "0", "status": "[]",
        "interrupted": "false", "layout": json.dumps(empty), "signal_fields": '["t"]', "failed": reason})]
    message = log_message(0, ERROR, f"run failed: {reason}")
    rec = Recording([Topic("/run/events", "foxglove.Log", LOG_SCHEMA)], metadata,
                    _attachments(scenario, run, with_model=False), [0], (0, 1), events={0: [(0, 0, message)]})
    return write_recording(path, rec)


def _step_record(run) -> dict[str, str]:
    """``physics_step_choice``: how the run's physics step was chosen (JSON of
    :class:`~suspension_sim.timestep.StepChoice`); logs before #16 have none (their step is ``physics_step``)."""
    step = getattr(run, "step", None)
    return {} if step is None else {"physics_step_choice": json.dumps(step.to_json())}


def _head(scenario, engine: str | None) -> dict[str, str]:
    """The ``suspension_sim`` metadata record."""
    head = {"format": FORMAT, "format_version": str(FORMAT_VERSION), "git_revision": git_revision(),
            "seed": str(scenario.loop.seed), "tyre": scenario.physics.tyre,   # the physics tier replay rebuilds
            "rolling": json.dumps(bool(scenario.physics.rolling))}
    if engine is not None:
        head["engine"] = engine   # replay uses the same one, for bit-identity
    return head | {f"version.{k}": v for k, v in _versions().items()}


def _scenario_record(scenario) -> dict[str, str]:
    return {"name": scenario.name, "file": scenario.file or "", "description": scenario.description,
            "model": scenario.model, "source": _scenario_text(scenario)}


def _attachments(scenario, run, with_model: bool) -> list[tuple[str, str, bytes]]:
    out = [(Path(scenario.file).name if scenario.file else f"{scenario.name}.toml", "application/toml",
            _scenario_text(scenario).encode())]
    if run is not None and run.artifact is not None:
        out.append((f"{run.artifact.name}.json", "application/json",
                    (json.dumps(run.artifact.to_json(), indent=1) + "\n").encode()))
    if run is not None:
        out += _imported_attachment(run.controller)
    if with_model:
        from .model import build_spec
        first = run.models[0]
        out.append((f"{first.name}.xml", "application/xml",
                    build_spec(first.name, first.values, first.options).to_xml().encode()))
        out += _road_attachment(run.road)
    return out


def _imported_attachment(controller) -> list[tuple[str, str, bytes]]:
    """A controller designed elsewhere, as replay needs it: the LTI artifact, or a Python
    callable's target and the SHA-256 of its module (replay refuses a changed one)."""
    from .imported import CallableLaw, ImportedLaw

    if isinstance(controller, ImportedLaw):
        body = controller.controller.to_json()
        return [(f"{controller.name}{LTI_SUFFIX}", "application/json", (json.dumps(body, indent=1) + "\n").encode())]
    if isinstance(controller, CallableLaw):
        c = controller.controller
        body = {"target": c.target, "sha256": c.fingerprint, "inputs": list(c.inputs), "unit": c.unit,
                "sign": c.sign}
        return [(CALLABLE_ATTACHMENT, "application/json", (json.dumps(body, indent=1) + "\n").encode())]
    return []


LTI_SUFFIX = ".lti.json"
CALLABLE_ATTACHMENT = "python_controller.json"


def _unique(slugs: list[str]) -> list[str]:
    seen: dict[str, int] = {}
    out = []
    for s in slugs:
        n = seen.get(s, 0)
        seen[s] = n + 1
        out.append(s if n == 0 else f"{s}_{n}")
    return out


def road_attachment_name(path: str) -> str:
    """The attachment name of a CSV road file (replay reads the road from it)."""
    return f"road/{Path(path).name}"


def _road_attachment(road) -> list[tuple[str, str, bytes]]:
    """A CSV road: the file itself, so that the log replays without it."""
    desc = road.describe()
    if desc.get("kind") == "csv" and desc.get("path"):
        try:
            return [(road_attachment_name(desc["path"]), "text/csv", Path(desc["path"]).read_bytes())]
        except OSError:
            return []
    return []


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


# What a damaged file makes the reader raise: mcap's errors, a short read, bad
# lengths, bad UTF-8/JSON/protobuf, lz4's RuntimeError on a corrupt chunk.
_CORRUPT = (McapError, struct.error, EOFError, OSError, ValueError, DecodeError, RuntimeError)


def read_log(path: str | Path, signals: bool = True, verify: bool = True) -> Log:
    """Read a log written by :func:`write_run` (format 1 or 2); any bad input is a one-line
    :class:`SuspensionSimError`.  ``verify``: first check every byte of it (:func:`verify_log`)."""
    path = Path(path)
    if not path.is_file():
        raise SuspensionSimError("file not found", file=str(path))
    if verify:
        verify_log(path)
    try:
        return _read(path, signals)
    except _CORRUPT as exc:
        raise SuspensionSimError(f"not a readable MCAP log ({_first_line(exc)})", file=str(path)) from None


def _first_line(exc: Exception) -> str:
    what = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
    return what[:200]


def verify_log(path: str | Path) -> None:
    """Every byte of an MCAP file checked, or a one-line :class:`SuspensionSimError` saying what is corrupt.

    The file is streamed from its magic to its footer (``mcap``'s ``StreamReader`` with
    ``validate_crcs``): the data section's CRC (which covers the header, so a tampered header is
    caught although a seeking reader never reads it), every chunk's CRC, each record's framing.  The
    summary is then held to what was read: its CRC (``Footer.summary_crc``, which ``mcap`` does not
    check), and its statistics (messages per channel, chunks, attachments, metadata, first and last
    message times) and chunk indexes to the records actually found.
    """
    path = Path(path)
    _check_magic(path)
    try:
        found = _scan(path)
    except _CORRUPT as exc:
        raise SuspensionSimError(f"corrupt MCAP log ({_first_line(exc)})", file=str(path)) from None
    problem = _summary_problem(found)
    if problem:
        raise SuspensionSimError(f"corrupt MCAP log (summary: {problem})", file=str(path))


@dataclass
class _Scan:
    """What streaming an MCAP file found, data section and summary apart."""

    messages: dict[int, int] = field(default_factory=dict)   # channel id: count
    times: list[int] = field(default_factory=list)           # first and last log time
    chunks: int = 0
    attachments: int = 0
    metadata: int = 0
    channels: dict[int, str] = field(default_factory=dict)
    data_end: bool = False
    statistics: Statistics | None = None
    chunk_indexes: int = 0
    summary_channels: dict[int, str] = field(default_factory=dict)
    footer: Footer | None = None
    summary_crc: int | None = None


def _scan(path: Path) -> _Scan:
    found = _Scan()
    with open(path, "rb") as f:
        for record in StreamReader(f, validate_crcs=True, emit_chunks=True).records:
            if isinstance(record, DataEnd):
                found.data_end = True
            elif isinstance(record, Footer):
                found.footer = record
            elif found.data_end:
                _summary_record(found, record)
            elif isinstance(record, Chunk):
                found.chunks += 1
                for inner in breakup_chunk(record, validate_crc=True):
                    _data_record(found, inner)
            else:
                _data_record(found, record)
        if found.footer is not None and found.footer.summary_start and found.footer.summary_crc:
            end = f.seek(0, 2) - 8 - 4          # the footer's CRC field, then the closing magic
            f.seek(found.footer.summary_start)
            found.summary_crc = zlib.crc32(f.read(end - found.footer.summary_start))
    return found


def _data_record(found: _Scan, record) -> None:
    if isinstance(record, Message):
        found.messages[record.channel_id] = found.messages.get(record.channel_id, 0) + 1
        found.times = [min(found.times[0], record.log_time), max(found.times[1], record.log_time)] \
            if found.times else [record.log_time, record.log_time]
    elif isinstance(record, Channel):
        found.channels[record.id] = record.topic
    elif isinstance(record, Attachment):
        found.attachments += 1
    elif isinstance(record, Metadata):
        found.metadata += 1


def _summary_record(found: _Scan, record) -> None:
    if isinstance(record, Statistics):
        found.statistics = record
    elif isinstance(record, ChunkIndex):
        found.chunk_indexes += 1
    elif isinstance(record, Channel):
        found.summary_channels[record.id] = record.topic


def _summary_problem(found: _Scan) -> str:
    """What in the summary disagrees with the data, or ``""``."""
    if not found.data_end or found.footer is None:
        return "no data end or footer"
    if found.footer.summary_crc and found.summary_crc != found.footer.summary_crc:
        return f"CRC {found.summary_crc} where the footer says {found.footer.summary_crc}"
    stats = found.statistics
    if stats is None:
        return "no statistics record"
    counts = {cid: n for cid, n in stats.channel_message_counts.items() if n}
    checks = [("messages", stats.message_count, sum(found.messages.values())),
              ("messages per channel", counts, found.messages),
              ("chunks", stats.chunk_count, found.chunks), ("chunk indexes", found.chunk_indexes, found.chunks),
              ("attachments", stats.attachment_count, found.attachments),
              ("metadata records", stats.metadata_count, found.metadata),
              ("channels", found.summary_channels, found.channels)]
    if found.times:
        checks.append(("message times", [stats.message_start_time, stats.message_end_time], found.times))
    for what, said, seen in checks:
        if said != seen:
            return f"{what}: {_show(said)} where the file holds {_show(seen)}"
    return ""


def _show(value) -> str:
    text = str(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _record(meta: dict, name: str, key: str, path: Path) -> str:
    value = meta.get(name, {}).get(key)
    if value is None:
        raise SuspensionSimError(f"log without metadata {name}.{key}", file=str(path))
    return value


def _check_magic(path: Path) -> None:
    try:
        with open(path, "rb") as f:
            magic = f.read(8)
    except OSError as exc:
        raise SuspensionSimError(f"cannot read ({exc.strerror or exc})", file=str(path)) from None
    if magic != _MAGIC:
        raise SuspensionSimError("not an MCAP file (bad magic)", file=str(path))


_MAGIC = b"\x89MCAP0\r\n"


def _read(path: Path, signals: bool) -> Log:
    _check_magic(path)
    with open(path, "rb") as f:
        reader = make_reader(f, validate_crcs=True)
        summary = reader.get_summary()
        if summary is None:
            raise SuspensionSimError("MCAP file has no summary (truncated or unfinished)", file=str(path))
        meta = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
        head = meta.get("suspension_sim")
        if head is None or head.get("format") != FORMAT:
            raise SuspensionSimError("not a suspension-sim log (no suspension_sim metadata)", file=str(path))
        version = head.get("format_version")
        if version not in READABLE_VERSIONS:
            raise SuspensionSimError(f"log format version {version}, this suspension-sim reads versions "
                                     f"{', '.join(READABLE_VERSIONS)}", file=str(path))
        decode_event = _json_event if version == "1" else _protobuf_event
        attachments = {a.name: bytes(a.data) for a in reader.iter_attachments()}
        topics = {}
        stats = summary.statistics
        for cid, ch in summary.channels.items():
            topics[ch.topic] = int(stats.channel_message_counts.get(cid, 0)) if stats else 0
        duration = (stats.message_end_time / 1e9) if stats and stats.message_count else 0.0
        slugs = json.loads(_record(meta, "run", "slugs", path))
        labels = json.loads(_record(meta, "run", "labels", path))
        layout = json.loads(_record(meta, "run", "layout", path))
        N = int(_record(meta, "run", "samples", path))
        dt = float(_record(meta, "run", "control_step", path))
        events: dict[str, list] = {sl: [] for sl in slugs}
        for _, ch, msg in reader.iter_messages(topics=[f"/sim/{sl}/events" for sl in slugs]):
            events[ch.topic.split("/")[2]].append((msg.log_time / 1e9, *decode_event(msg.data)))
        if "/run/events" in topics:
            events["run"] = [(msg.log_time / 1e9, *decode_event(msg.data))
                             for _, _, msg in reader.iter_messages(topics=["/run/events"])]
        nsim = len(slugs)
        arrays = _empty(layout, nsim, N)
        if signals:
            fields = json.loads(_record(meta, "run", "signal_fields", path))
            col = {n: j for j, n in enumerate(fields)}
            missing = sorted({n for key in ("states", "qpos", "qvel", "act", "command", "ctrl", "strut_force",
                                            "rate_limited", "tyre_force", "tyre_length", "road")
                              for n in layout[key]} - set(col))
            if missing:
                raise SuspensionSimError(f"signal fields {missing[:3]} not in the log's signal layout",
                                         file=str(path))
            for i, a in enumerate(_signal_arrays(reader, version, slugs, N, dt, len(fields), path)):
                for name, key in (("x", "states"), ("qpos", "qpos"), ("qvel", "qvel"), ("act", "act")):
                    arrays[name][i] = a[:, [col[n] for n in layout[key]]]
                for name in ("command", "ctrl", "strut_force", "rate_limited", "tyre_force", "tyre_length"):
                    arrays[name][i] = a[:N, [col[n] for n in layout[name]]]
                if i == 0:
                    arrays["road"][:] = a[:N, [col[n] for n in layout["road"]]]
        status = [Status(s["ok"], s["stopped_at"], s["reason"]) for s in json.loads(_record(meta, "run", "status", path))]
        parameters = [{k: float(v) for k, v in meta.get(f"parameters/{sl}", {}).items()} for sl in slugs]
        tr = Trajectories(labels=labels, parameters=parameters, physics_step=float(_record(meta, "run", "physics_step", path)),
                          control_step=dt, t=np.arange(N + 1) * dt, status=status,
                          interrupted=json.loads(_record(meta, "run", "interrupted", path)), **arrays)
        tr.rate_limited = tr.rate_limited.astype(bool)
        return Log(tr, slugs, meta, attachments, events, topics, duration)


def _signal_arrays(reader, version: str, slugs: list[str], N: int, dt: float, n_fields: int, path: Path):
    """Per simulation, its signals ``(N + 1, fields)``: from ``/signals`` (format 3, every simulation in
    each tick's message) or ``/sim/<slug>/signals`` (formats 1 and 2, a message per simulation and tick)."""
    tick = lambda msg: int(round(msg.log_time / 1e9 / dt))
    if version == "3":
        if not slugs:
            return []
        msgs = {tick(msg): msg.data for _, _, msg in reader.iter_messages(topics=[SIGNALS_TOPIC])}
        if sorted(msgs) != list(range(N + 1)):
            raise SuspensionSimError(f"{len(msgs)} signal messages, expected {N + 1}", file=str(path))
        return list(unpack_run_signals([msgs[k] for k in range(N + 1)], len(slugs), n_fields))
    index = {sl: i for i, sl in enumerate(slugs)}
    per_sim: list[dict[int, bytes]] = [{} for _ in slugs]
    for _, ch, msg in reader.iter_messages(topics=[f"/sim/{sl}/signals" for sl in slugs]):
        per_sim[index[ch.topic.split("/")[2]]][tick(msg)] = msg.data
    out = []
    for i, msgs in enumerate(per_sim):
        if sorted(msgs) != list(range(N + 1)):
            raise SuspensionSimError(f"simulation {slugs[i]}: {len(msgs)} signal messages, "
                                     f"expected {N + 1}", file=str(path))
        out.append(unpack_signals([msgs[k] for k in range(N + 1)], n_fields))
    return out


def _protobuf_event(data: bytes) -> tuple[int, str]:
    m = LogMessage.FromString(data)
    return int(m.level), m.message


def _json_event(data: bytes) -> tuple[int, str]:
    """A format-1 event: ``foxglove.Log`` as JSON."""
    e = json.loads(data)
    if not isinstance(e, dict) or not isinstance(e.get("level"), int) or not isinstance(e.get("message"), str):
        raise ValueError("event that is not a foxglove.Log")
    return e["level"], e["message"]


def _empty(layout: dict, nsim: int, N: int) -> dict[str, np.ndarray]:
    out = {"x": np.full((nsim, N + 1, len(layout["states"])), np.nan),
           "qpos": np.full((nsim, N + 1, len(layout["qpos"])), np.nan),
           "qvel": np.full((nsim, N + 1, len(layout["qvel"])), np.nan),
           "act": np.full((nsim, N + 1, len(layout["act"])), np.nan),
           "road": np.full((N, len(layout["road"])), np.nan)}
    for k in ("command", "ctrl", "strut_force", "rate_limited", "tyre_force", "tyre_length"):
        out[k] = np.full((nsim, N, len(layout[k])), np.nan)
    return out
