"""Compile the numerical kernels ahead of use: each plant's kernel set into numba's cache,
so that a later process loads them instead of running them as Python while they compile
(a lab machine before a session, a container image, a CI job before its tests).

A kernel set is compiled by the calls a user makes first (a limit cycle, a simulation and
a damping fit of the joint; a gait and a walk of each walker), so it holds exactly the
compiled forms those calls load later: every example of the README and the docs then
compiles nothing. Each set compiles in a child process of its own, holding the
cache's lock as the background compiler does (a pamjoint process running meanwhile waits
for it and then loads it); Ctrl-C stops the child at once and keeps what was written.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from collections.abc import Iterable

from .errors import ParameterError

__all__ = ["PLANTS", "compile_kernels"]


def _joint():
    import pamjoint as pj

    pulse = pj.Pulse(1.5e5, 0.4e5, 0.1)
    pj.find_limit_cycle(pulse)
    pj.simulate(pulse, 1.0, disturbances=[pj.Impulse(time=0.5, delta_omega=0.3)])
    pj.fit_damping(pj.synthetic.free_swing(seed=1), p_nominal=1.5e5)  # the free swing's


def _walker(make):
    def calls():
        import pamjoint as pj

        walker = make(pj)
        gait = pj.find_gait(walker)
        pj.simulate_walk(walker, 2, state=gait.state)

    return calls


# name (as `pamjoint walk --walker` names the walkers): (what it is, the kernel set's
# plant module, the calls that compile it)
PLANTS = {
    "joint": ("the paper's joint", "joint_plant", _joint),
    "simplest": ("Garcia's simplest walker", "simplest_walker",
                 _walker(lambda pj: pj.SimplestWalker(0.009))),
    "pneumatic": ("the pneumatic walker", "compass_walker",
                  _walker(lambda pj: pj.PneumaticWalker())),
    "kneed": ("the kneed walker", "kneed_walker", _walker(lambda pj: pj.KneedWalker.passive())),
}  # fmt: skip


def check_plants(plants: Iterable[str] | None) -> list[str]:
    """The names asked for (every plant for None), each checked against :data:`PLANTS`."""
    if plants is None:
        return list(PLANTS)
    names = [plants] if isinstance(plants, str) else list(plants)
    for name in names:
        if name not in PLANTS:
            raise ParameterError(f"plants: each one of {', '.join(PLANTS)}, got {name!r}")
    return list(dict.fromkeys(names))


def _expected_seconds(module: str) -> float | None:
    from ._numerics import first_compile_times

    data = first_compile_times()
    if data is None:
        return None
    return next((s for k, s in data["seconds"].items() if k.endswith(f"({module})")), None)


def compile_kernels(plants: Iterable[str] | None = None, *, progress=True) -> dict[str, float]:
    """Compile the kernel sets of ``plants`` into numba's cache; what is there already is
    loaded, not compiled again.

    Parameters
    ----------
    plants : sequence of str, optional
        Names of :data:`PLANTS` (``"joint"``, ``"simplest"``, ``"pneumatic"``,
        ``"kneed"``); every plant by default.
    progress : bool or callable, optional
        True for a line on stderr as each plant starts (with the time it took on the
        machine the benchmarks ran on), a callable ``progress(done, total)`` to be told
        after each plant, or False for silence.

    Returns
    -------
    dict
        {name: seconds} each plant took (about a second where the cache had it all).

    Examples
    --------
    >>> import pamjoint as pj
    >>> seconds = pj.compile_kernels(["joint"], progress=False)  # about 30 s, once
    >>> list(seconds)
    ['joint']
    """
    names = check_plants(plants)
    seconds = {}
    for i, name in enumerate(names):
        what, module, _ = PLANTS[name]
        if progress is True:
            expected = _expected_seconds(module)
            about = f", about {expected:.0f} s unless cached" if expected else ""
            print(
                f"pamjoint: compiling the kernels of {what} ({i + 1} of {len(names)}{about})",
                file=sys.stderr,
                flush=True,
            )
        start = time.perf_counter()
        _in_a_child(name)
        seconds[name] = time.perf_counter() - start
        if callable(progress):
            progress(i + 1, len(names))
    return seconds


_CHILD = """
import signal, sys
signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent stops it (a Ctrl-C inside numba's
# compiler would leave its state broken); the cache keeps what was written
from pamjoint.kernels import _compile_here
_compile_here(sys.argv[1], sys.argv[2:])
"""


def _in_a_child(name: str) -> None:
    from .model.registry import outside_modules

    env = {**os.environ, "PYTHONPATH": os.pathsep.join(p for p in sys.path if p)}
    child = subprocess.Popen(
        [sys.executable, "-c", _CHILD, name, *outside_modules()],
        stdin=subprocess.DEVNULL,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        env=env,
        text=True,
    )
    try:
        _, err = child.communicate()
    except BaseException:  # Ctrl-C: stop it now
        child.kill()
        child.wait()
        raise
    if child.returncode != 0:
        last = (err.strip().splitlines() or ["no word"])[-1]
        raise RuntimeError(f"compiling the kernels of {PLANTS[name][0]} failed: {last}")


def _compile_here(name: str, laws) -> None:
    """The child's work: the laws the parent registered from outside the package (they
    join the kernels' dispatch), then the plant's calls compiled here, under the lock."""
    import warnings

    from ._numerics.tiers import compile_here, compile_notice_unsaid, machine_lock
    from .model.registry import import_modules

    import_modules(laws)
    with warnings.catch_warnings(), machine_lock(), compile_here(), compile_notice_unsaid():
        warnings.simplefilter("ignore")  # the calls' own words are not the compile's
        PLANTS[name][2]()
