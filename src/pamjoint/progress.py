"""Progress of a long run on stderr (or to a callback), so that no run of more than a few
seconds is silent: nothing for the first ``QUIET_S`` seconds, then a line at each tenth of
the way."""

from __future__ import annotations

import sys
import time

__all__ = ["Progress"]

QUIET_S = 2.0  # s: a run this short says nothing


class Progress:
    """``report(done)`` as a run goes from 0 to ``total`` (in ``unit``).

    ``progress``: True for lines on stderr (``simulate: 4000 of 20000 s``), a callable
    ``progress(done, total)`` to be told after every step, or None/False for silence."""

    def __init__(self, what: str, total: float, unit: str, progress=None):
        self.what, self.total, self.unit = what, float(total), unit
        self.callback = progress if callable(progress) else None
        self.lines = progress is True
        self.start = time.perf_counter()
        self.shown = 0  # tenths said

    def __call__(self, done: float) -> None:
        if self.callback is not None:
            self.callback(done, self.total)
            return
        if not self.lines or self.total <= 0:
            return
        tenth = int(10 * done / self.total)
        if tenth > self.shown and time.perf_counter() - self.start > QUIET_S:
            self.shown = tenth
            print(
                f"{self.what}: {done:.6g} of {self.total:.6g} {self.unit}",
                file=sys.stderr,
                flush=True,
            )
