"""Progress of a long run on stderr (or to a callback), so that no run of more than a few
seconds is silent: nothing for the first ``QUIET_S`` seconds, then a bar on a terminal, or
a line at each tenth of the way elsewhere (a log, a pipe), each with the time left once
one step has shown the pace (the elapsed time over the share done)."""

from __future__ import annotations

import sys
import threading
import time

__all__ = ["Progress", "duration_text"]

QUIET_S = 2.0  # s: a run this short says nothing
_BAR = 24  # characters of the bar on a terminal


def duration_text(seconds: float) -> str:
    """``"42 s"``, ``"3 min 05 s"``, ``"2 h 10 min"``: a time as a person reads it."""
    s = int(round(max(seconds, 0.0)))
    if s < 60:
        return f"{s} s"
    if s < 3600:
        return f"{s // 60} min {s % 60:02d} s"
    return f"{s // 3600} h {s % 3600 // 60:02d} min"


class Progress:
    """``report(done)`` as a run goes from 0 to ``total`` (in ``unit``); ``close()`` (or
    the end of a ``with`` block) ends its bar.

    ``progress``: True for progress on stderr (a bar on a terminal, else lines such as
    ``simulate: 4000 of 20000 s, 1 min 10 s left``; a run whose first step takes longer
    than ``QUIET_S`` says that it started), a callable ``progress(done, total)`` to be told
    after every step, or None/False for silence."""

    def __init__(self, what: str, total: float, unit: str, progress=None):
        self.what, self.total, self.unit = what, total, unit
        self.callback = progress if callable(progress) else None
        self.lines = progress is True
        self.start = time.perf_counter()
        self.shown = 0  # tenths said
        self.drawn = False  # a bar on the terminal's last line
        self.done = 0.0
        self._lock = threading.Lock()
        self._timer = None
        if self.lines and total > 0:  # a first step longer than QUIET_S: say it started
            self._timer = threading.Timer(QUIET_S, self._started)
            self._timer.daemon = True
            self._timer.start()

    def _started(self):
        with self._lock:
            if self.done == 0 and not self.drawn and self._timer is not None:
                if sys.stderr.isatty():
                    self._bar(0.0)
                else:
                    print(f"{self.what}: started, {self._left(0.0)}", file=sys.stderr, flush=True)

    def _left(self, done: float) -> str:
        if done <= 0:
            return "estimating the time left"
        elapsed = time.perf_counter() - self.start
        if done >= self.total:
            return f"took {duration_text(elapsed)}"
        return f"{duration_text(elapsed * (self.total - done) / done)} left"

    def __call__(self, done: float) -> None:
        self.done = done
        if self.callback is not None:
            self.callback(done, self.total)
            return
        if not self.lines or self.total <= 0 or time.perf_counter() - self.start <= QUIET_S:
            return
        with self._lock:
            if sys.stderr.isatty():
                self._bar(done)
                return
            tenth = int(10 * done / self.total)
            if tenth > self.shown:
                self.shown = tenth
                print(
                    f"{self.what}: {done:.6g} of {self.total:.6g} {self.unit}, {self._left(done)}",
                    file=sys.stderr,
                    flush=True,
                )

    def _bar(self, done):
        share = min(max(done / self.total, 0.0), 1.0)
        full = int(round(_BAR * share))
        sys.stderr.write(
            f"\r{self.what}: [{'#' * full}{'-' * (_BAR - full)}] {100 * share:3.0f}% "
            f"{done:.6g}/{self.total:.6g} {self.unit}, {self._left(done)}\033[K"
        )
        sys.stderr.flush()
        self.drawn = True

    def close(self) -> None:
        with self._lock:
            if self._timer is not None:
                self._timer.cancel()
                self._timer = None
            if self.drawn:
                sys.stderr.write("\n")
                sys.stderr.flush()
                self.drawn = False

    def __enter__(self) -> Progress:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
