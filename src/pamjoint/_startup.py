"""Ctrl-C while the command line starts (its imports take about a second) ends with the
one line it ends with later, not a traceback: imported first by ``pamjoint/__init__``,
and only when the process is the ``pamjoint`` command (its script, or ``python -m
pamjoint``), so a program that imports pamjoint keeps its own handling of Ctrl-C."""

import os
import sys

INTERRUPTED = "pamjoint: interrupted (nothing was kept)"


def quiet_interrupts_at_startup() -> None:
    name = os.path.basename(sys.argv[0]) if sys.argv else ""
    if name not in ("pamjoint", "-m"):  # -m: runpy is looking for pamjoint's __main__
        return
    previous = sys.excepthook

    def hook(kind, value, tb):
        if issubclass(kind, KeyboardInterrupt):
            print(INTERRUPTED, file=sys.stderr, flush=True)
            os._exit(130)  # as the command exits when interrupted later; nothing to keep yet
        previous(kind, value, tb)

    sys.excepthook = hook
