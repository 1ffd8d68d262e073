"""Watching a run live in Foxglove: the log's messages over Foxglove's WebSocket protocol.

``suspension-sim run SCENARIO --live [--port P] [--speed X]`` serves Foxglove's
WebSocket protocol through the SDK's server (``foxglove.start_server``, on a
context of its own, loopback by default) while the simulation runs: the
runner hands each chunk of newly simulated samples (about ``CHUNK`` of
simulated time) to :class:`RunStream` (its ``on_chunk`` hook), which turns
them into the log's own messages (:func:`suspension_sim.log.record` on the
run so far, for the chunk's ticks only) and publishes them at X times real
time (simulated time against wall time), with the server's clock at
simulated time.  Pacing the stream paces the run.  The first chunk waits for
a client to subscribe.  After the run, the log is written and the last
ticks (whose messages need the finished run) follow.

Ctrl-C ends the stream: the server stops, the run goes on unpaced to its
end, the log is whole, and the command exits with 130 after one line saying
so.  A second Ctrl-C interrupts the run itself (the log then holds what was
simulated).

``suspension-sim campaign CAMPAIGN --live`` waits for a client too, then
publishes each finished simulation's results row as the campaign writes it
(``/campaign/simulations``, JSON; log time = the row's index in seconds, so
that plots show one point per simulation) and a ``foxglove.Log`` line about
it (``/campaign/events``).  Its server runs until the process ends.
"""
from __future__ import annotations

import argparse
import contextlib
import csv
import json
import signal
import sys
import threading
import time
from pathlib import Path

import foxglove
from foxglove.websocket import Capability, ServerListener

from .errors import SuspensionSimError
from .log import INFO, LOG_SCHEMA, WARNING, Recording, log_message, record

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

    Each chunk's new ticks become the log's messages (:func:`record` with ``ticks``) and are published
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
        self.reuse: dict = {}  # what record() builds once per run (the road line)

    def __call__(self, trajectories) -> None:
        if self.stopped.is_set():
            return
        k1 = trajectories.command.shape[1]    # ticks 0..k1 - 1 have their inputs: final
        if k1 > self.sent:
            self._publish(record(self.scenario, self.run, trajectories, ticks=(self.sent, k1), reuse=self.reuse))

    def finish(self, rec: Recording) -> None:
        """The ticks not yet published, from the finished log's content; then let the queues drain."""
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


def campaign_progress(args, results_csv: Path, inner):
    """``campaign --live``: the progress callback to give the campaign (``inner`` itself without
    ``--live``); its server runs until the process ends."""
    if not args.live:
        return inner
    server = LiveServer(args.port)
    progress = CampaignStream(server, results_csv, inner)
    print(f"live: serving {server.url}: each finished simulation's row on /campaign/simulations; waiting for a "
          f"client, Ctrl-C to stop", file=sys.stderr, flush=True)
    server.wait_for_subscriber()
    return progress
