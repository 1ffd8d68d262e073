"""What ``run --live`` costs the loop, unpaced: small chunks, and the log's messages built per chunk.

    python benchmarks/live_chunks.py [SCENARIO ...] [--repeat N] [--chunk S]

For each scenario (default: the bench's 15 s experiment and the full car's ±50% bump), in the same
process, in turns, best of ``--repeat`` (CPU time of this process):

* ``default``: ``Run.simulate()`` as ``run`` does without ``--live`` (chunks of 5% of the run);
* ``chunks``: the same with ``on_chunk`` a no-op every ``--chunk`` s of simulated time (0.05 s,
  ``live.CHUNK``): the cost of the smaller chunks alone;
* ``messages``: ``on_chunk`` builds each chunk's log messages as the live view does
  (``log.record`` with ``ticks``), without a server or pacing;
* ``log``: building the whole log's messages once after the run (what ``run`` does anyway).

Ratios are against ``default``.  With ``--live`` the run is paced to real time, so at ``--speed 1``
these costs only matter where they exceed the simulated time.
"""
from __future__ import annotations

import argparse
import time

from suspension_sim import live
from suspension_sim.log import record
from suspension_sim.resources import folder
from suspension_sim.scenario import build_run, load_scenario


def _cpu(fn) -> float:
    t0 = time.process_time()
    fn()
    return time.process_time() - t0


def measure(name: str, repeat: int, chunk: float) -> dict[str, float]:
    s = load_scenario(folder("scenarios") / f"{name}.toml")
    r = build_run(s)
    r.simulate(threads=1)   # warm up

    def messages() -> None:
        state, reuse = {"sent": 0}, {}

        def hook(tr) -> None:
            k1 = tr.command.shape[1]
            for _ in record(s, r, tr, ticks=(state["sent"], k1), reuse=reuse).batches():
                pass
            state["sent"] = k1
        r.simulate(threads=1, on_chunk=hook, chunk=chunk)

    runs = {"default": lambda: r.simulate(threads=1),
            "chunks": lambda: r.simulate(threads=1, on_chunk=lambda tr: None, chunk=chunk),
            "messages": messages}
    best = {k: float("inf") for k in runs}
    for _ in range(repeat):
        for k, fn in runs.items():
            best[k] = min(best[k], _cpu(fn))
    tr = r.simulate(threads=1)
    best["log"] = min(_cpu(lambda: [None for _ in record(s, r, tr).batches()]) for _ in range(repeat))
    return best


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("scenarios", nargs="*", default=["bench_sof_15s", "full_bump_50"])
    p.add_argument("--repeat", type=int, default=3)
    p.add_argument("--chunk", type=float, default=live.CHUNK)
    a = p.parse_args()
    for name in a.scenarios:
        b = measure(name, a.repeat, a.chunk)
        base = b["default"]
        print(f"{name}: default {base:.3f} s CPU; " + ", ".join(
            f"{k} {v:.3f} s ({v / base:.2f}x)" for k, v in b.items() if k != "default"))


if __name__ == "__main__":
    main()
