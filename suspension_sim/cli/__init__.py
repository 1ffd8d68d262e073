"""``suspension-sim`` command line: one module per subcommand.

Each subcommand module has ``register(subparsers)`` and ``run(args) -> int``.
Expected errors print one ``error: ...`` line and exit with code 2.
"""
from __future__ import annotations

import argparse
import os
import sys

from ..errors import SuspensionSimError
from . import campaign, inspect, linearity, replay, report, reproduce, run, synth

SUBCOMMANDS = (synth, reproduce, run, linearity, inspect, campaign, replay, report)


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="suspension-sim", description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="command", required=True)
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
