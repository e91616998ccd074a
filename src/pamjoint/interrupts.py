"""Ctrl-C during work on threads, taken where it is safe.

A KeyboardInterrupt raised in the main thread at the first instant of a ``with`` block on
one of a thread pool's locks (CPython's bpo-29988) leaves that lock held: the pool's
workers then wait for it forever, and so does its shutdown (an atlas stopped by Ctrl-C
was seen hanging so). While work runs on threads, SIGINT therefore only tells the work to
stop; the main thread raises the KeyboardInterrupt itself, between two waits, holding no
lock.
"""

from __future__ import annotations

import contextlib
import signal
import threading
from concurrent.futures import FIRST_COMPLETED, ThreadPoolExecutor, wait

__all__ = ["deferred", "run_on_threads"]

POLL_S = 0.2  # s: how often a waiting main thread looks for a Ctrl-C


class _Deferred:
    def __init__(self, on_interrupt):
        self.interrupted = False
        self._on_interrupt = on_interrupt

    def handler(self, signum, frame):
        self.interrupted = True
        if self._on_interrupt is not None:
            self._on_interrupt()

    def check(self) -> None:
        """Raise the KeyboardInterrupt a Ctrl-C asked for (once)."""
        if self.interrupted:
            self.interrupted = False
            raise KeyboardInterrupt


@contextlib.contextmanager
def deferred(on_interrupt=None):
    """Within the block, Ctrl-C calls ``on_interrupt()`` (from the main thread, between
    two of its bytecodes) and the block's ``check()`` raises the KeyboardInterrupt; one
    that came just before the block's end is raised at its end. Outside the main thread,
    or where Ctrl-C is not Python's default, nothing changes."""
    state = _Deferred(on_interrupt)
    ours = threading.current_thread() is threading.main_thread() and (
        signal.getsignal(signal.SIGINT) is signal.default_int_handler
    )
    if not ours:
        yield state
        return
    signal.signal(signal.SIGINT, state.handler)
    try:
        yield state
    finally:
        signal.signal(signal.SIGINT, signal.default_int_handler)
    state.check()


def run_on_threads(fn, items, workers: int, stop: threading.Event | None = None) -> list:
    """``[fn(item) for item in items]`` on ``workers`` threads, in order. Ctrl-C sets
    ``stop`` (for ``fn`` to look at) and raises once the running calls have returned."""
    stop = threading.Event() if stop is None else stop
    pool = ThreadPoolExecutor(max_workers=workers)
    futures = []
    with deferred(stop.set) as interrupts:
        try:
            futures = [pool.submit(fn, item) for item in items]
            pending = set(futures)
            while pending:
                _, pending = wait(pending, timeout=POLL_S, return_when=FIRST_COMPLETED)
                interrupts.check()
            return [f.result() for f in futures]
        except BaseException:
            stop.set()
            for f in futures:
                f.cancel()
            raise
        finally:
            pool.shutdown(wait=True, cancel_futures=True)
