"""What MCAP logging adds to a run's wall time (target: <= 25%), and the official writers compared.

    python benchmarks/log_overhead.py [SCENARIO ...] [--repeat N] [--writers]

For each scenario (default: the paper's 15 s bench experiment and the full
car's ±50% bump, 17 simulations), in the same process, best of ``--repeat``:

* ``run``: the run alone (``build_run`` and ``simulate``, no hook);
* ``log``: ``log.write_run`` after the run, as ``suspension-sim run`` writes
  it, its time / run: the target's measure (``foxglove.*`` messages built
  with ``foxglove-schemas-protobuf``, written through ``foxglove-sdk``, the
  fsync and the rename);
* ``mcap``: the same messages written with the ``mcap`` package's
  ``Writer`` (its public ``add_message``), LZ4 chunks as above, fsynced;
* ``floor``: the shipped writer (``write_recording``) on a recording built
  beforehand, untimed: the official SDK's public ``Channel.log`` for every
  message, the metadata, attachments, fsync and rename, and nothing built;
  a lower bound of ``log`` with these writers and one message per tick;
* ``sdk-typed``: the SDK's typed path: every ``foxglove.*`` message built as
  a ``foxglove.messages`` object and logged on the SDK's typed channels
  (``FrameTransformsChannel``, ``SceneUpdateChannel``, ``LogChannel``); the
  signals, which have no typed channel, on a raw one.  The objects are built
  from the same values (trees of constructor arguments prepared untimed), so
  the time is the SDK's construction, encoding and writing (and the fsync).

What a process asks once (package versions, git revision) is asked again
for each repeat, as by ``suspension-sim run``, which writes one log.  Every
variant writes the whole file (metadata and attachments included).  Last,
the signals alone: ``pack`` (the shipped numpy packing of every tick's
message, each simulation's signals in it) against ``pb class`` (a
``google.protobuf`` message class made from the same descriptor, filled and
serialized per tick); both give the same bytes.  ``--writers``: the log end to end
(``record`` and ``write_recording``: fsync and rename included) with LZ4 chunks of
1, 4 (shipped) and 16 MiB and uncompressed chunks of 4 MiB, and each file's size.  The
load average is printed before and after: timing on a busy machine is not the target's.
"""
from __future__ import annotations

import argparse
import json
import os
import tempfile
import time
from pathlib import Path

import foxglove
import foxglove.messages as fm
from foxglove.channels import FrameTransformsChannel, LogChannel, SceneUpdateChannel
from foxglove.mcap import MCAPCompression, MCAPWriteOptions
from foxglove_schemas_protobuf.FrameTransforms_pb2 import FrameTransforms
from foxglove_schemas_protobuf.Log_pb2 import Log
from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate
from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
from mcap.writer import CompressionType, Writer

from suspension_sim import log, metrics
from suspension_sim.log import (SIGNALS_TOPIC, pack_run_signals, record, unpack_run_signals,
                                write_recording, write_run)
from suspension_sim.model import probes
from suspension_sim.scenario import build_run, load_scenario

ROOT = Path(__file__).resolve().parent.parent
DEFAULT = ("scenarios/bench_sof_15s.toml", "scenarios/full_bump_50.toml")


def write_with_mcap(path: Path, rec) -> None:
    """The recording through ``mcap.writer.Writer`` (public API)."""
    with open(path, "wb") as f:
        w = Writer(f, compression=CompressionType.LZ4, chunk_size=4 << 20)
        w.start(profile="", library="suspension_sim benchmark")
        schemas: dict[str, int] = {}
        channels = []
        for t in rec.topics:
            if t.schema_name not in schemas:
                schemas[t.schema_name] = w.register_schema(t.schema_name, "protobuf", t.schema)
            channels.append(w.register_channel(t.topic, "protobuf", schemas[t.schema_name]))
        for _, batch in rec.batches():
            for index, time_ns, data in batch:
                w.add_message(channels[index], log_time=time_ns, data=data, publish_time=time_ns)
        for name, data in rec.metadata:
            w.add_metadata(name, data)
        for name, media_type, data in rec.attachments:
            w.add_attachment(0, 0, name, media_type, data)
        w.finish()
        f.flush()
        os.fsync(f.fileno())   # as the shipped log is (nothing lost on a crash)


# ---------------------------------------------------------------- the SDK's typed messages

_ENUMS = {("SceneEntityDeletion", "type"): fm.SceneEntityDeletionType,
          ("LinePrimitive", "type"): fm.LinePrimitiveLineType, ("Log", "level"): fm.LogLevel}
_PROTO = {"foxglove.FrameTransforms": FrameTransforms, "foxglove.SceneUpdate": SceneUpdate, "foxglove.Log": Log}
_TYPED = {"foxglove.FrameTransforms": FrameTransformsChannel, "foxglove.SceneUpdate": SceneUpdateChannel,
          "foxglove.Log": LogChannel}


def _tree(msg):
    """``(foxglove.messages class, constructor arguments)`` of a protobuf message, recursively."""
    name = msg.DESCRIPTOR.name
    if name in ("Timestamp", "Duration"):
        return getattr(fm, name), {"sec": msg.seconds, "nsec": msg.nanos}
    kwargs = {}
    for fd, value in msg.ListFields():
        if fd.message_type is not None:
            kwargs[fd.name] = [_tree(v) for v in value] if fd.is_repeated else _tree(value)
        elif fd.enum_type is not None:
            enum = _ENUMS[(name, fd.name)]
            kwargs[fd.name] = next(m for m in vars(enum).values() if isinstance(m, enum) and m.value == value)
        else:
            kwargs[fd.name] = list(value) if fd.is_repeated else value
    return getattr(fm, name), kwargs


def _make(node):
    cls, kwargs = node
    return cls(**{k: ([_make(x) for x in v] if isinstance(v, list) and v and isinstance(v[0], tuple)
                      else _make(v) if isinstance(v, tuple) else v) for k, v in kwargs.items()})


def typed_inputs(rec) -> list:
    """Per tick: ``[(topic index, time, data or constructor tree)]``, prepared untimed."""
    out = []
    for _, batch in rec.batches():
        out.append([(i, t, _tree(_PROTO[rec.topics[i].schema_name].FromString(d))
                     if rec.topics[i].schema_name in _PROTO else d) for i, t, d in batch])
    return out


def write_with_sdk_typed(path: Path, rec, ticks: list) -> None:
    ctx = foxglove.Context()
    options = MCAPWriteOptions(compression=MCAPCompression.Lz4, chunk_size=4 << 20, profile="")
    with foxglove.open_mcap(path, allow_overwrite=True, context=ctx, writer_options=options) as w:
        channels = [_TYPED[t.schema_name](t.topic, context=ctx) if t.schema_name in _TYPED else
                    foxglove.Channel(t.topic, schema=foxglove.Schema(name=t.schema_name, encoding="protobuf",
                                                                      data=t.schema),
                                     message_encoding="protobuf", context=ctx) for t in rec.topics]
        for batch in ticks:
            for index, time_ns, item in batch:
                channels[index].log(item if isinstance(item, bytes) else _make(item), log_time=time_ns)
        for name, data in rec.metadata:
            w.write_metadata(name, data)
        for name, media_type, data in rec.attachments:
            w.attach(log_time=0, create_time=0, name=name, media_type=media_type, data=data)
    for ch in channels:
        ch.close()
    _fsync(path)


def _fsync(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def signals_alternatives(rec) -> tuple[float, float]:
    """Seconds to encode every signals message: numpy packing, and a protobuf class per tick."""
    run = dict(rec.metadata)["run"]
    names, sims = json.loads(run["signal_fields"]), json.loads(run["signal_simulations"])
    (sig,) = [i for i, t in enumerate(rec.topics) if t.topic == SIGNALS_TOPIC]
    rows = [data for _, batch in rec.batches() for i, _, data in batch if i == sig]
    a = unpack_run_signals(rows, len(sims), len(names))
    start = time.perf_counter()
    packed = pack_run_signals(a)
    pack = time.perf_counter() - start
    fds = descriptor_pb2.FileDescriptorSet.FromString(rec.topics[sig].schema)
    pool = descriptor_pool.DescriptorPool()
    pool.Add(fds.file[0])
    cls = message_factory.GetMessageClass(pool.FindMessageTypeByName("suspension_sim.Signals"))
    start = time.perf_counter()
    ticks = a.transpose(1, 0, 2).tolist()
    classed = [cls(**{s: dict(zip(names, row)) for s, row in zip(sims, tick)}).SerializeToString() for tick in ticks]
    pb = time.perf_counter() - start
    # equal where every value is nonzero: proto3 omits zeros, the packing writes every field
    assert all(x == y for x, y in zip(packed, classed) if len(x) == len(y))
    return pack, pb


def _fresh_process() -> None:
    """Forget what a process asks once (package versions, git revision), as a new ``suspension-sim run``."""
    log._installed_versions.cache_clear()
    log.git_revision.cache_clear()
    log._git_status.cache_clear()


WRITERS = {"lz4 1 MiB": (MCAPCompression.Lz4, 1 << 20), "lz4 4 MiB": (MCAPCompression.Lz4, 4 << 20),
           "lz4 16 MiB": (MCAPCompression.Lz4, 16 << 20), "none 4 MiB": (None, 4 << 20)}


def writers_compared(s, r, tr, table, repeat: int, tmp: Path) -> dict[str, tuple[float, float]]:
    """``--writers``: per writer option, the log end to end as ``write_run`` writes it (messages built,
    written, fsynced, renamed), best of ``repeat``, interleaved; and the file's MB."""
    times: dict[str, list[float]] = {name: [] for name in WRITERS}
    sizes = {}
    for _ in range(repeat):
        for name, (compression, chunk) in WRITERS.items():
            out = tmp / "writer.mcap"
            _fresh_process()
            start = time.perf_counter()
            write_recording(out, record(s, r, tr, table), log.write_options(compression, chunk))
            times[name].append(time.perf_counter() - start)
            sizes[name] = out.stat().st_size / 1e6
    return {name: (min(times[name]), sizes[name]) for name in WRITERS}


def run_alone(s) -> tuple[float, object, object]:
    start = time.perf_counter()
    r = build_run(s)
    tr = r.simulate()
    return time.perf_counter() - start, r, tr


def _load() -> str:
    return "load average " + " ".join(f"{x:.2f}" for x in os.getloadavg()) + f" on {os.cpu_count()} cores"


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("scenarios", nargs="*", default=[str(ROOT / s) for s in DEFAULT])
    p.add_argument("--repeat", type=int, default=2)
    p.add_argument("--writers", action="store_true",
                   help="also the log end to end with other compressions and chunk sizes")
    args = p.parse_args()
    print(_load(), flush=True)
    print(f"{'scenario':<24} {'sims':>5} {'run s':>7} {'log s':>7} {'log/run':>8}  (target <= 25%)"
          f" {'MB':>6} {'floor s':>7} {'floor/run':>9} {'mcap s':>7} {'sdk-typed s':>11} {'pack s':>7} {'pb class s':>10}")
    for path in args.scenarios:
        s = load_scenario(path)
        runs, logs, mcaps, typed, floors = [], [], [], [], []
        with tempfile.TemporaryDirectory() as tmp:
            out = Path(tmp) / "run.mcap"
            for repeat in range(args.repeat):
                seconds, r, tr = run_alone(s)
                runs.append(seconds)
                table = metrics.compute(tr, [probes(m) for m in r.models])
                _fresh_process()
                start = time.perf_counter()
                write_run(out, s, r, tr, table)
                logs.append(time.perf_counter() - start)
                size = out.stat().st_size / 1e6
                built = record(s, r, tr, table)
                start = time.perf_counter()
                write_recording(Path(tmp) / "floor.mcap", built)
                floors.append(time.perf_counter() - start)
                start = time.perf_counter()
                write_with_mcap(Path(tmp) / "mcap.mcap", record(s, r, tr, table))
                mcaps.append(time.perf_counter() - start)
                start = time.perf_counter()
                rec = record(s, r, tr, table)   # what every variant computes before its messages
                setup = time.perf_counter() - start
                ticks = typed_inputs(rec)
                start = time.perf_counter()
                write_with_sdk_typed(Path(tmp) / "typed.mcap", rec, ticks)
                typed.append(setup + time.perf_counter() - start)
            if args.writers:
                compared = writers_compared(s, r, tr, table, args.repeat, Path(tmp))
        pack, pb = signals_alternatives(record(s, r, tr, table))
        run_s, log_s = min(runs), min(logs)
        print(f"{s.name:<24} {tr.nsim:5d} {run_s:7.2f} {log_s:7.2f} {log_s / run_s:8.1%}"
              f"                 {size:6.1f} {min(floors):7.2f} {min(floors) / run_s:9.1%} {min(mcaps):7.2f}"
              f" {min(typed):11.2f}"
              f" {pack:7.2f} {pb:10.2f}", flush=True)
        print(f"{'':<24} runs {' '.join(f'{x:.3f}' for x in runs)};"
              f" log {' '.join(f'{x:.3f}' for x in logs)}", flush=True)
        if args.writers:
            print(f"{'':<24} writers (log s, log/run, MB): " + "; ".join(
                f"{name} {t:.3f} {t / run_s:.1%} {mb:.1f}" for name, (t, mb) in compared.items()), flush=True)
    print(_load(), flush=True)


if __name__ == "__main__":
    main()
