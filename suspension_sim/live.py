"""Watching a run live in Foxglove: the log's messages over Foxglove's WebSocket protocol.

``suspension-sim run SCENARIO --live [--port P] [--speed X]`` serves Foxglove's
WebSocket protocol through the SDK's server (``foxglove.start_server``, on a
context of its own, loopback by default) while the simulation runs: the
runner hands each chunk of newly simulated samples (about ``CHUNK`` of
simulated time) to :class:`RunStream` (its ``on_chunk`` hook), which turns
them into the log's own messages (:class:`suspension_sim.log.ChunkedRecording`)
and publishes them at X times real time (simulated
time against wall time), with the server's clock at simulated time.  Pacing
the stream paces the run.  The first chunk waits for a client to subscribe.
After the run, the log is written and the last ticks (whose messages need
the finished run) follow.

Ctrl-C ends the stream: the server stops, the run goes on unpaced to its
end, the log is whole, and the command exits with 130 after one line saying
so.  A second Ctrl-C interrupts the run itself (the log then holds what was
simulated).

``suspension-sim campaign CAMPAIGN --live`` waits for a client too, then
publishes each finished simulation's results row as the campaign writes it
(``/campaign/simulations``, JSON; log time = the row's index in seconds, so
that plots show one point per simulation) and a ``foxglove.Log`` line about
it (``/campaign/events``), and the running batches' signals on
``/campaign/signals`` (``suspension_sim.CampaignSignals``, protobuf; with
``--live-signals``, not on Dask): one message per control tick of a
running batch, stamped with the batch's simulated time, holding a
``SimulationSignals`` per campaign point (the first ``LIVE_SIMULATIONS`` = 64
of them; the log's fields by name, but MuJoCo's ``qpos_i``/``qvel_i``/``act_i``;
the point's slug as in a log, e.g. ``nominal``, ``vertex_01``) and the
batch's ``t`` (its simulated time, s),
``slot`` (the worker running it, 0 .. workers - 1), ``batch`` (its number,
1 .. batches), ``controller`` and ``batch_key`` (the results rows'
``batch``).  Each job's runner, in a pool worker or in this process, sends
the new ticks of every chunk (the runner's ``on_chunk``, every 5% of the
run) through a Unix socket to a thread of this process
(:class:`SignalsRelay`), which publishes them unpaced.  To plot the running
simulations in Foxglove's Plot panel: a series per worker,
``/campaign/signals{slot==0}.nominal.body_acc``,
``/campaign/signals{slot==1}.nominal.body_acc``, ... (a filter on the top
message keeps one worker's batches; ``{batch==3}`` one batch,
``{controller=="passive"}`` one controller), against the timestamp or the
path ``/campaign/signals{slot==0}.t``; each new batch on a worker starts
again at t = 0.  A campaign without ``--live`` has no server, no relay and
no hook in its runner.  Its server runs until the process ends.
"""
from __future__ import annotations

import argparse
import contextlib
import csv
import json
import os
import pickle
import signal
import sys
import threading
import time
from dataclasses import dataclass, replace
from multiprocessing import AuthenticationError
from multiprocessing.connection import Client, Listener
from pathlib import Path

import foxglove
import numpy as np
from foxglove.websocket import Capability, ServerListener
from google.protobuf import descriptor_pb2

from .errors import SuspensionSimError
from .log import INFO, LOG_SCHEMA, WARNING, ChunkedRecording, Recording, log_message
from .log import (SignalColumns, _signal_fields, _signal_values, _unique, pack_run_signals, signals_schema,
                  simulation_fields, slug)   # campaign --live: the running batches' signals
from .scene import varint

DEFAULT_PORT = 8765
GRACE = 0.3   # s after the first subscription, for a client's other subscriptions to arrive
DRAIN = 1.0   # s between the last message and stopping the server
CHUNK = 0.05  # s of simulated time per chunk the runner hands the live view


class _Subscriptions(ServerListener):
    """A server listener that notes the first subscription."""

    def __init__(self) -> None:
        self.subscribed = threading.Event()

    def on_subscribe(self, client, channel) -> None:
        self.subscribed.set()


class LiveServer:
    """Foxglove's WebSocket server, on a context of its own; a context manager."""

    def __init__(self, port: int = DEFAULT_PORT, host: str = "127.0.0.1", name: str = "suspension-sim"):
        self.context = foxglove.Context()
        self._listener = _Subscriptions()
        self._channels: list[foxglove.Channel] = []
        try:
            self.server = foxglove.start_server(name=name, host=host, port=port, context=self.context,
                                                capabilities=[Capability.Time], server_listener=self._listener)
        except RuntimeError as exc:   # the SDK's error for a port it cannot bind
            raise SuspensionSimError(f"cannot serve the live view on {host}:{port} ({exc})", key="--port") from None
        self.host = host

    @property
    def port(self) -> int:
        return self.server.port

    @property
    def url(self) -> str:
        return f"ws://{self.host}:{self.port}"

    def __enter__(self) -> "LiveServer":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        for ch in self._channels:
            ch.close()
        self._channels = []
        self.server.stop()

    def channel(self, topic: str, schema_name: str, schema: bytes | dict, encoding: str = "protobuf"):
        """A channel on this server: protobuf (``schema`` a FileDescriptorSet) or JSON (a JSON Schema)."""
        if encoding == "json":
            ch = foxglove.Channel(topic, schema=schema, message_encoding="json", context=self.context)
        else:
            ch = foxglove.Channel(topic, schema=foxglove.Schema(name=schema_name, encoding=encoding, data=schema),
                                  message_encoding=encoding, context=self.context)
        self._channels.append(ch)
        return ch

    def wait_for_subscriber(self, timeout: float | None = None, stop: threading.Event | None = None) -> bool:
        """Block until a client subscribes to a channel (True), or ``timeout`` s pass or ``stop`` is set
        (False)."""
        end = None if timeout is None else time.monotonic() + timeout
        while not self._listener.subscribed.wait(0.1):   # short waits: Ctrl-C gets through
            if end is not None and time.monotonic() >= end or stop is not None and stop.is_set():
                return False
        if stop is not None:
            return not stop.wait(GRACE)
        time.sleep(GRACE)
        return True

    def broadcast_time(self, time_ns: int) -> None:
        self.server.broadcast_time(time_ns)


def advertise(rec: Recording, server: LiveServer) -> list:
    """A channel on ``server`` for each topic of ``rec``, in its order."""
    return [server.channel(t.topic, t.schema_name, t.schema) for t in rec.topics]


class RunStream:
    """The live view of one run: the runner's ``on_chunk`` hook, then :meth:`finish` with the log's content.

    Each chunk's new ticks become the log's messages (:class:`ChunkedRecording`) and are published
    paced at ``speed`` times real time: the hook sleeps until each tick's simulated time, so the
    run goes at that pace.  The last tick of each chunk is held back until the next chunk: its message
    needs the next sample.  After :meth:`stop` (Ctrl-C) the hook returns at once.
    """

    def __init__(self, scenario, run, server: LiveServer, speed: float = 1.0, say=lambda msg: None):
        if not speed > 0:
            raise SuspensionSimError(f"--speed must be > 0, got {speed:g}", key="--speed")
        self.scenario, self.run, self.server, self.speed, self.say = scenario, run, server, speed, say
        self.stopped = threading.Event()
        self.channels: list | None = None
        self.sent = 0          # ticks published
        self.start = 0.0       # monotonic time of simulated t = 0
        self.chunks = ChunkedRecording(scenario, run)   # the log's own messages, chunk by chunk

    def __call__(self, trajectories) -> None:
        if self.stopped.is_set():
            return
        rec = self.chunks.new(trajectories)   # ticks 0..k1 - 1 have their inputs: final
        if rec is not None:
            self._publish(rec)

    def finish(self, rec: Recording) -> None:
        """The ticks not yet published, from the finished log's content (the whole of it, or its rest:
        :meth:`ChunkedRecording.rest`); then let the queues drain."""
        if self.stopped.is_set():
            return
        self._publish(rec)
        if not self.stopped.is_set():
            self.stopped.wait(DRAIN)   # the server sends from its own queues: let them empty before it stops

    def stop(self) -> None:
        self.stopped.set()

    def _publish(self, rec: Recording) -> None:
        if self.channels is None:
            self.channels = advertise(rec, self.server)
            if not self.server.wait_for_subscriber(stop=self.stopped):
                return
            duration = self.scenario.loop.duration
            self.say(f"streaming {duration:g} s of simulated time at {self.speed:g}x real time, while it runs")
            self.start = time.monotonic()
        for t_ns, batch in rec.batches(self.sent):
            delay = self.start + t_ns / 1e9 / self.speed - time.monotonic()
            if delay > 0 and self.stopped.wait(delay):
                return
            for index, time_ns, data in batch:
                self.channels[index].log(data, log_time=time_ns)
            self.server.broadcast_time(t_ns)
            self.sent += 1


@contextlib.contextmanager
def first_interrupt_calls(action):
    """The first Ctrl-C (SIGINT) calls ``action`` instead of raising; a second one raises as usual.
    Only in the main thread (elsewhere Python cannot set a handler): there Ctrl-C is left alone."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.getsignal(signal.SIGINT)

    def handler(signum, frame):
        signal.signal(signal.SIGINT, previous)
        action()

    signal.signal(signal.SIGINT, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


# ---------------------------------------------------------------- the command line

def add_arguments(p: argparse.ArgumentParser, what: str = "run") -> None:
    """``--live``, ``--port`` (and ``--speed`` for a run)."""
    p.add_argument("--live", action="store_true",
                   help=f"stream the {what} to Foxglove over its WebSocket protocol (open a Foxglove WebSocket "
                        f"connection to ws://127.0.0.1:PORT)")
    p.add_argument("--port", type=int, default=DEFAULT_PORT, help=f"with --live: port (default {DEFAULT_PORT}; "
                                                                   f"0 picks a free one)")
    if what == "run":
        p.add_argument("--speed", type=_positive, default=1.0,
                       help="with --live: simulated seconds per wall-clock second (default 1, real time)")


def _positive(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        value = float("nan")
    if not value > 0:
        raise argparse.ArgumentTypeError(f"must be a number > 0, got {text!r}")
    return value


@contextlib.contextmanager
def run_stream(args, scenario, run):
    """``run --live``: the :class:`RunStream` to hand the runner (None without ``--live``), its server
    serving until the block ends; the first Ctrl-C in the block ends the stream (one line on stderr)."""
    if not args.live:
        yield None
        return
    say = lambda msg: print(f"live: {msg}", file=sys.stderr, flush=True)
    with LiveServer(args.port) as server:
        stream = RunStream(scenario, run, server, args.speed, say)

        def interrupted() -> None:
            stream.stop()
            say("stopped (Ctrl-C); the run goes on unpaced, its log will be whole")

        say(f"serving {server.url} (Foxglove: Open connection, Foxglove WebSocket); the run starts when a "
            f"client subscribes; Ctrl-C to stop")
        with first_interrupt_calls(interrupted):
            yield stream
            if stream.sent and not stream.stopped.is_set():
                say("stream finished")


class CampaignStream:
    """``campaign --live``: a progress callback that also publishes each new results row."""

    SCHEMA = {"type": "object", "title": "suspension_sim.CampaignRow", "additionalProperties": True}

    def __init__(self, server: LiveServer, results_csv: Path, inner=None):
        self.server, self.path, self.inner = server, Path(results_csv), inner
        self.rows = server.channel("/campaign/simulations", "suspension_sim.CampaignRow", self.SCHEMA, "json")
        self.events = server.channel("/campaign/events", "foxglove.Log", LOG_SCHEMA)
        self.offset, self.header, self.count = 0, None, 0

    def __call__(self, done: int, total: int, elapsed: float) -> None:
        if self.inner is not None:
            self.inner(done, total, elapsed)
        for row in self._new_rows():
            t_ns = self.count * 1_000_000_000
            self.rows.log(json.dumps({k: _number(v) for k, v in row.items()}).encode(), log_time=t_ns)
            ok = row.get("stable", "") == "True"
            what = ", ".join(f"{k}={row[k]}" for k in ("controller", "point", "road", "status",
                                                       "peak_body_acceleration") if row.get(k))
            self.events.log(log_message(t_ns, INFO if ok else WARNING, f"simulation {self.count + 1}: {what}"),
                            log_time=t_ns)
            self.server.broadcast_time(t_ns)
            self.count += 1
        if done >= total:
            time.sleep(DRAIN)   # the server stops when the process ends: let its queues empty first

    def _new_rows(self) -> list[dict]:
        """The rows appended to the results CSV since the last call (whole lines only)."""
        try:
            with open(self.path, "rb") as f:
                f.seek(self.offset)
                data = f.read()
        except OSError:
            return []
        end = data.rfind(b"\n") + 1
        self.offset += end
        lines = data[:end].decode().splitlines()
        if self.header is None and lines:
            self.header = next(csv.reader([lines.pop(0)]))
        return [dict(zip(self.header, values)) for values in csv.reader(lines)]


def _number(v: str):
    try:
        return float(v)
    except ValueError:
        return v


CAMPAIGN_SIGNALS_TOPIC = "/campaign/signals"
CAMPAIGN_SIGNALS_MESSAGE = "suspension_sim.CampaignSignals"
BATCH_FIELDS = ("t", "slot", "batch", "controller", "batch_key")   # after the simulations' fields
LIVE_SIMULATIONS = 64   # a batch's first points streamed: a message per tick holds them all (~150 B each)


@contextlib.contextmanager
def campaign_stream(args, campaign, results_csv: Path, inner):
    """``campaign --live``: ``(progress, run)`` to give :func:`~suspension_sim.campaign.run_campaign`:
    without ``--live``, ``inner`` itself and :func:`~suspension_sim.campaign.run_job` (nothing else
    runs: no server, no hook in the runner); with it, a progress callback that also publishes each new
    results row, and with ``args.live_signals`` (``--live-signals``; not on Dask) a job runner that
    streams the running batches' signals (:class:`SignalsRelay`).  The server runs until the process ends."""
    from .campaign import run_job
    if not args.live:
        yield inner, run_job
        return
    server = LiveServer(args.port)
    progress = CampaignStream(server, results_csv, inner)
    signals = args.live_signals and not args.scheduler
    relay = SignalsRelay(server, campaign) if signals else None
    what = "each finished simulation's row on /campaign/simulations" + (
        f", the running batches' signals on {CAMPAIGN_SIGNALS_TOPIC}" if signals else "")
    print(f"live: serving {server.url}: {what}; waiting for a client, Ctrl-C to stop", file=sys.stderr, flush=True)
    finished = False
    try:
        server.wait_for_subscriber()
        yield progress, (relay.runner() if relay else run_job)
        finished = True
    finally:
        if relay is not None:
            relay.close(drain=finished)


def campaign_signal_fields(compiled, probes) -> tuple[list[str], list[int], int]:
    """The fields of each simulation on ``/campaign/signals``: the log's signal fields but MuJoCo's
    ``qpos_i``, ``qvel_i``, ``act_i`` (their number changes with the tyre tier, which a campaign may sweep;
    the plant's states by name remain).  Also their columns among the log's, and the log's count."""
    layout = SignalColumns.of(compiled, probes)
    every = _signal_fields(layout)
    internal = set(layout.qpos + layout.qvel + layout.act)
    keep = [i for i, name in enumerate(every) if name not in internal]
    return [every[i] for i in keep], keep, len(every)


def campaign_simulations(labels: list[str]) -> list[str]:
    """The field of each simulation (campaign point) in a ``CampaignSignals`` message: the log's
    (:func:`~suspension_sim.log.simulation_fields`), ``sim_<slug>`` where that is a batch field's name."""
    names = simulation_fields(_unique([slug(label) for label in labels]))
    return [f"sim_{n}" if n in BATCH_FIELDS else n for n in names]


def campaign_layout(campaign) -> tuple[dict[str, int], tuple[str, ...], list[str]]:
    """Of a campaign's ``/campaign/signals``: each batch's number by its key, the fields of a simulation
    (:func:`campaign_signal_fields`, from one model: the campaign has one) and the simulations' fields."""
    from .campaign import jobs
    from .model import compile_model, probes
    all_jobs = jobs(campaign)
    first = all_jobs[0]
    compiled = compile_model(first.scenario().model, first.points[0].values, scene=False)
    fields = tuple(campaign_signal_fields(compiled, probes(compiled))[0])
    return ({j.batch: n + 1 for n, j in enumerate(all_jobs)}, fields,
            campaign_simulations([p.label for p in first.points])[:LIVE_SIMULATIONS])


def campaign_signals_schema(fields: list[str], simulations: list[str]) -> bytes:
    """The ``FileDescriptorSet`` of ``message CampaignSignals { SimulationSignals <simulation> = 1..n;
    double t; uint32 slot; uint32 batch; string controller; string batch_key; }``, ``SimulationSignals``
    being the log's (:func:`~suspension_sim.log.signals_schema`) on ``fields``."""
    F = descriptor_pb2.FieldDescriptorProto
    fds = descriptor_pb2.FileDescriptorSet.FromString(signals_schema(fields, simulations))
    file = fds.file[0]
    file.name = "suspension_sim/campaign_signals.proto"
    top = file.message_type[0]
    top.name = CAMPAIGN_SIGNALS_MESSAGE.split(".")[1]
    for j, (name, kind) in enumerate(zip(BATCH_FIELDS, (F.TYPE_DOUBLE, F.TYPE_UINT32, F.TYPE_UINT32,
                                                         F.TYPE_STRING, F.TYPE_STRING))):
        top.field.add(name=name, number=len(simulations) + 1 + j, type=kind, label=F.LABEL_OPTIONAL)
    return fds.SerializeToString()


def _field_bytes(number: int, value) -> bytes:
    """One protobuf field: a uint32 (varint) or a string."""
    if isinstance(value, int):
        return bytes(varint(number << 3) + varint(value))
    data = value.encode()
    return bytes(varint(number << 3 | 2) + varint(len(data))) + data


class SignalsRelay:
    """``campaign --live``: the running batches' signals, from wherever they run, on ``/campaign/signals``.

    Each batch's job runner (:meth:`runner`, picklable: pool workers run it) connects to this process
    (a ``multiprocessing.connection`` Unix socket, with a random key) and its ``on_chunk`` hook sends
    every chunk's new ticks, packed (:class:`BatchSignals`); a thread per connection here adds the batch's
    fields and logs one ``CampaignSignals`` message per control tick, at the batch's simulated time.
    ``slot``: the worker process running it (0 .. workers - 1, in the order they first send), so that
    a plot follows one worker; ``batch``: its number in the campaign (1 .. batches, as the jobs are
    listed); ``batch_key``: the results rows' ``batch``.
    """

    def __init__(self, server: LiveServer, campaign):
        self.numbers, self.fields, self.simulations = campaign_layout(campaign)
        self.channel = server.channel(CAMPAIGN_SIGNALS_TOPIC, CAMPAIGN_SIGNALS_MESSAGE,
                                      campaign_signals_schema(list(self.fields), self.simulations))
        self.key = os.urandom(32)
        try:
            self.listener = Listener(family="AF_UNIX", authkey=self.key)   # in a private temporary folder
        except OSError as exc:
            raise SuspensionSimError(f"cannot open the socket the workers send their signals to ({exc})",
                                     key="--live-signals") from None
        self.slots: dict[int, int] = {}
        self.lock = threading.Lock()
        self.closing = threading.Event()
        self.threads: list[threading.Thread] = []
        self.published = 0   # messages logged: if any, let the server's queues drain at the end
        self.accepter = threading.Thread(target=self._accept, name="campaign-signals", daemon=True)
        self.accepter.start()

    def runner(self) -> "SignalsRunner":
        return SignalsRunner(self.listener.address, self.key, self.fields)

    def close(self, drain: bool = True, timeout: float = 5.0) -> None:
        """Stop accepting; let the connections still open (batches that end now) finish, ``timeout`` s at
        most each (after an interrupt their workers are gone: they end at once); then, with ``drain``,
        let the server's queues empty."""
        self.closing.set()
        with contextlib.suppress(OSError, EOFError, AuthenticationError):
            Client(self.listener.address, authkey=self.key).close()   # wakes accept()
        self.accepter.join(timeout)
        for t in list(self.threads):
            t.join(timeout)
        self.listener.close()
        if drain and self.published:
            time.sleep(DRAIN)   # the server stops when the process ends

    def _accept(self) -> None:
        while not self.closing.is_set():
            try:
                conn = self.listener.accept()
            except (OSError, EOFError, AuthenticationError):
                continue
            if self.closing.is_set():
                conn.close()
                return
            t = threading.Thread(target=self._serve, args=(conn,), name="campaign-signals-batch", daemon=True)
            self.threads = [th for th in self.threads if th.is_alive()] + [t]
            t.start()

    def _serve(self, conn) -> None:
        """One batch: its head ``(pid, batch key, controller, dt, message size)``, then its chunks
        ``(first tick, blob)`` until the worker closes the connection."""
        with conn:
            try:
                pid, key, controller, dt, size = conn.recv()
                with self.lock:
                    slot = self.slots.setdefault(pid, len(self.slots))
                n = len(self.simulations) + 2   # the first field after the simulations' and t
                tail = b"".join(_field_bytes(n + j, v) for j, v in
                                enumerate((slot, self.numbers.get(key, 0), controller, key)))
                while True:
                    lo, blob = conn.recv()
                    self._publish(lo, blob, size, tail, dt)
            except (EOFError, OSError, pickle.UnpicklingError):   # the batch ended, or its worker was
                return                                              # terminated or interrupted mid-send

    def _publish(self, lo: int, blob: bytes, size: int, tail: bytes, dt: float) -> None:
        count = len(blob) // size
        ticks_ns = np.rint(np.arange(lo, lo + count) * dt * 1e9).astype(np.int64).tolist()
        log = self.channel.log
        for j, t_ns in enumerate(ticks_ns):
            log(blob[j * size:(j + 1) * size] + tail, log_time=t_ns)
        self.published += count


@dataclass(frozen=True)
class SignalsRunner:
    """A campaign job runner (picklable) that streams its batch's signals to a :class:`SignalsRelay`:
    :func:`~suspension_sim.campaign.run_job` with a :class:`BatchSignals` hook.  If the relay cannot be
    reached (it closed) the batch runs without it; if it goes away during the batch, the hook stops."""

    address: str
    key: bytes
    fields: tuple[str, ...]

    def __call__(self, job) -> list[dict]:
        from .campaign import run_job
        try:
            conn = Client(self.address, authkey=self.key)
        except (OSError, EOFError, AuthenticationError):
            return run_job(job)
        with conn:
            return run_job(job, watch=lambda run: BatchSignals(job, run, conn, self.fields))


class BatchSignals:
    """The runner's ``on_chunk`` hook of one batch: each chunk's new ticks as ``CampaignSignals``
    messages but for the batch's own fields (the relay adds those), sent to the relay in one blob.
    A tick is sent once its inputs are known; the last (states only) with the last chunk.  Only the
    batch's first :data:`LIVE_SIMULATIONS` points (its nominal and vertices first) are streamed."""

    def __init__(self, job, run, conn, fields: tuple[str, ...]):
        from .model import probes
        self.conn, self.probes = conn, probes(run.models[0])
        names, self.keep, self.n_all = campaign_signal_fields(run.models[0], self.probes)
        self.N = run.scenario.loop.samples
        self.sent = 0
        self.live = tuple(names) == fields   # one model per campaign: always, unless a bug says otherwise
        self.nsim = nsim = min(len(run.models), LIVE_SIMULATIONS)
        self.t_tag = bytes(varint((nsim + 1) << 3 | 1))
        size = _run_size(nsim, len(names)) + len(self.t_tag) + 8
        if self.live:
            self._send((os.getpid(), job.batch, job.controller, run.scenario.loop.control_step, size))

    def __call__(self, trajectories) -> None:
        k1 = trajectories.command.shape[1]   # ticks 0..k1 - 1 have their inputs
        hi = k1 + 1 if k1 >= self.N else k1
        if not self.live or hi <= self.sent:
            return
        tr = trajectories if trajectories.nsim <= self.nsim else _first(trajectories, self.nsim)
        a = _signal_values(tr, self.probes, self.sent, hi, self.n_all)[:, :, self.keep]
        rows = np.frombuffer(b"".join(pack_run_signals(a)), np.uint8).reshape(hi - self.sent, -1)
        t = np.empty((hi - self.sent, len(self.t_tag) + 8), np.uint8)
        t[:, :len(self.t_tag)] = np.frombuffer(self.t_tag, np.uint8)
        t[:, len(self.t_tag):] = (np.arange(self.sent, hi) * tr.control_step).astype("<f8")[:, None].view(np.uint8)
        self._send((self.sent, np.hstack([rows, t]).tobytes()))
        self.sent = hi

    def _send(self, message) -> None:
        try:
            self.conn.send(message)
        except OSError:   # the relay is gone: the batch goes on, unwatched
            self.live = False


_PER_SIMULATION = ("x", "qpos", "qvel", "act", "command", "ctrl", "strut_force", "tyre_force", "tyre_length",
                   "rate_limited")


def _first(tr, n: int):
    """The first ``n`` simulations of ``tr`` (views)."""
    return replace(tr, labels=tr.labels[:n], parameters=tr.parameters[:n], status=tr.status[:n],
                   **{name: getattr(tr, name)[:n] for name in _PER_SIMULATION})


def _run_size(nsim: int, n: int) -> int:
    """The bytes of one tick of :func:`~suspension_sim.log.pack_run_signals` for ``nsim`` simulations of
    ``n`` fields."""
    return len(pack_run_signals(np.zeros((nsim, 1, n)))[0])
