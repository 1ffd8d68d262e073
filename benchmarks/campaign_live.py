"""What ``campaign --live`` pays for the running batches' signals (``/campaign/signals``).

    python benchmarks/campaign_live.py [CAMPAIGN] [--repeat N] [--workers N] [--skip-hook]

Default campaign: the shipped ``quarter_beyond_polytope`` (4 batches of 44 simulations of 2 s).

1. **End to end**, in turns: ``suspension-sim campaign CAMPAIGN --live --port 0 --worst 0 --no-plots -q``
   with and without ``--live-signals``, a WebSocket client (a thread of this process, speaking
   Foxglove's subprotocol) subscribed to every channel and reading every message.  The figure is the
   campaign's own execution time (its last line, ``N simulation(s) run, ..., X s``: the batches, not the
   start-up or the wait for a client), and the CPU time of its process tree (itself, the forkserver, the
   workers; sampled from ``/proc`` every 0.1 s, Linux only) and of the client; each turn's, then the median
   ratios.
2. **In one process** (``--skip-hook`` skips it): every batch of the campaign in this process, in turns
   :func:`~suspension_sim.campaign.run_job` and the live view's runner (:class:`~suspension_sim.live.SignalsRunner`
   to a real :class:`~suspension_sim.live.SignalsRelay` and server, a client of this process subscribed):
   per batch the least thread CPU time of ``--repeat`` tries (the extra CPU a worker spends: the runner's
   smaller chunks, the signals, packing, sending), the relay's threads' CPU (receiving, publishing) and
   the client's.  Thread CPU time is what a loaded machine disturbs least.
"""
from __future__ import annotations

import argparse
import asyncio
import json
import os
import re
import statistics
import struct
import subprocess
import sys
import threading
import time

import websockets

from suspension_sim import live
from suspension_sim.campaign import jobs, load_campaign, run_job
from suspension_sim.resources import folder

SUBPROTOCOL = "foxglove.sdk.v1"


def _client(url: str, topics: int, counts: dict) -> None:
    async def read() -> None:
        async with websockets.connect(url, subprotocols=[SUBPROTOCOL], max_size=None) as ws:
            channels = {}
            while len(channels) < topics:
                op = json.loads(await ws.recv())
                if op["op"] == "advertise":
                    channels.update({c["id"]: c["topic"] for c in op["channels"]})
            subs = list(channels)
            await ws.send(json.dumps({"op": "subscribe",
                                      "subscriptions": [{"id": i, "channelId": c} for i, c in enumerate(subs)]}))
            try:
                while True:
                    msg = await ws.recv()
                    if isinstance(msg, bytes) and msg[0] == 0x01:
                        topic = channels[subs[struct.unpack_from("<I", msg, 1)[0]]]
                        counts[topic] = counts.get(topic, 0) + 1
            except websockets.ConnectionClosed:
                pass
    t0 = time.thread_time()
    asyncio.run(read())
    counts["cpu"] = time.thread_time() - t0


def _tree_cpu(root: int) -> dict[int, float]:
    """CPU seconds (user + system) of ``root`` and every descendant now alive, by pid (Linux ``/proc``)."""
    stats = {}
    for d in os.listdir("/proc"):
        if d.isdigit():
            try:
                with open(f"/proc/{d}/stat") as f:
                    fields = f.read().rsplit(")", 1)[1].split()
            except OSError:
                continue
            stats[int(d)] = (int(fields[1]), (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK"))
    tree, grew = {root}, True
    while grew:
        more = {pid for pid, (ppid, _) in stats.items() if ppid in tree} - tree
        grew, tree = bool(more), tree | more
    return {pid: stats[pid][1] for pid in tree if pid in stats}


class _CPUSampler(threading.Thread):
    """Samples the CPU time of a process tree every 0.1 s; :attr:`total` sums each process's last sample
    (a worker's CPU after its last sample is missed: the pool's workers are idle by then)."""

    def __init__(self, root: int):
        super().__init__(daemon=True)
        self.root, self.seen, self.done = root, {}, threading.Event()
        self.start()

    def run(self) -> None:
        while not self.done.wait(0.1):
            self.seen.update(_tree_cpu(self.root))

    @property
    def total(self) -> float:
        return sum(self.seen.values())


def end_to_end(campaign: str, signals: bool, workers: int | None, out: str) -> tuple[float, float, float, dict]:
    """The campaign's execution time (s), its process tree's CPU (s), the client's CPU (s), the messages
    the client got by topic."""
    argv = [sys.executable, "-m", "suspension_sim", "campaign", campaign, "-o", out, "--worst", "0", "--no-plots",
            "-q", "--live", "--port", "0"] + (["--live-signals"] if signals else [])
    argv += ["--workers", str(workers)] if workers else []
    subprocess.run(["rm", "-rf", out], check=True)
    p = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    sampler = _CPUSampler(p.pid)
    url = None
    for line in p.stderr:
        if line.startswith("live: serving ws://"):
            url = line.split()[2].rstrip(":")
            break
    assert url, "no live URL"
    counts: dict = {}
    client = threading.Thread(target=_client, args=(url, 3 if signals else 2, counts), daemon=True)
    client.start()
    stdout, stderr = p.communicate(timeout=3600)
    sampler.done.set()
    assert p.returncode == 0, stderr
    client.join(60)
    seconds = float(re.search(r"simulation\(s\) run, \d+ resumed, ([0-9.]+) s", stdout).group(1))
    return seconds, sampler.total, counts.pop("cpu"), counts


def hook_alone(campaign: str, repeat: int) -> dict[str, float]:
    """Every batch in this process, in turns without and with the live view's runner (a real relay and
    server, this module's client subscribed): per batch the least thread CPU time of ``repeat`` tries,
    summed; the relay's threads' CPU (per pass) and the client's."""
    c = load_campaign(folder("campaigns") / f"{campaign}.toml" if "/" not in campaign else campaign)
    todo = jobs(c)
    run_job(todo[0])   # warm up: imports, compiled models
    relay_cpu = []
    serve = live.SignalsRelay._serve

    def timed_serve(self, conn) -> None:   # the relay's thread, timed
        t0 = time.thread_time()
        serve(self, conn)
        relay_cpu.append(time.thread_time() - t0)
    live.SignalsRelay._serve = timed_serve
    server = live.LiveServer(0)
    relay = live.SignalsRelay(server, c)
    counts: dict = {}
    client = threading.Thread(target=_client, args=(server.url, 1, counts), daemon=True)
    client.start()
    server.wait_for_subscriber()
    runner = relay.runner()
    plain, hooked = [float("inf")] * len(todo), [float("inf")] * len(todo)
    for _ in range(repeat):
        for k, j in enumerate(todo):
            t0 = time.thread_time()
            run_job(j)
            t1 = time.thread_time()
            runner(j)
            t2 = time.thread_time()
            plain[k], hooked[k] = min(plain[k], t1 - t0), min(hooked[k], t2 - t1)
    relay.close()
    server.close()
    client.join(60)
    live.SignalsRelay._serve = serve
    return {"plain": sum(plain), "hooked": sum(hooked), "relay": sum(relay_cpu) / repeat,
            "client": counts.pop("cpu") / repeat, "messages": counts.get(live.CAMPAIGN_SIGNALS_TOPIC, 0)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("campaign", nargs="?", default="quarter_beyond_polytope")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--workers", type=int)
    ap.add_argument("--skip-hook", action="store_true")
    args = ap.parse_args()
    print(f"load average before: {os.getloadavg()}", flush=True)
    out = f"/tmp/campaign_live_bench_{os.getpid()}"
    wall, cpu, client = [], [], []
    for i in range(args.repeat):
        w1, c1, k1, counts_with = end_to_end(args.campaign, True, args.workers, out)
        w0, c0, k0, counts_without = end_to_end(args.campaign, False, args.workers, out)
        wall.append(w1 / w0)
        cpu.append(c1 / c0)
        client.append((k1, k0))
        print(f"turn {i + 1}: with signals {w1:.1f} s, campaign CPU {c1:.1f} s, client CPU {k1:.1f} s "
              f"({counts_with}); without {w0:.1f} s, {c0:.1f} s, {k0:.1f} s ({counts_without}): "
              f"{w1 / w0:.3f}x wall, {c1 / c0:.3f}x CPU; load {os.getloadavg()[0]:.2f}", flush=True)
    print(f"end to end, median of {args.repeat}: {statistics.median(wall):.3f}x wall (execution), "
          f"{statistics.median(cpu):.3f}x CPU of the campaign's processes (start-up included)", flush=True)
    if not args.skip_hook:
        h = hook_alone(args.campaign, args.repeat)
        print(f"in this process (thread CPU, each batch's best of {args.repeat}): the batches {h['plain']:.2f} s "
              f"without the live view's runner, {h['hooked']:.2f} s with it ({h['hooked'] / h['plain']:.3f}x); "
              f"per pass the relay's threads {h['relay']:.2f} s ({h['relay'] / h['plain']:.1%} of the batches), "
              f"the client {h['client']:.2f} s; {h['messages']} signal messages received", flush=True)
    print(f"load average after: {os.getloadavg()}")


if __name__ == "__main__":
    main()
