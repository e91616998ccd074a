"""Progress of a long run on stderr (or to a callback), so that no run of more than a few
seconds is silent: nothing for the first ``QUIET_S`` seconds, then a bar on a terminal, or
a line at each tenth of the way elsewhere (a log, a pipe)."""

from __future__ import annotations

import sys
import time

__all__ = ["Progress"]

QUIET_S = 2.0  # s: a run this short says nothing


class Progress:
    """``report(done)`` as a run goes from 0 to ``total`` (in ``unit``); ``close()`` (or
    the end of a ``with`` block) ends its bar.

    ``progress``: True for progress on stderr (a bar on a terminal, else lines such as
    ``simulate: 4000 of 20000 s``), a callable ``progress(done, total)`` to be told after
    every step, or None/False for silence."""

    def __init__(self, what: str, total: float, unit: str, progress=None):
        self.what, self.total, self.unit = what, total, unit
        self.callback = progress if callable(progress) else None
        self.lines = progress is True
        self.start = time.perf_counter()
        self.shown = 0  # tenths said
        self.bar = None
        self.done = 0.0

    def __call__(self, done: float) -> None:
        self.done = done
        if self.callback is not None:
            self.callback(done, self.total)
            return
        if not self.lines or self.total <= 0 or time.perf_counter() - self.start <= QUIET_S:
            return
        if sys.stderr.isatty():
            self._bar(done)
            return
        tenth = int(10 * done / self.total)
        if tenth > self.shown:
            self.shown = tenth
            print(
                f"{self.what}: {done:.6g} of {self.total:.6g} {self.unit}",
                file=sys.stderr,
                flush=True,
            )

    def _bar(self, done):
        import click

        if self.bar is None:
            self.bar = click.progressbar(
                length=max(int(round(self.total)), 1), label=self.what, file=sys.stderr
            )
            self.bar.__enter__()
        self.bar.update(max(int(round(done)) - self.bar.pos, 0))

    def close(self) -> None:
        if self.bar is not None:
            self.bar.__exit__(None, None, None)
            self.bar = None

    def __enter__(self) -> Progress:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
