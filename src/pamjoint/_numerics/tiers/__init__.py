"""Two tiers of one kernel set: its kernels' own source run by Python answers a call
while a background process has numba compile them; once compiled (or found in numba's
cache) the compiled kernels answer.

numba needs tens of seconds to compile a plant's machinery (its typing and lowering alone
are most of it), while the same source run by Python answers the paper's cycle in a
fraction of a second (a cycle is a few hundred steps of a Runge-Kutta scheme; the
README's "Speed" table has both, measured). So the
first call of a process whose kernels numba has not cached runs the kernels'
*interpreted twins* (:func:`interpreted`: the same code objects, calling each other's
twins instead of the compiled functions) and asks one background process per process
(``python -m pamjoint._numerics.tiers``) to compile that kernel for the argument types
of the call, into numba's cache. A later call whose kernel the background has compiled
loads it from the cache and runs compiled. One source, two ways to run it: the two
tiers give the same numbers (``tests/test_tiers.py`` holds them to it, kernel by
kernel and plant by plant).

A twin that fails where the compiled kernel would not (Python raises on a division by
zero, a ``math`` domain error or an overflow, which numba's numpy error model turns
into inf or NaN) is not trusted: the call's arrays are put back as they were and the
call waits for the compiled kernel. ``PAMJOINT_BACKGROUND_COMPILE=0`` turns the
interpreted tier off: every call compiles in the calling process and waits, as numba
does (the benchmarks measure compile times that way).

Only the Python side's calls into a kernel set go through here (:func:`tiered`, which
:func:`pamjoint._numerics.engine.kernels_for` returns); a kernel called directly
compiles as numba does. This package is Python only and outside the kernels' stamp.
"""

from __future__ import annotations

import atexit
import base64
import concurrent.futures.thread  # noqa: F401 - its exit hook registered before _ENDING's
import contextlib
import os
import pickle
import subprocess
import sys
import threading
import types

import numpy as np
from numba.core.dispatcher import Dispatcher

from ..numba_private import load_cached, python_face, type_key

ENV = "PAMJOINT_BACKGROUND_COMPILE"  # "0": no interpreted tier, compile in the caller

_LOCK = threading.RLock()
_TWINS: dict = {}  # a kernel's Python function: its interpreted twin
_TWIN_GLOBALS: dict[int, tuple[dict, dict]] = {}  # id(module dict): (it, its twin)
_TIERED: dict = {}  # a kernel: its Tiered
_noticed = threading.Event()
_CALLS = [0]  # calls into a kernel set from Python, in this process
_INTERPRETED = [0]  # ... of them answered by the interpreted tier
_STOP_AT_WORK = [False]
_HERE = [0]  # compile_here blocks open

# Set as Python begins to end, before it joins the pools' threads (concurrent.futures
# registers that join as one of threading's exit hooks, which run last registered first):
# a pool's thread still waiting for the background would hold the process's end until the
# compile is done, for an answer nobody reads (a Ctrl-C of `pamjoint explore` on an empty
# cache took 25 s). threading._register_atexit is private (3.9+): without it, no hook.
_ENDING = threading.Event()
getattr(threading, "_register_atexit", lambda hook: None)(_ENDING.set)


class WorkStarted(BaseException):
    """Raised at the first call into the kernels inside :func:`stop_at_work` (a
    BaseException, so that no handler of errors turns it into an answer)."""


def kernel_calls() -> int:
    """How many calls the Python side has made into the kernel sets in this process (the
    tests check that bad input is refused before the first)."""
    return _CALLS[0]


def interpreted_calls() -> int:
    """How many of them the interpreted tier answered (the kernels not compiled yet)."""
    return _INTERPRETED[0]


def settle(stop=None) -> bool:
    """Wait until the background has compiled every kernel requested so far in this
    process (True), or until ``stop`` (a threading.Event) is set (False);
    :class:`PythonEnding` as Python ends."""
    while True:
        with _LOCK:
            jobs = [j for t in _TIERED.values() for j in t._jobs.values()]
        pending = [j for j in jobs if not j.done.is_set()]
        if not pending:
            return True
        if not _wait_for(pending[0], None if stop is None else stop.is_set):
            return False


def _wait_for(job, stop=None) -> bool:
    """Wait for a background job: True once it is done, False as soon as ``stop()`` is
    true; :class:`PythonEnding` once Python has begun to end."""
    while not job.done.wait(0.1):
        if _ENDING.is_set():
            raise PythonEnding
        if stop is not None and stop():
            return False
    return True


def python_ending() -> bool:
    """True once Python has begun to end (its pools then refuse new work)."""
    return _ENDING.is_set()


class PythonEnding(BaseException):
    """Raised in a thread waiting for the background once Python has begun to end: the
    answer it waits for would be read by nobody, and the wait would hold the end. A
    BaseException, so that no handler of errors turns it into an answer (an atlas's
    store keeps no chunk of it)."""


class stop_at_work:
    """``with stop_at_work():`` the first call into the kernels raises
    :class:`WorkStarted` instead of working: what a command does before its work starts
    (its checks, its notices) can be tried with any input, quickly (the tests do)."""

    def __enter__(self):
        _STOP_AT_WORK[0] = True
        return self

    def __exit__(self, *exc):
        _STOP_AT_WORK[0] = False
        return False


def _count_call():
    _CALLS[0] += 1
    if _STOP_AT_WORK[0]:
        raise WorkStarted


def background_enabled() -> bool:
    """Whether calls into a kernel set that numba has not compiled run interpreted while a
    background process compiles it (``PAMJOINT_BACKGROUND_COMPILE``, default on; off
    inside :func:`compile_here`)."""
    if _HERE[0]:
        return False
    return os.environ.get(ENV, "1").strip().lower() not in ("0", "no", "off", "false")


@contextlib.contextmanager
def compile_notice_unsaid():
    """Inside the block numba's compilations go without the compile notice (the caller
    says what happens); a later one in the process is said as before."""
    from .. import _noticed as said_by_numba

    said = said_by_numba.is_set()
    said_by_numba.set()
    try:
        yield
    finally:
        if not said:
            said_by_numba.clear()


@contextlib.contextmanager
def compile_here():
    """Inside the block, calls into kernels numba lacks compile in this process (and wait
    for it), as with the background off."""
    with _LOCK:
        _HERE[0] += 1
    try:
        yield
    finally:
        with _LOCK:
            _HERE[0] -= 1


# --- the interpreted twins -----------------------------------------------------------


def interpreted(fn):
    """The interpreted twin of a compiled function (or of a Python function that calls
    compiled ones): its own code object run by Python, with every compiled function it
    reaches (through its module's globals, a module's attributes or its closure)
    replaced by that function's twin."""
    py = getattr(fn, "py_func", fn)
    with _LOCK:
        twin = _TWINS.get(py)
        if twin is None:
            twin = types.FunctionType(
                py.__code__, _twin_globals(py.__globals__), py.__name__, py.__defaults__,
                _twin_closure(py.__closure__),
            )  # fmt: skip
            twin.__kwdefaults__ = py.__kwdefaults__
            twin.__qualname__ = py.__qualname__
            twin.__doc__ = py.__doc__
            _TWINS[py] = twin
        return twin


def _twin_value(value):
    if isinstance(value, Dispatcher):
        return interpreted(value)
    if isinstance(value, types.ModuleType) and any(
        isinstance(v, Dispatcher) for v in vars(value).values()
    ):
        twin = types.ModuleType(value.__name__, value.__doc__)
        vars(twin).update(_twin_globals(vars(value)))
        return twin
    return value


def _twin_globals(namespace: dict) -> dict:
    """A copy of a module's namespace with its compiled functions' twins (made once per
    module; filled after it is registered, so modules that import each other close)."""
    found = _TWIN_GLOBALS.get(id(namespace))
    if found is not None:
        return found[1]
    twin = dict(namespace)
    _TWIN_GLOBALS[id(namespace)] = (namespace, twin)
    for name, value in namespace.items():
        twin[name] = _twin_value(value)
    return twin


def _twin_closure(cells):
    if cells is None:
        return None
    return tuple(types.CellType(_twin_value(c.cell_contents)) for c in cells)


def _as_compiled(value):
    """What the compiled kernel returns for the twin's value: numbers as Python's."""
    if isinstance(value, tuple):
        return tuple(_as_compiled(v) for v in value)
    if isinstance(value, np.generic) and np.ndim(value) == 0:
        return value.item()
    return value


# --- a kernel as the Python side calls it --------------------------------------------


# Python's errors that numba's compiled form does not raise (its numpy error model gives
# inf or NaN, and an int of NaN is some integer): a twin that raises one of these waits for
# the compiled kernel; any other error is the kernel's own and surfaces.
_UNRAISED = (ZeroDivisionError, OverflowError, FloatingPointError)
_UNRAISED_VALUE = ("math domain error", "cannot convert float NaN to integer")


def _compiled_would_not_raise(exc: BaseException) -> bool:
    if isinstance(exc, _UNRAISED):
        return True
    return isinstance(exc, ValueError) and str(exc) in _UNRAISED_VALUE


class Tiered:
    """A compiled function of a kernel set, called from Python: compiled when numba has
    it for the call's argument types, else interpreted while the background compiles it
    for them (``where`` is (module, attribute), how the background finds it). The state
    is kept per signature: a call with new argument types goes through the tiers again."""

    def __init__(self, kernel, where: tuple[str, str]):
        self.kernel = python_face(kernel)  # what Python calls: with the CPython wrapper
        self.where = where
        self._ready: set = set()  # type keys numba has compiled: call the kernel directly
        self._jobs: dict = {}  # argument types: the background's job

    def __call__(self, *args):
        _count_call()
        key = type_key(args)
        if key in self._ready:
            return self.kernel(*args)
        if not background_enabled():
            return self._in_caller(key, args)
        return self._first_calls(key, args)

    def _in_caller(self, key, args):
        """The tier off: the kernel loaded from the cache, or compiled here under the
        cache's lock, for the call's argument types; then called."""
        sig = tuple(self.kernel.typeof_pyval(a) for a in args)
        with _LOCK:
            loaded = load_cached(self.kernel, sig)
        if not loaded:
            with machine_lock():  # waits while another process compiles
                self.kernel.compile(sig)  # or loads what that process wrote
        if key is not None:
            with _LOCK:
                self._ready.add(key)
        return self.kernel(*args)

    def _forget_jobs(self):
        """After a fork: the parent's jobs are answered in the parent only."""
        self._jobs = {}

    def _job(self, key, args):
        """(the call's argument types, the background's job compiling the kernel for them,
        or None when numba has it: compiled or in its cache)."""
        kernel = self.kernel
        sig = tuple(kernel.typeof_pyval(a) for a in args)
        with _LOCK:
            job = self._jobs.get(sig)
            if job is None:
                if load_cached(kernel, sig):
                    if key is not None:
                        self._ready.add(key)
                else:
                    job = self._jobs[sig] = _background().request(self.where, sig)
        return sig, job

    def _first_calls(self, key, args):
        sig, job = self._job(key, args)
        if job is None or job.done.is_set():
            return self._compiled(key, sig, job, args)
        _notice(self.kernel, interpreted=True)
        _INTERPRETED[0] += 1
        saved = [a.copy() if isinstance(a, np.ndarray) else None for a in args]
        try:
            with np.errstate(all="ignore"):
                return _as_compiled(interpreted(self.kernel)(*args))
        except Exception as exc:
            if not _compiled_would_not_raise(exc):
                raise  # the kernel's own error: the compiled kernel has it too
            for a, s in zip(args, saved, strict=True):  # wait for the compiled kernel
                if s is not None:
                    a[...] = s
            _wait_for(job)
            return self._compiled(key, sig, job, args)

    def compiled(self, *args, stop=None):
        """Call the compiled kernel, waiting for the background to compile it if it must
        (for work that is long even compiled, like an atlas of many chunks). ``stop``: a
        one-element array; once another thread sets it, stop waiting and return None
        (:class:`PythonEnding` as Python ends)."""
        _count_call()
        key = type_key(args)
        if key in self._ready:
            return self.kernel(*args)
        if not background_enabled():
            return self._in_caller(key, args)
        sig, job = self._job(key, args)
        if job is not None and not job.done.is_set():
            _notice(self.kernel, interpreted=False)
            if not _wait_for(job, None if stop is None else lambda: stop[0] != 0.0):
                return None
        return self._compiled(key, sig, job, args)

    def _compiled(self, key, sig, job, args):
        if job is not None:
            with _LOCK:
                if job.ok:
                    load_cached(self.kernel, sig)
                if key is not None:
                    self._ready.add(key)
        return self.kernel(*args)  # compiles here if the cache still lacks it


def _tiered_kernel(kernel, where):
    with _LOCK:
        found = _TIERED.get(kernel)
        if found is None:
            found = _TIERED[kernel] = Tiered(kernel, where)
        return found


class _Part:
    """A module of a kernel set as the Python side calls it: its compiled functions
    tiered, its Python functions calling the tiered ones."""

    def __init__(self, module):
        self._module = module
        self._calls = None

    def __getattr__(self, name):
        value = getattr(self._module, name)
        if isinstance(value, Dispatcher):
            value = _tiered_kernel(value, (self._module.__name__, name))
        elif isinstance(value, types.FunctionType) and value.__module__ == self._module.__name__:
            if self._calls is None:
                self._calls = {
                    k: _tiered_kernel(v, (self._module.__name__, k))
                    if isinstance(v, Dispatcher)
                    else v
                    for k, v in vars(self._module).items()
                }
            value = types.FunctionType(
                value.__code__, self._calls, value.__name__, value.__defaults__, value.__closure__
            )
        setattr(self, name, value)
        return value


class TieredSet:
    """A plant's kernel set (:func:`pamjoint._numerics.engine.kernels`) as the Python
    side calls it: ``plants``, ``integrator`` and ``cycles`` tiered."""

    def __init__(self, package):
        self.package = package
        self.plants = _Part(package.plants)
        self.integrator = _Part(package.integrator)
        self.cycles = _Part(package.cycles)

    def __getattr__(self, name):
        return getattr(self.package, name)


_SETS: dict[str, TieredSet] = {}


def tiered(package) -> TieredSet:
    """The tiered form of a kernel set (one per set)."""
    found = _SETS.get(package.__name__)
    if found is None:
        with _LOCK:
            found = _SETS.setdefault(package.__name__, TieredSet(package))
    return found


# --- the background ------------------------------------------------------------------


class _Job:
    def __init__(self):
        self.done = threading.Event()
        self.ok = False


class _Background:
    """The process compiling this process's kernels, fed one request per line."""

    def __init__(self):
        # the same pamjoint and the same plant modules as this process
        env = {**os.environ, ENV: "0", "PYTHONPATH": os.pathsep.join(p for p in sys.path if p)}
        self.jobs: dict[int, _Job] = {}
        self.pid = os.getpid()
        try:
            self.proc = subprocess.Popen(
                [sys.executable, "-m", __name__],
                stdin=subprocess.PIPE,
                stdout=subprocess.PIPE,
                stderr=subprocess.DEVNULL,
                env=env,
                text=True,
                bufsize=1,
            )
        except OSError:  # no process to be had: every call compiles in the caller
            self.proc = None
            return
        self.reader = threading.Thread(target=self._replies, daemon=True, name="pamjoint-compile")
        self.reader.start()

    def _send(self, obj) -> bool:
        if self.proc is None:
            return False
        try:
            self.proc.stdin.write(base64.b64encode(pickle.dumps(obj)).decode() + "\n")
            self.proc.stdin.flush()
            return True
        except (OSError, ValueError):  # the background is gone
            return False

    def request(self, where, sig) -> _Job:
        from ...model.registry import outside_modules
        from ..engine import plants

        job = _Job()
        with _LOCK:
            number = len(self.jobs)
            self.jobs[number] = job
        if not self._send((number, plants(), outside_modules(), where, sig)):
            job.done.set()
        return job

    def _replies(self):
        for line in self.proc.stdout:
            number, _, word = line.strip().partition(" ")
            job = self.jobs.get(int(number)) if number.isdigit() else None
            if job is not None:
                job.ok = word == "ok"
                job.done.set()
        self.proc.stdout.close()
        for job in list(self.jobs.values()):  # the background ended: nothing more comes
            job.done.set()


_BACKGROUND: list[_Background] = []


def _after_fork_in_child():
    """A forked child (multiprocessing's fork, Dask's local workers) has no background
    and no reader of its parent's: it forgets the parent's jobs, so that its next call
    loads what the parent's background has compiled meanwhile, or asks a background of
    its own (which waits for the parent's compilation, then finds it in the cache)."""
    global _LOCK, _HELD
    _LOCK = threading.RLock()  # another thread may have held it at the fork
    _HELD = types.SimpleNamespace(thread=threading.RLock(), depth=0, file=None)  # the parent's
    _BACKGROUND.clear()
    for t in list(_TIERED.values()):
        t._forget_jobs()


os.register_at_fork(after_in_child=_after_fork_in_child)


def _background() -> _Background:
    with _LOCK:
        if not _BACKGROUND or _BACKGROUND[0].pid != os.getpid():  # none yet, or forked
            _BACKGROUND[:] = [_Background()]
        return _BACKGROUND[0]


def _notice(kernel, interpreted: bool):
    """Said once per process: the first call that runs interpreted, or waits."""
    if _noticed.is_set():
        return
    _noticed.set()
    from .. import compile_notice, entry_name, first_compile_times

    if not interpreted:
        print(compile_notice(entry_name(kernel.py_func)), file=sys.stderr, flush=True)
        return
    data = first_compile_times()
    how_long = ""
    if data is not None:
        seconds = data["seconds"].get(entry_name(kernel.py_func), max(data["seconds"].values()))
        how_long = f": about {seconds:.0f} s, measured on {data['machine']}"
    print(
        "pamjoint: the numerical kernels run as Python (slower) while a background process "
        f"compiles them (once{how_long}; later runs load them from the cache)",
        file=sys.stderr,
        flush=True,
    )


@atexit.register
def _let_it_finish():
    """At exit the background finishes the kernel it is compiling (for the next run's
    cache) and skips the rest; its end is not waited for."""
    for b in _BACKGROUND:
        if b.pid == os.getpid() and b.proc is not None:
            try:
                b.proc.stdin.close()
            except OSError:
                pass
            b.proc.returncode = 0  # not ours to wait for: no ResourceWarning at exit


def compile_request(where, sig, plants: dict[int, str], laws=()) -> None:
    """Compile the kernel ``where`` = (module, attribute) names for the argument types
    ``sig`` into numba's cache (the background process's work), with the caller's plants
    and its laws from outside the package (imported first: they join the kernels'
    dispatch)."""
    import importlib

    from ...model.registry import import_modules
    from .. import engine

    import_modules(laws)

    for tag, module in plants.items():
        if engine.plants().get(tag) != module:
            engine.register(tag, module)
    module, name = where
    if module.startswith(engine._PREFIX):  # a set's module: load the set first
        engine.kernels(int(module[len(engine._PREFIX) :].split("_", 1)[0]))
    python_face(getattr(importlib.import_module(module), name)).compile(sig)


def _serve():
    """The background process: compile each request, one at a time per cache, and
    answer ``<number> ok`` or ``<number> failed``; requests that come after the caller
    has ended are not started. Ctrl-C (which stops the caller) lets it finish the kernel
    it is compiling, for the next run's cache, as the caller's exit does: a caller that
    stays (a notebook) then finds it compiled, and one that waits is not left without."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    parent = os.getppid()
    for line in sys.stdin:
        if os.getppid() != parent:
            return
        number, plants, laws, where, sig = pickle.loads(base64.b64decode(line))
        try:
            with machine_lock():
                compile_request(where, sig, plants, laws)
            word = "ok"
        except Exception as e:  # said to the caller, who then compiles it itself
            word = f"failed {type(e).__name__}: {e}".replace("\n", " ")
        print(f"{number} {word}", flush=True)


class machine_lock:
    """One compilation at a time into one numba cache (for this user), by whatever asks
    (the background, ``pamjoint compile``, a call compiling in its caller with the tier
    off): a second process asking for the same kernels waits, then loads what the first
    wrote. One lock for the whole cache, not one per kernel set: each law's link is a
    closure, numba keeps every closure of one source line in one index and numbers a new
    entry's file by what that index holds when read, so two processes adding different
    closures at once could leave it naming the other's code. Re-entrant in a process."""

    def __enter__(self):
        _HELD.thread.acquire()
        if _HELD.depth == 0:
            _HELD.file = _lock_file()
        _HELD.depth += 1
        return self

    def __exit__(self, *exc):
        _HELD.depth -= 1
        if _HELD.depth == 0 and _HELD.file is not None:
            _HELD.file.close()  # releases the lock
            _HELD.file = None
        _HELD.thread.release()
        return False


_HELD = types.SimpleNamespace(thread=threading.RLock(), depth=0, file=None)


def _lock_file():
    """The cache's lock file, locked (None where there are no such locks)."""
    import hashlib
    import tempfile

    try:
        import fcntl
    except ImportError:  # not POSIX: no lock
        return None
    cache = hashlib.sha256(os.environ.get("NUMBA_CACHE_DIR", "").encode()).hexdigest()
    user = os.environ.get("USER") or str(os.getuid())
    path = os.path.join(tempfile.gettempdir(), f"pamjoint-compile-{user}-{cache[:12]}.lock")
    file = open(path, "a")  # noqa: SIM115 (held until machine_lock's end)
    fcntl.flock(file, fcntl.LOCK_EX)
    return file


__all__ = [
    "ENV",
    "Tiered",
    "TieredSet",
    "background_enabled",
    "compile_here",
    "compile_notice_unsaid",
    "interpreted",
    "kernel_calls",
    "machine_lock",
    "stop_at_work",
    "tiered",
    "WorkStarted",
]
