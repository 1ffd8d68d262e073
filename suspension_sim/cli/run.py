"""``suspension-sim run SCENARIO.toml [-o RUN.mcap] [--json OUT] [--engine E]``: run a scenario, log it to MCAP, print its metrics."""
from __future__ import annotations

import json
import sys
import time
from pathlib import Path

from .. import live, metrics
from ..log import record, write_failure, write_recording
from ..model import probes
from ..runner import ENGINES
from ..scenario import build_run, load_scenario
from ..errors import SuspensionSimError
from ..files import write_text
from .inputs import resolve


def register(sub) -> None:
    p = sub.add_parser("run", help="run a scenario (every simulation of its sweep) and print metrics")
    p.add_argument("scenario", help="scenario file (TOML), or the name of a shipped one, e.g. bench_sof_15s")
    p.add_argument("-o", "--output", metavar="RUN.mcap",
                   help="write the run log (MCAP) here; default out/<scenario name>.mcap")
    p.add_argument("--json", help="write the metrics as JSON here")
    p.add_argument("--engine", choices=ENGINES, default="auto",
                   help="who steps the simulations: the C loop for folded static laws, numpy on "
                        "mujoco.batch.Batch, or auto (compiled where it applies); default auto")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress on stderr")
    p.add_argument("--strict", action="store_true",
                   help="an imported controller whose linear closed loop is unstable at any vertex is an "
                        "error (default: a warning)")
    live.add_arguments(p)
    p.set_defaults(run=run)


def run(args) -> int:
    scenario = load_scenario(resolve(args.scenario, ("scenarios",))[0])
    say = (lambda *a: None) if args.quiet else (lambda msg: print(msg, file=sys.stderr, flush=True))
    output = Path(args.output) if args.output else Path("out") / f"{scenario.name}.mcap"
    r = build_run(scenario)
    say(f"scenario {scenario.name}: {scenario.model}, {scenario.loop.duration:g} s, "
        f"control {scenario.loop.control_step * 1e3:g} ms / physics {r.step.describe()}")
    check_imported(r, args.strict, say)
    with live.run_stream(args, scenario, r) as stream:
        code = _simulate_and_log(args, scenario, r, output, stream)
    if stream is not None and stream.stopped.is_set():
        return 130    # the stream's Ctrl-C: its one line is printed; the run and its log are whole
    return code


def _simulate_and_log(args, scenario, r, output: Path, stream) -> int:
    start = time.perf_counter()
    progress = _progress() if not args.quiet and sys.stderr.isatty() and stream is None else None
    try:
        tr = r.simulate(progress=progress, engine=args.engine, on_chunk=stream,
                        chunk=live.CHUNK if stream is not None else None)
    except Exception as exc:   # still leave a log saying why, then fail as before
        try:
            write_failure(output, scenario, f"{type(exc).__name__}: {exc}".splitlines()[0], r)
            print(f"\nwrote {output} (the run failed: {type(exc).__name__})", file=sys.stderr)
        except Exception:
            pass
        raise
    seconds = time.perf_counter() - start
    if progress is not None:
        print(file=sys.stderr)
    if tr.interrupted and tr.command.shape[1] == 0:   # stopped before the first sample: nothing to log
        raise KeyboardInterrupt
    table = metrics.compute(tr, [probes(m) for m in r.models])
    start = time.perf_counter()
    rec = record(scenario, r, tr, table)
    write_recording(output, rec)   # before printing: a reader that leaves early costs no log
    logging = time.perf_counter() - start
    controller = r.controller.name + (f" (bound {r.artifact.bound:.6g})" if r.artifact else "")
    paced = " (paced by the live view)" if stream is not None and not stream.stopped.is_set() else ""
    print(f"{scenario.name}: {tr.nsim} simulation(s), controller {controller}, road {r.road.describe().get('kind', '?')}, "
          f"{seconds:.2f} s wall{paced} ({tr.engine} engine)")
    print(metrics.format_table(table))
    print(f"wrote {output} (logging {logging:.2f} s)", flush=True)
    if stream is not None:
        stream.finish(rec)
    if args.json:
        out = write_text(args.json, json.dumps({"scenario": scenario.name,
                                                "simulations": [m.to_json() for m in table]}, indent=1) + "\n")
        print(f"wrote {out}")
    if tr.interrupted:
        print("error: interrupted (the log holds what was simulated)", file=sys.stderr)
        return 130
    return 0 if all(m.ok for m in table) else 1


def check_imported(r, strict: bool, say) -> None:
    """A controller designed elsewhere: its sampled-data closed loop with the linear plant at every
    simulation's parameter point, reported; unstable is a warning, or an error when ``strict``."""
    from ..imported import ImportedLaw, vertex_radii

    if not isinstance(r.controller, ImportedLaw):
        return
    loop = r.scenario.loop
    radii = vertex_radii(r.controller, r.models, loop.control_step, delay=loop.delay)
    worst = max(range(len(radii)), key=radii.__getitem__)
    say(f"imported controller {r.controller.name}: linear closed loop at {len(radii)} point(s), spectral radius "
        f"max {radii[worst]:.6f} at {r.labels[worst]}")
    unstable = [label for label, rho in zip(r.labels, radii) if rho >= 1]
    if unstable:
        message = (f"the imported controller's linear closed loop is unstable at {len(unstable)} of "
                   f"{len(radii)} point(s), first {unstable[0]} (spectral radius {radii[worst]:.6f})")
        if strict:
            raise SuspensionSimError(message, key="controller")
        print(f"warning: {message}", file=sys.stderr)


def _progress():
    def report(fraction: float) -> None:
        print(f"\r  {fraction * 100:5.1f}%", end="", file=sys.stderr, flush=True)
    return report
