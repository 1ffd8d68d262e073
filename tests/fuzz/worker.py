"""Runs CLI cases in one process, one JSON line in and out each, so 1000 cases pay the imports once.

In: ``{"argv": [...], "cwd": "..."}``.  Out: ``{"code": int, "stderr": str, "traceback": str | null}``
where ``traceback`` is set when an exception escaped ``cli.main`` (a bug).  Everything the case
writes to fd 2, native code included, is in ``stderr``; its stdout is discarded.  The parent
kills the worker when a case takes too long (a hang) and starts another.
"""
from __future__ import annotations

import io
import json
import os
import sys
import tempfile
import traceback


def main() -> None:
    proto = os.fdopen(os.dup(1), "w")
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, 1)
    from suspension_sim.cli import main as cli

    for line in sys.stdin:
        case = json.loads(line)
        os.chdir(case["cwd"])
        with tempfile.TemporaryFile() as err:
            saved = os.dup(2)
            os.dup2(err.fileno(), 2)
            sys.stderr = io.TextIOWrapper(os.fdopen(os.dup(2), "wb"), write_through=True)
            sys.stdout = io.StringIO()
            tb = None
            try:
                code = cli(case["argv"])
            except SystemExit as exc:   # argparse
                code = exc.code if isinstance(exc.code, int) else 2
            except BaseException:
                code = None
                tb = traceback.format_exc()
            sys.stderr.flush()
            sys.stderr.close()
            sys.stderr = sys.__stderr__
            os.dup2(saved, 2)
            os.close(saved)
            err.seek(0)
            text = err.read().decode("utf-8", "replace")
        proto.write(json.dumps({"code": code, "stderr": text, "traceback": tb}) + "\n")
        proto.flush()


if __name__ == "__main__":
    main()
