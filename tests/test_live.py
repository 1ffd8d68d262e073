"""The live view, with a real client: a WebSocket client on loopback speaking the SDK server's
subprotocol (``foxglove.sdk.v1``) connects to ``suspension-sim run --live``, receives the channel
advertisements, subscribes, and decodes messages equal to the run's log.  No mock: the SDK's server in
a ``suspension-sim`` process; every wait is bounded.
"""
from __future__ import annotations

import asyncio
import base64
import json
import os
import queue
import signal
import struct
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
import websockets
from foxglove_schemas_protobuf.FrameTransforms_pb2 import FrameTransforms
from mcap.reader import make_reader

from scenario_files import artifact, lift_off, quarter_step
from suspension_sim.cli import main
from suspension_sim.log import read_log, record
from suspension_sim.runner import Trajectories
from suspension_sim.scenario import build_run, load_scenario

SUBPROTOCOL = "foxglove.sdk.v1"
SCENARIO = lift_off("live view", fault_time=0.05, duration=0.2)
TIMEOUT = 120.0    # s, any single wait (the machine may be busy)


class Process:
    """``suspension-sim run --live --port 0`` in a subprocess, its stderr lines on a queue."""

    def __init__(self, tmp_path: Path, speed: float):
        (tmp_path / "live.toml").write_text(SCENARIO)
        self.log = tmp_path / "live.mcap"
        self.p = subprocess.Popen(
            [sys.executable, "-m", "suspension_sim", "run", str(tmp_path / "live.toml"), "-o", str(self.log), "-q",
             "--live", "--port", "0", "--speed", str(speed)],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=os.environ.copy())
        self.lines: queue.Queue = queue.Queue()
        self.stderr: list[str] = []
        self.reader = threading.Thread(target=self._read, daemon=True)
        self.reader.start()

    def _read(self) -> None:
        for line in self.p.stderr:
            self.stderr.append(line)
            self.lines.put(line)

    def url(self) -> str:
        end = time.monotonic() + TIMEOUT
        while time.monotonic() < end:
            try:
                line = self.lines.get(timeout=1.0)
            except queue.Empty:
                assert self.p.poll() is None, "".join(self.stderr)
                continue
            if line.startswith("live: serving ws://"):
                return line.split()[2].rstrip(":")
        raise AssertionError(f"no live URL within {TIMEOUT} s: {''.join(self.stderr)}")

    def wait(self) -> int:
        try:
            return self.p.wait(timeout=TIMEOUT)
        finally:
            if self.p.poll() is None:
                self.p.kill()
            self.reader.join(TIMEOUT)    # every stderr line read


async def _subscribe_all(ws, topics_expected: int) -> dict[int, dict]:
    """Read server messages until ``topics_expected`` channels are advertised; subscribe to all."""
    channels: dict[int, dict] = {}
    info = None
    while len(channels) < topics_expected:
        msg = await asyncio.wait_for(ws.recv(), TIMEOUT)
        if isinstance(msg, str):
            op = json.loads(msg)
            if op["op"] == "serverInfo":
                info = op
            elif op["op"] == "advertise":
                channels.update({c["id"]: c for c in op["channels"]})
    assert info is not None and "time" in info["capabilities"]
    subs = [{"id": i, "channelId": cid} for i, cid in enumerate(channels)]
    await ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
    return {s["id"]: channels[s["channelId"]] for s in subs}


async def _receive(url: str, topics_expected: int, stop_after: int | None = None, on_stop=None, on_first=None):
    """Subscribe to every channel and collect ``(topic, log time, payload)`` until the server closes
    (or, with ``stop_after``, call ``on_stop`` after that many messages and keep reading until it closes);
    ``on_first()`` is called on the first message."""
    received, times = [], []
    async with websockets.connect(url, subprotocols=[SUBPROTOCOL], max_size=None, open_timeout=TIMEOUT) as ws:
        assert ws.subprotocol == SUBPROTOCOL
        subs = await _subscribe_all(ws, topics_expected)
        try:
            while True:
                msg = await asyncio.wait_for(ws.recv(), TIMEOUT)
                if isinstance(msg, bytes) and msg[0] == 0x01:      # MessageData
                    sub, log_time = struct.unpack_from("<IQ", msg, 1)
                    received.append((subs[sub]["topic"], log_time, msg[13:]))
                    if on_first is not None and len(received) == 1:
                        on_first()
                    if stop_after is not None and len(received) == stop_after:
                        on_stop()
                elif isinstance(msg, bytes) and msg[0] == 0x02:    # Time
                    times.append(struct.unpack_from("<Q", msg, 1)[0])
        except websockets.ConnectionClosed:
            pass
    return subs, received, times


def _logged(path: Path) -> dict[tuple[str, int], bytes]:
    with open(path, "rb") as f:
        return {(ch.topic, m.log_time): m.data for _, ch, m in make_reader(f).iter_messages()}


def test_a_client_receives_the_logs_messages_while_the_run_goes_on(tmp_path):
    proc = Process(tmp_path, speed=0.1)     # 0.2 s simulated, paced to 2 s
    url = proc.url()
    assert url.startswith("ws://127.0.0.1:")
    during = []     # at the first message: is the run still going (no log yet, the process alive)?

    def first() -> None:
        during.append((proc.log.exists(), proc.p.poll()))

    subs, received, times = asyncio.run(_receive(url, topics_expected=1 + 3 * 3, on_first=first))
    assert proc.wait() == 0, "".join(proc.stderr)
    err = "".join(proc.stderr)
    assert "live: stream finished" in err
    # the log is written when the run ends (atomically: it exists only whole); the first message came before
    assert during == [(False, None)], during
    assert "while it runs" in err
    out = proc.p.stdout.read()
    assert "paced by the live view" in out and "wrote " in out
    logged = _logged(proc.log)
    # every channel is advertised with the log's schema
    with open(proc.log, "rb") as f:
        summary = make_reader(f).get_summary()
    schemas = {ch.topic: summary.schemas[ch.schema_id] for ch in summary.channels.values()}
    assert {c["topic"] for c in subs.values()} == set(schemas)
    for c in subs.values():
        assert c["encoding"] == "protobuf" and c["schemaName"] == schemas[c["topic"]].name
        assert base64.b64decode(c["schema"]) == schemas[c["topic"]].data
    # every message of the log arrived, byte for byte, at its log time, in time order
    missing = sorted(set(logged) - {(topic, t) for topic, t, _ in received})
    assert not missing and len(received) == len(logged), missing[:5]
    assert {(topic, t): data for topic, t, data in received} == logged
    assert [t for _, t, _ in received] == sorted(t for _, t, _ in received)
    assert times and times == sorted(times) and times[-1] == max(t for _, t in logged)   # the clock: simulated time
    # decoded, the values are the log's: a frame of the 3D view, the signals
    log = read_log(proc.log)
    tf = [(t, FrameTransforms.FromString(d)) for topic, t, d in received if topic == "/sim/nominal/tf"]
    heave = [m.transforms[0].translation.z for _, m in tf]   # the body's height
    ticks = [round(t / 1e9 / log.trajectories.control_step) for t, _ in tf]
    assert np.allclose(np.diff(heave), np.diff(log.trajectories.qpos[0, ticks, 0]), atol=1e-12)


def test_ctrl_c_ends_the_stream_cleanly_and_the_log_is_whole(tmp_path):
    proc = Process(tmp_path, speed=0.02)    # 0.2 s simulated take 10 s: interrupted well before the end
    url = proc.url()
    log_before = []
    subs, received, _ = asyncio.run(_receive(url, topics_expected=1 + 3 * 3, stop_after=50, on_stop=lambda: (
        log_before.append(proc.log.exists()), proc.p.send_signal(signal.SIGINT))))
    rc = proc.wait()
    err = "".join(proc.stderr)
    assert rc == 130 and "Traceback" not in err, err
    after = proc.stderr[next(i for i, line in enumerate(proc.stderr) if "streaming" in line) + 1:]
    assert len(after) == 1 and after[0].startswith("live: stopped (Ctrl-C)"), err   # one line, then exit 130
    assert "error:" not in err and "stream finished" not in err
    assert log_before == [False]            # Ctrl-C came while the run went on ...
    assert 50 <= len(received) < len(_logged(proc.log))
    tr = read_log(proc.log).trajectories    # ... which then finished: the log holds the whole run
    assert tr.nsim == 3 and not tr.interrupted and tr.command.shape[1] == 200
    assert all(s.ok for s in tr.status)


ARRAYS = ("x", "qpos", "qvel", "act", "command", "ctrl", "strut_force", "tyre_force", "tyre_length",
          "rate_limited")


@pytest.mark.parametrize("case", ["compiled", "batch", "dynamic", "contact", "rolling ring"])
def test_the_runners_chunks_are_the_finished_runs_prefixes_and_their_messages_the_logs(case, tmp_path):
    """The runner's ``on_chunk`` hook, on both engines and the numpy loop of a dynamic controller: each
    call holds the run so far, equal to the finished run; the log messages built from each chunk's new
    ticks are the finished log's, byte for byte."""
    if case == "dynamic":   # the Youla controller has a state: the general numpy loop
        text = quarter_step(artifact("thesis_quarter_youla"), 0.12, "[model.uncertainty]\nM_s = 0.2\n")
        engine = "auto"
    elif case == "contact":   # a contact tyre: the numpy loop moving the road under MuJoCo contacts
        text, engine = SCENARIO.replace("[timing]", '[physics]\ntyre = "contact"\n\n[timing]'), "auto"
    elif case == "rolling ring":   # the car rolling over its strips: tyres from sensors, settled per chunk
        text = SCENARIO.replace("[timing]", '[physics]\ntyre = "ring"\nrolling = true\nspeed = 10.0\n\n[timing]')
        engine = "auto"
    else:
        text, engine = SCENARIO, case
    (tmp_path / "s.toml").write_text(text)
    s = load_scenario(tmp_path / "s.toml")
    r = build_run(s)
    chunks: list[Trajectories] = []
    tr = r.simulate(engine=engine, on_chunk=chunks.append, chunk=0.02)
    assert tr.engine == ("batch" if case == "dynamic" else "compiled" if case in ("contact", "rolling ring") else case)
    N = tr.command.shape[1]
    assert len(chunks) >= 5 and chunks[-1].command.shape[1] == N
    sizes = [c.command.shape[1] for c in chunks]
    assert sizes == sorted(sizes) and sizes[0] < N
    for c in chunks:
        k = c.command.shape[1]
        assert c.qpos.shape[1] == k + 1 and c.t[-1] == pytest.approx(k * tr.control_step)
        for name in ARRAYS:
            n = getattr(c, name).shape[1]
            assert np.array_equal(getattr(c, name), getattr(tr, name)[:, :n], equal_nan=True), name
    full = dict(record(s, r, tr).batches())
    sent, reuse, streamed = 0, {}, {}
    for c in chunks:
        k1 = c.command.shape[1]
        streamed.update(record(s, r, c, ticks=(sent, k1), reuse=reuse).batches())
        sent = k1
    assert sorted(streamed) == sorted(full)[:-1]       # every tick but the last, whose messages need the end
    assert all(streamed[t] == full[t] for t in streamed)
    assert any(len(b) > 1 for b in streamed.values())  # frames of the 3D view among them, not only signals


def test_speed_must_be_positive(tmp_path, capsys):
    (tmp_path / "s.toml").write_text(SCENARIO)
    assert main(["run", str(tmp_path / "s.toml"), "--live", "--speed", "0"]) == 2   # a usage error: one line
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--speed: must be a number > 0" in err[0]


def test_campaign_live_streams_each_finished_simulations_row(tmp_path):
    from campaign_files import quarter_campaign, read
    path = tmp_path / "c.toml"
    h2gc = Path(__file__).resolve().parents[1] / "controllers" / "thesis_quarter_h2gc_20.json"
    path.write_text(quarter_campaign([str(h2gc)], 0.05, "uncertainty = {M_s = 0.2}"))
    p = subprocess.Popen([sys.executable, "-m", "suspension_sim", "campaign", str(path), "-o", str(tmp_path / "out"),
                          "-q", "--no-plots", "--workers", "1", "--live", "--port", "0"],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    proc = Process.__new__(Process)     # the same stderr reader
    proc.p, proc.lines, proc.stderr = p, queue.Queue(), []
    proc.reader = threading.Thread(target=proc._read, daemon=True)
    proc.reader.start()
    subs, received, _ = asyncio.run(_receive(proc.url(), topics_expected=2))
    assert proc.wait() == 0, "".join(proc.stderr)
    rows = read(tmp_path / "out" / "results.csv")
    streamed = [json.loads(d) for topic, _, d in received if topic == "/campaign/simulations"]
    assert len(rows) == 3 and len(streamed) == 3
    for row, got in zip(rows, streamed):
        assert got["job"] == row["job"] and got["controller"] == row["controller"] == "thesis_quarter_h2gc_20"
        assert got["peak_body_acceleration"] == float(row["peak_body_acceleration"])
    events = [t for topic, t, _ in received if topic == "/campaign/events"]
    assert events == [0, 1_000_000_000, 2_000_000_000]
