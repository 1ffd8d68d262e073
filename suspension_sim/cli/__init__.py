"""``suspension-sim`` command line: one module per subcommand.

Each subcommand module has ``register(subparsers)`` and ``run(args) -> int``.
Expected errors print one ``error: ...`` line and exit with code 2.
"""
from __future__ import annotations

import argparse
import os
import sys

from .. import __version__
from ..errors import SuspensionSimError
from . import campaign, inspect, linearity, replay, report, reproduce, run, synth

DESCRIPTION = """\
Active-suspension controllers designed with LMIs, run closed loop in MuJoCo physics.

The workflow:
  synth SPEC        design a controller from a spec and verify it (writes an artifact)
  run SCENARIO      simulate it at nominal and every polytope vertex (writes an MCAP log)
  inspect | replay | report LOG
                    read a log, re-simulate it bit for bit, or draw its figures
  campaign FILE     sweep controllers over uncertainty, roads and faults
  reproduce         the seeds' published numbers beside ours

Shipped specs, scenarios and campaigns run by name from any folder, e.g.
  suspension-sim run bench_sof_15s
Logs open in Foxglove with the shipped layout (layouts/suspension_sim.foxglove.json)."""

SUBCOMMANDS = (synth, reproduce, run, linearity, inspect, campaign, replay, report)


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="suspension-sim", description=DESCRIPTION,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for module in SUBCOMMANDS:
        module.register(sub)
    return p


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    try:
        return args.run(args)
    except SuspensionSimError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("error: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:   # `suspension-sim ... | head`: the reader left, which is not an error
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())   # nothing more to flush at exit
        return 0


if __name__ == "__main__":
    sys.exit(main())
