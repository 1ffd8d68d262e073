"""``campaign --live --live-signals`` with a real client: the running batches' signals on ``/campaign/signals``.

A WebSocket client on loopback (test_live's, speaking the SDK server's subprotocol) subscribes to a
``suspension-sim campaign --live`` process; the signal messages are decoded with the schema the server
advertised (google.protobuf from its FileDescriptorSet, as Foxglove does) and compared with the
campaign's own results rows (exactly) and worst-run logs.  No mock: the SDK's server, real pool
workers, real MuJoCo; every wait is bounded.
"""
from __future__ import annotations

import asyncio
import base64
import csv
import os
import queue
import signal
import subprocess
import sys
import threading
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
from mcap.reader import make_reader

from campaign_files import quarter_campaign, read
from test_live import TIMEOUT, Process, _receive
from suspension_sim import live
from suspension_sim.campaign import REPRODUCE_ATOL, REPRODUCE_RTOL, run_job

REPO = Path(__file__).resolve().parents[1]
H2GC = str(REPO / "controllers" / "thesis_quarter_h2gc_20.json")
LQR = str(REPO / "controllers" / "thesis_quarter_lqr.json")


def _campaign(tmp_path: Path, controllers: list[str], duration: float, points: str, header: str = "") -> Path:
    path = tmp_path / "c.toml"
    path.write_text(quarter_campaign(controllers, duration, points, header))
    return path


def _start(path: Path, out: Path, *extra: str, session: bool = False) -> Process:
    """``campaign --live --port 0`` in a subprocess, with test_live's stderr reader."""
    p = subprocess.Popen([sys.executable, "-m", "suspension_sim", "campaign", str(path), "-o", str(out), "-q",
                          "--no-plots", "--live", "--port", "0", *extra],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=os.environ.copy(),
                         start_new_session=session)
    proc = Process.__new__(Process)
    proc.p, proc.lines, proc.stderr = p, queue.Queue(), []
    proc.reader = threading.Thread(target=proc._read, daemon=True)
    proc.reader.start()
    return proc


def _message_class(schema: bytes, name: str):
    fds = descriptor_pb2.FileDescriptorSet.FromString(schema)
    pool = descriptor_pool.DescriptorPool()
    for f in fds.file:
        pool.Add(f)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName(name))


def _decoded(subs: dict, received: list) -> list[tuple[int, object]]:
    """``(log time, CampaignSignals)`` of every /campaign/signals message, decoded with the advertised schema."""
    ch = next(c for c in subs.values() if c["topic"] == live.CAMPAIGN_SIGNALS_TOPIC)
    assert ch["encoding"] == "protobuf" and ch["schemaName"] == live.CAMPAIGN_SIGNALS_MESSAGE
    cls = _message_class(base64.b64decode(ch["schema"]), live.CAMPAIGN_SIGNALS_MESSAGE)
    return [(t, cls.FromString(d)) for topic, t, d in received if topic == live.CAMPAIGN_SIGNALS_TOPIC]


def _log_signals(path: Path) -> dict[str, np.ndarray]:
    """A worst-run log's one simulation (``nominal``), field by field over its ticks, from its /signals."""
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        ch = next(c for c in summary.channels.values() if c.topic == "/signals")
        schema = summary.schemas[ch.schema_id]
        cls = _message_class(schema.data, schema.name)
        ticks = [cls.FromString(m.data).nominal for _, _, m in reader.iter_messages(topics=["/signals"])]
    names = [fd.name for fd in ticks[0].DESCRIPTOR.fields]
    return {n: np.array([getattr(t, n) for t in ticks]) for n in names}


def test_a_client_receives_the_running_batches_signals_equal_to_the_campaigns_rows_and_logs(tmp_path):
    """Two batches on two pool workers: every tick of every batch arrives once, in order, at the batch's
    simulated time; decoded, each simulation's peak body acceleration and travel are its results row's
    (exactly), and the worst-run log's simulation has the streamed values."""
    path = _campaign(tmp_path, [H2GC, LQR], 0.05, "uncertainty = {M_s = 0.2}", "worst_logs = 1")
    out = tmp_path / "out"
    proc = _start(path, out, "--workers", "2", "--live-signals")
    subs, received, _ = asyncio.run(_receive(proc.url(), topics_expected=3))
    assert proc.wait() == 0, "".join(proc.stderr)
    rows = read(out / "results.csv")
    assert len(rows) == 6
    messages = _decoded(subs, received)
    by_batch: dict[str, list] = {}
    for t_ns, m in messages:
        by_batch.setdefault(m.batch_key, []).append((t_ns, m))
    batches = {r["batch"]: r["controller"] for r in rows}
    assert set(by_batch) == set(batches)
    dt, N = 1e-3, 50
    for key, msgs in by_batch.items():
        # every tick 0..N once, in order, its log time and t the batch's simulated time
        assert [round(m.t / dt) for _, m in msgs] == list(range(N + 1))
        assert [t for t, _ in msgs] == [round(k * dt * 1e9) for k in range(N + 1)]
        assert all(m.t == pytest.approx(t / 1e9, abs=1e-15) for t, m in msgs)
        assert {m.controller for _, m in msgs} == {batches[key]}
        assert len({(m.slot, m.batch) for _, m in msgs}) == 1 and msgs[0][1].slot in (0, 1)
    assert sorted(msgs[0][1].batch for msgs in by_batch.values()) == [1, 2]
    # every simulation's signals against its results row: the same numbers, so exactly equal
    labels = [r["point"] for r in rows if r["batch"] == rows[0]["batch"]]
    sims = dict(zip(labels, live.campaign_simulations(labels)))
    assert sims["nominal"] == "nominal" and sims[labels[1]] == "vertex_01"
    for r in rows:
        ticks = [getattr(m, sims[r["point"]]) for _, m in by_batch[r["batch"]]]
        acc = np.array([s.body_acc for s in ticks])
        assert np.isnan(acc[-1]) and np.all(np.isfinite(acc[:-1]))   # the last tick: states only
        assert np.abs(acc[:-1]).max() == float(r["peak_body_acceleration"])
        assert np.abs([s.travel for s in ticks]).max() == float(r["peak_travel"])
        assert ticks[0].t == 0.0 and ticks[-1].t == pytest.approx(N * dt)
    # the worst-run logs (the same simulations re-run one at a time): every streamed field, tick by tick
    with open(out / "worst" / "index.csv", newline="") as f:
        index = list(csv.DictReader(f))
    assert len(index) == 2
    for e in index:
        row = next(r for r in rows if r["job"] == e["job"])
        logged = _log_signals(out / "worst" / e["file"])
        ticks = [getattr(m, sims[row["point"]]) for _, m in by_batch[row["batch"]]]
        names = [fd.name for fd in ticks[0].DESCRIPTOR.fields]
        assert {"t", "body_acc", "travel", "strut_force_u", "tyre_force", "y_s"} <= set(names)
        assert not any(n.startswith(("qpos_", "qvel_", "act_")) for n in names)   # MuJoCo's own: not streamed
        for n in names:
            got = np.array([getattr(s, n) for s in ticks])
            assert got.shape == logged[n].shape
            np.testing.assert_allclose(got, logged[n], rtol=REPRODUCE_RTOL, atol=REPRODUCE_ATOL, err_msg=n)


def test_without_live_signals_the_rows_and_events_only_are_streamed(tmp_path):
    """``--live`` alone: two channels, the rows and the events."""
    path = _campaign(tmp_path, [H2GC], 0.05, "uncertainty = {M_s = 0.2}")
    proc = _start(path, tmp_path / "out", "--workers", "1")
    subs, received, _ = asyncio.run(_receive(proc.url(), topics_expected=2))
    assert proc.wait() == 0, "".join(proc.stderr)
    assert sorted(c["topic"] for c in subs.values()) == ["/campaign/events", "/campaign/simulations"]
    assert len([1 for topic, _, _ in received if topic == "/campaign/simulations"]) == 3

def test_without_live_the_campaign_gets_its_own_callback_and_runner_and_no_server(tmp_path, monkeypatch):
    def no_server(*args, **kwargs):
        raise AssertionError("a server was started without --live")
    monkeypatch.setattr(live, "LiveServer", no_server)

    def inner(done, total, elapsed):
        pass
    args = SimpleNamespace(live=False, port=0, live_signals=True, scheduler=None)
    with live.campaign_stream(args, None, tmp_path / "results.csv", inner) as (progress, runner):
        assert progress is inner and runner is run_job   # run_job without ``watch``: the runner gets no hook


def test_a_batch_streams_its_first_points_packed_as_the_schema_says(tmp_path):
    """The worker's side alone, in this process: a batch of 71 points sends its first LIVE_SIMULATIONS,
    every tick once; decoded with the advertised schema, their values are the results rows'."""
    from multiprocessing import Pipe
    from suspension_sim.campaign import jobs, load_campaign
    c = load_campaign(_campaign(tmp_path, [H2GC], 0.02, "uncertainty = {M_s = 0.2}\nvertices = false\n"
                                                        "interior = 70"))
    numbers, fields, simulations = live.campaign_layout(c)
    assert len(simulations) == live.LIVE_SIMULATIONS == 64
    (job,) = jobs(c)
    assert len(job.points) == 71 and numbers == {job.batch: 1}
    parent, child = Pipe()
    sent = []
    rows = run_job(job, watch=lambda r: live.BatchSignals(job, r, child, fields))
    while parent.poll():
        sent.append(parent.recv())
    pid, key, controller, dt, size = sent[0]
    assert pid == os.getpid() and key == job.batch and controller == job.controller and dt == 1e-3
    cls = _message_class(live.campaign_signals_schema(list(fields), simulations), live.CAMPAIGN_SIGNALS_MESSAGE)
    ticks = []
    for lo, blob in sent[1:]:
        assert lo == len(ticks) and len(blob) % size == 0
        ticks += [cls.FromString(blob[i:i + size]) for i in range(0, len(blob), size)]
    assert [round(m.t / dt) for m in ticks] == list(range(21))
    assert [fd.name for fd in cls.DESCRIPTOR.fields] == simulations + list(live.BATCH_FIELDS)
    for row, name in zip(rows[:64], simulations):
        acc = np.array([getattr(m, name).body_acc for m in ticks])
        assert np.abs(acc[:-1]).max() == row["peak_body_acceleration"]


@pytest.mark.parametrize("workers", ["2", "1"])
def test_ctrl_c_on_a_live_campaign_is_one_line_and_exit_130(workers, tmp_path):
    """SIGINT to the whole process group (a terminal's Ctrl-C) while a client receives the signals, from
    pool workers (which ignore it) or from the batch running in the command itself: the command ends with
    ``error: interrupted`` and 130, no traceback, no hang."""
    path = _campaign(tmp_path, [H2GC, LQR], 1.0,
                     "uncertainty = {M_s = 0.2, M_c = 0.2}\n\n[roads]\namplitude = [0.01, 0.02, 0.03]")
    proc = _start(path, tmp_path / "out", "--workers", workers, "--live-signals", session=True)
    subs, received, _ = asyncio.run(_receive(proc.url(), topics_expected=3, stop_after=100,
                                             on_stop=lambda: os.killpg(proc.p.pid, signal.SIGINT)))
    rc = proc.wait()
    err = "".join(proc.stderr)
    assert rc == 130 and "Traceback" not in err, err
    assert err.splitlines()[-1] == "error: interrupted", err
    assert len(_decoded(subs, received)) >= 100 - 2   # the signals were streaming (a row or two among them)
    rows = read(tmp_path / "out" / "results.csv") if (tmp_path / "out" / "results.csv").exists() else []
    assert len(rows) < 2 * 3 * 5   # interrupted before its end


def test_a_client_that_leaves_mid_campaign_does_not_stop_or_hang_it(tmp_path):
    """The client disconnects after its first signal messages: the campaign goes on to its end (exit 0,
    every row), with the server publishing to nobody."""
    path = _campaign(tmp_path, [H2GC, LQR], 0.5, "uncertainty = {M_s = 0.2}\n\n[roads]\namplitude = [0.01, 0.02]")
    proc = _start(path, tmp_path / "out", "--workers", "2", "--live-signals")

    async def leave(url: str) -> int:
        import websockets
        from test_live import SUBPROTOCOL, _subscribe_all
        async with websockets.connect(url, subprotocols=[SUBPROTOCOL], max_size=None, open_timeout=TIMEOUT) as ws:
            await _subscribe_all(ws, 3)
            got = 0
            while got < 20:
                msg = await asyncio.wait_for(ws.recv(), TIMEOUT)
                got += isinstance(msg, bytes) and msg[0] == 0x01
        return got

    assert asyncio.run(leave(proc.url())) == 20
    assert proc.wait() == 0, "".join(proc.stderr)
    assert len(read(tmp_path / "out" / "results.csv")) == 2 * 2 * 3


@pytest.mark.parametrize("extra, says", [([], "--live-signals streams with --live"),
                                         (["--live", "--scheduler", "tcp://127.0.0.1:1"], "not with --scheduler")])
def test_live_signals_without_live_or_on_dask_is_a_one_line_error(extra, says, capsys):
    from suspension_sim.cli import main
    assert main(["campaign", "no_such_campaign", "--live-signals", *extra]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: ") and says in err[0], err
