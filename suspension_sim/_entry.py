"""The program's entry point (``suspension-sim``, ``python -m suspension_sim``): interrupts from the first line.

A SIGINT or SIGTERM that arrives while the command line's modules are still being imported ends the
process at once with one line and exit code 130 or 143 (nothing has been written yet); from then on
:func:`suspension_sim.cli.main` handles them.  Only the program installs these handlers: importing the
package as a library changes no signal disposition.
"""
import os
import signal
import sys


def _early(signum, frame):
    os.write(2, b"error: interrupted\n")
    os._exit(128 + signum)


def program() -> None:
    for s in (signal.SIGINT, signal.SIGTERM):
        signal.signal(s, _early)
    from .cli import main
    code = main()
    if code in (128 + signal.SIGINT, 128 + signal.SIGTERM):
        # Interrupted (its files are written or discarded by now).  CPython ends a process by killing
        # itself with SIGINT (exit -2) when a KeyboardInterrupt once escaped code that an extension module
        # ran through PyRun_String during its import, even if the program caught it later: leave directly.
        import gc
        gc.collect()   # what the command left (a terminated pool's semaphores) is finalized first
        for stream in (sys.stdout, sys.stderr):
            try:
                stream.flush()
            except (OSError, ValueError):
                pass
        os._exit(code)
    sys.exit(code)
