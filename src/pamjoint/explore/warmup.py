"""The kernels the pages use, made ready before a user's first change: each page's work
done once at the server's start (on an empty cache the background compiles the kernels
meanwhile, and the work is done again until no call of it runs interpreted), and the
typed settings' parsing, while the pages say "warming up".
"""

from __future__ import annotations

import threading
import time

from .._numerics.tiers import PythonEnding, interpreted_calls, settle
from ..model.joint import Joint, Pulse
from . import compute as C

ROUNDS = 5  # the most times a page's work is done before it is called ready
STOP_WAIT_S = 0.5  # how long stop() waits for the work in hand
NOTICE = (
    "<i>warming up: loading the numerical kernels (on this machine's first run they are "
    "compiled, about a minute for each of the two pages); answers come slower until then</i><br>"
)


class WarmUp:
    """The pages' work done once at the start, in a thread; ``ready`` is set once every
    page's kernels answer compiled (a page warmed while another still warms up would
    answer at the speed the other's work leaves it). ``seconds``: how long it took."""

    def __init__(self, joint: Joint, pulse: Pulse):
        from ..model.walkers import LEVEL_GROUND_PULSE, PneumaticWalker

        walker = PneumaticWalker()
        self.work = {
            "joint": lambda: (C.joint_view(joint, pulse, 0.3), C.map_view(joint, pulse.width)),
            "walker": lambda: (
                C.walker_view(walker, LEVEL_GROUND_PULSE),
                C.gait_map(walker, LEVEL_GROUND_PULSE.p_nominal),
            ),
        }
        self.ready = threading.Event()
        self.seconds = None
        self._stop = threading.Event()
        self._thread = None

    def start(self) -> WarmUp:
        self._thread = threading.Thread(target=self.run, name="pamjoint-warm-up", daemon=True)
        self._thread.start()
        return self

    def stop(self, wait: float = STOP_WAIT_S) -> None:
        """Stop after the work in hand, waiting at most ``wait`` s: on an empty cache that
        work runs interpreted for up to half a minute, and the thread, a daemon, ends
        with the process (a Ctrl-C of ``pamjoint explore`` must not wait for it)."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(wait)

    def run(self) -> None:
        try:
            self._warm()
        except PythonEnding:  # the server stopped while the work waited for the compile
            pass

    def _warm(self) -> None:
        t0 = time.perf_counter()
        for name, (unit, *_) in C.SETTINGS.items():  # the unit library's first parse
            C.parse_setting(name, f"1 {unit}")  # takes a third of a second
        C.parse_field("mass", "1 kg")
        for work in self.work.values():
            for _ in range(ROUNDS):
                before = interpreted_calls()
                work()  # compute's functions return a failure instead of raising
                if interpreted_calls() == before:
                    break
                if not settle(self._stop):
                    return
        self.seconds = time.perf_counter() - t0
        self.ready.set()
