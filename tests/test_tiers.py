"""The two tiers of a kernel set: the kernels' own source run by Python (while a background
process compiles them) gives the compiled kernels' numbers, plant by plant; a twin that
fails where numba would not is not trusted; the background compiles into numba's cache;
``PAMJOINT_BACKGROUND_COMPILE=0`` turns the interpreted tier off."""

import contextlib
import os
import signal
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

import pamjoint as pj
from pamjoint._numerics import kernel, tiers
from pamjoint._numerics.engine import kernels
from pamjoint._numerics.layout import MMAX, NRES, P_NBASE, P_PLANT, REC_COLS
from pamjoint._numerics.numba_private import python_face
from pamjoint._numerics.pack import NEWTON_ITER, SWING_BUDGET, new_workspaces, pack_joint, pack_one
from pamjoint.model.walkers import LEVEL_GROUND_PULSE, PneumaticWalker, SimplestWalker

PULSE = pj.Pulse(1.5e5, 0.4e5, 0.1)
PLANTS = {  # (parameter vector, nparam)
    "the paper's joint": lambda: (pack_one(pj.Joint.paper(), PULSE), 3),
    "a joint with the ISO 6358 valve and the Tondu-Lopez law": lambda: (
        pack_one(
            pj.Joint(valve="iso6358", volume_model="geometric", muscle_model="tondu-lopez"),
            PULSE,
        ),
        3,
    ),
    "Garcia's walker": lambda: (SimplestWalker(0.009).par_for(None, 1e-10), 0),
    "the pneumatic walker": lambda: (
        PneumaticWalker().par_for(LEVEL_GROUND_PULSE, 1e-10, mass_flows=True),
        3,
    ),
}


def _both(fn, *args):
    """fn's compiled and interpreted answers, each on its own copies of the arrays."""
    copies = [[a.copy() if isinstance(a, np.ndarray) else a for a in args] for _ in range(2)]
    compiled = fn(*copies[0])
    with np.errstate(all="ignore"):
        twin = tiers.interpreted(fn)(*copies[1])
    return (compiled, copies[0]), (twin, copies[1])


@pytest.mark.parametrize("plant", PLANTS)
def test_the_interpreted_cycle_solver_gives_the_compiled_numbers(plant):
    par, nparam = PLANTS[plant]()
    guess = np.array([-1.0])  # the cold start
    cycles = kernels(par[P_PLANT]).cycles
    (compiled, _), (twin, _) = _both(
        cycles.solve_one, par, guess, nparam, 1e-10, NEWTON_ITER, SWING_BUDGET
    )
    assert compiled[0] == 0.0  # a cycle, not a status
    np.testing.assert_allclose(twin, compiled, rtol=1e-12, atol=0.0)


def test_the_interpreted_path_solver_and_integrator_give_the_compiled_numbers():
    pars = pack_joint(pj.Joint.paper(), np.linspace(1e5, 3e5, 6), 0.5e5, 0.1)
    s = kernels(pars[0, P_PLANT])
    predict = np.array([0, 1, 2, 3, 3, 3])
    results = np.zeros((6, NRES))
    (_, compiled), (_, twin) = _both(
        s.cycles.solve_path, pars, predict, 3, 1e-10, NEWTON_ITER, SWING_BUDGET,
        results, np.zeros(MMAX), np.zeros(1),
    )  # fmt: skip
    np.testing.assert_allclose(twin[6], compiled[6], rtol=1e-12, atol=0.0)  # the results
    work = new_workspaces()
    ws, tally, rec0 = work.ws, work.tally, work.rec0
    x = np.zeros(ws.shape[1])
    x[:3] = 0.2, 0.0, 1.5e5
    times = np.linspace(0.0, 3.0, 40)
    (st, compiled), (st_twin, twin) = _both(
        s.integrator.free_run, x, times, pars[0], ws, np.empty((40, 3)), tally, rec0
    )
    assert st == st_twin == 0
    np.testing.assert_allclose(twin[4], compiled[4], rtol=1e-12, atol=0.0)  # the swing
    # a segment of a simulation: the pulse's valve open from a swing's peak
    x[:] = 0.0
    x[:3] = 0.15, 0.0, 1.5e5
    mode = s.plants.valve_mode(x, pars[0], s.plants.initial_mode(x, pars[0]), 1)
    rec = np.empty((4000, REC_COLS))
    args = (x, 0.0, 2.0, 1e-3, pars[0], mode, int(pars[0, P_NBASE]), ws, rec, 0, tally)
    (ended, compiled), (ended_twin, twin) = _both(s.integrator.segment, *args)
    np.testing.assert_allclose(ended_twin, ended, rtol=1e-12, atol=0.0)  # code, t, h, rows
    rows = ended[3]
    assert rows > 10
    np.testing.assert_allclose(twin[8][:rows], compiled[8][:rows], rtol=1e-12, atol=1e-300)


def _reciprocal_source(x, out):
    out[0] = 7.0
    return 1.0 / x  # numba's numpy error model: inf at 0; Python: ZeroDivisionError


def _reciprocal():
    """A kernel of its own, compiled nowhere yet and cached nowhere."""
    return kernel(_reciprocal_source, cache=False)


class _Job(tiers._Job):
    def __init__(self, kernel, sig):  # compiled in this process, as the background would
        super().__init__()
        self.compile = threading.Thread(target=self._run, args=(kernel, sig))
        self.compile.start()

    def _run(self, kernel, sig):
        python_face(kernel).compile(sig)
        self.ok = True
        self.done.set()


class _Background:
    def __init__(self, kernel):
        self.kernel = kernel
        self.requests = []
        self.jobs = []

    def request(self, where, sig):
        self.requests.append(where)
        self.jobs.append(_Job(self.kernel, sig))
        return self.jobs[-1]


def test_a_twin_that_fails_where_numba_would_not_waits_for_the_compiled_kernel(monkeypatch):
    reciprocal = _reciprocal()
    background = _Background(reciprocal)
    monkeypatch.setattr(tiers, "_background", lambda: background)
    monkeypatch.setenv(tiers.ENV, "1")
    entry = tiers.Tiered(reciprocal, ("tests.test_tiers", "_reciprocal"))
    out = np.zeros(1)
    assert entry(0.0, out) == np.inf  # the compiled kernel's answer
    assert out[0] == 7.0 and background.requests == [("tests.test_tiers", "_reciprocal")]
    assert entry._ready  # from now on straight to the compiled kernel
    with pytest.raises(ZeroDivisionError):  # what the twin alone would have done
        tiers.interpreted(reciprocal)(0.0, out)


def _index_source(x, out):
    out[0] = 7.0
    return out[int(x)]  # numba reads past the end; Python raises IndexError


def test_a_genuine_error_of_the_twin_surfaces_at_once(monkeypatch):
    """Only the errors numba's compiled form is known not to raise (a division by zero,
    an overflow, a math domain error) make a call wait for the compiled kernel; any
    other error of the kernel's Python form is raised to the caller, who is not kept
    waiting for a compilation."""
    monkeypatch.setenv(tiers.ENV, "1")
    never = kernel(_index_source, cache=False)
    monkeypatch.setattr(tiers, "_background", lambda: _Background(never))
    monkeypatch.setattr(_Background, "request", lambda self, where, sig: _Never())
    entry = tiers.Tiered(never, ("tests.test_tiers", "_index_source"))
    with pytest.raises(IndexError):
        entry(5.0, np.zeros(1))
    assert not python_face(never).signatures


def test_the_tiers_keep_their_state_per_signature(monkeypatch):
    """Compiled for float arguments, a call with integer arrays is another signature: it
    goes through the tiers again (the background asked, the twin answers meanwhile),
    never compiled inline and silently in the caller."""
    monkeypatch.setenv(tiers.ENV, "1")
    reciprocal = _reciprocal()
    background = _Background(reciprocal)
    monkeypatch.setattr(tiers, "_background", lambda: background)
    entry = tiers.Tiered(reciprocal, ("tests.test_tiers", "_reciprocal"))
    out = np.zeros(1)
    assert entry(4.0, out) == 0.25 and len(background.requests) == 1
    background.jobs[-1].compile.join()
    assert entry(4.0, out) == 0.25 and len(background.requests) == 1  # compiled: direct
    monkeypatch.setattr(background, "request", lambda where, sig: _Never())
    ints = np.zeros(1, dtype=np.int64)
    assert entry(4.0, ints) == 0.25  # the twin's answer: the new signature is not compiled
    assert len(python_face(reciprocal).signatures) == 1


def test_the_private_numba_entry_points_work_on_this_numba():
    """Each use of numba's private API (tiers/numba_private.py) on the installed numba:
    the type key tells signatures apart as numba's dispatch does; a signature not in the
    cache is not loaded (nor compiled); one compiled is found."""
    from pamjoint._numerics.numba_private import compiler_lock, load_cached, type_key

    keys = {type_key(a) for a in [(1.0,), (1,), (np.zeros(2),), (np.zeros(2, np.int64),),
                                  (np.zeros((2, 2)),), (np.zeros((2, 2))[:, 0],)]}  # fmt: skip
    assert len(keys) == 6 and None not in keys
    assert type_key((object(),)) is None
    fn = _reciprocal()
    from numba import typeof

    sig = (typeof(1.0), typeof(np.zeros(1)))
    assert not load_cached(fn, sig) and not fn.signatures  # cache=False: nothing to load
    python_face(fn).compile(sig)  # what Python calls
    assert load_cached(fn, sig)
    with compiler_lock:
        pass


def _double_source(x):
    return 2.0 * x


_DOUBLE = kernel(_double_source, cache=False)


def _quadruple_source(x):
    return 2.0 * _DOUBLE(x)


def _wrappers(dispatcher):
    """The CPython wrappers numba built into the libraries of a kernel's signatures."""
    return [
        f.name
        for cres in dispatcher.overloads.values()
        for f in cres.library.get_defined_functions()
        if f.name.startswith("_ZN7cpython")
    ]


def test_only_what_python_calls_is_built_with_the_cpython_wrapper():
    """A kernel is compiled without numba's CPython wrapper (boxing and unboxing each
    argument: a sixth of a kernel set's compile time); the compiled functions that call
    it call it natively, and a call from Python goes to its twin with the wrapper, made
    once, with the same numbers and its own entries in numba's cache."""
    quadruple = kernel(_quadruple_source, cache=False)
    assert quadruple(3.0) == 12.0  # from Python: the twin, calling _DOUBLE natively
    assert _DOUBLE.signatures and not _wrappers(_DOUBLE)  # compiled as a callee only
    assert not quadruple.signatures  # Python's call compiled the twin alone
    face = python_face(quadruple)
    assert face is python_face(quadruple) and python_face(face) is face
    assert _wrappers(face) and face.py_func.__qualname__ == "_quadruple_source.python"
    assert _DOUBLE(1.5) == 3.0 and python_face(_DOUBLE).signatures  # no null pointer
    both = kernel(_quadruple_source, python=True, cache=False)  # Python's way in, and ours
    assert python_face(both) is both and both(1.0) == 4.0 and _wrappers(both)


def test_the_ways_in_that_python_calls_are_built_once_with_their_wrapper():
    from pamjoint._numerics.layout import PLANT_JOINT

    joint = kernels(PLANT_JOINT)
    for part, name in [("integrator", "segment"), ("integrator", "free_run"),
                       ("cycles", "return_map"), ("cycles", "summarize"),
                       ("cycles", "solve_path")]:  # fmt: skip
        way_in = getattr(getattr(joint, part), name)
        assert python_face(way_in) is way_in, name
    assert python_face(joint.integrator.step) is not joint.integrator.step


def test_with_the_background_off_a_call_compiles_in_the_caller(monkeypatch):
    monkeypatch.setenv(tiers.ENV, "0")
    monkeypatch.setattr(tiers, "_background", lambda: pytest.fail("asked the background"))
    entry = tiers.Tiered(_reciprocal(), ("tests.test_tiers", "_reciprocal"))
    assert entry(4.0, np.zeros(1)) == 0.25 and not entry._jobs


_CACHED = """
import numpy as np
from numba import typeof
from pamjoint._numerics import kernels_cached, linalg
from pamjoint._numerics.numba_private import load_cached, python_face
a, b = np.eye(2), np.ones(2)
sig = (typeof(a), typeof(b), typeof(2), typeof(b))
print(kernels_cached(linalg.lin_solve), load_cached(linalg.lin_solve, sig),
      sig in python_face(linalg.lin_solve).overloads, linalg.lin_solve.signatures == [])
"""


def test_the_background_compiles_a_kernel_into_numbas_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    from numba import typeof

    a, b = np.eye(2), np.ones(2)
    sig = (typeof(a), typeof(b), typeof(2), typeof(b))
    background = tiers._Background()
    try:
        job = background.request(("pamjoint._numerics.linalg", "lin_solve"), sig)
        assert job.done.wait(timeout=300) and job.ok
        env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path)}
        out = subprocess.run(
            [sys.executable, "-c", _CACHED], env=env, capture_output=True, text=True, check=True
        )
        # loaded from the cache, as Python calls it (the twin with the wrapper) only
        assert out.stdout.split() == ["True", "True", "True", "True"]
        failed = background.request(("pamjoint._numerics.linalg", "no_such_kernel"), sig)
        assert failed.done.wait(timeout=60) and not failed.ok
    finally:
        background.proc.stdin.close()
        background.proc.wait(timeout=60)
        background.reader.join(timeout=60)


def _fresh(code, cache):
    """(stdout, stderr) of ``code`` in a new process with an empty numba cache; whatever it
    leaves running (its background compiling for a cache thrown away) is stopped."""
    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache), tiers.ENV: "1"}
    proc = subprocess.Popen(
        [sys.executable, "-c", code], env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
        text=True, start_new_session=True,
    )  # fmt: skip
    try:
        out, err = proc.communicate(timeout=600)
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGKILL)
    assert proc.returncode == 0, err
    return out, err


_FIRST_CYCLE = """
import pamjoint as pj
from pamjoint._numerics import tiers
c = pj.find_limit_cycle(pj.Pulse(1.5e5, 0.4e5, 0.1))
entry = next(t for t in tiers._TIERED.values() if t.where[1] == "solve_path")
print(repr(c.amplitude_rad), repr(c.period), bool(entry._ready))
"""


def test_a_first_cycle_on_an_empty_cache_is_answered_before_it_is_compiled(tmp_path):
    out, err = _fresh(_FIRST_CYCLE, tmp_path)
    amplitude, period, through = out.split()
    assert through == "False"  # answered interpreted: the background was still compiling
    assert "run as Python (slower) while a background process compiles them" in err
    here = pj.find_limit_cycle(PULSE)
    assert float(amplitude) == pytest.approx(here.amplitude_rad, rel=1e-12)
    assert float(period) == pytest.approx(here.period, rel=1e-12)


class _Never(tiers._Job):
    """A compilation that never ends."""


def test_a_long_call_waits_for_the_compiled_kernel_and_a_stop_ends_the_wait(monkeypatch):
    monkeypatch.setenv(tiers.ENV, "1")
    reciprocal = _reciprocal()
    background = _Background(reciprocal)
    monkeypatch.setattr(tiers, "_background", lambda: background)
    monkeypatch.setattr(tiers, "interpreted", lambda fn: pytest.fail("ran interpreted"))
    entry = tiers.Tiered(reciprocal, ("tests.test_tiers", "_reciprocal"))
    assert entry.compiled(0.0, np.zeros(1)) == np.inf and entry._ready
    never = _reciprocal()
    monkeypatch.setattr(background, "request", lambda where, sig: _Never())
    waiting = tiers.Tiered(never, ("tests.test_tiers", "_reciprocal"))
    stop = np.zeros(1)
    threading.Timer(0.3, lambda: stop.__setitem__(0, 1.0)).start()
    assert waiting.compiled(2.0, np.zeros(1), stop=stop) is None  # stopped, not compiled
    assert not python_face(never).signatures


_WAITING_AT_THE_END = """
import time, types
from concurrent.futures import ThreadPoolExecutor
from pamjoint._numerics import tiers
# a kernel whose compilation never ends, waited for on a pool's thread
tiers._TIERED[None] = types.SimpleNamespace(_jobs={0: tiers._Job()})
future = ThreadPoolExecutor(1).submit(tiers.settle)
time.sleep(0.3)
print("waiting" if not future.done() else "done", flush=True)
"""


def test_a_pools_thread_waiting_for_the_background_does_not_hold_pythons_end():
    """Python joins a pool's threads as it ends: one waiting for a compile would hold the
    end until it is done (a Ctrl-C of `pamjoint explore` on an empty cache: 25 s)."""
    proc = subprocess.Popen(
        [sys.executable, "-c", _WAITING_AT_THE_END], stdout=subprocess.PIPE,
        stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    try:
        assert proc.stdout.readline().strip() == "waiting"
        start = time.monotonic()
        out, err = proc.communicate(timeout=30)
        assert time.monotonic() - start < 5
    finally:
        proc.kill()
        proc.communicate()
    assert proc.returncode == 0 and err == ""


_ATLAS = """
import numpy as np, pamjoint as pj
ds = pj.atlas(np.linspace(1e5, 3e5, {n}), np.linspace(2e4, 1e5, {n}), 0.1)
np.save({path!r}, ds.amplitude_deg.values)
"""


@pytest.mark.slow
@pytest.mark.parametrize("n", [4, 20])  # 16 points in one chunk; 400 points, two chunks
def test_a_small_atlas_runs_interpreted_a_larger_one_waits_for_the_compiler(tmp_path, n):
    path = tmp_path / "amplitude.npy"
    _, err = _fresh(_ATLAS.format(n=n, path=str(path)), tmp_path / "cache")
    interpreted = "run as Python (slower)" in err
    assert interpreted == (n == 4), err
    assert interpreted or "compiling the numerical kernels" in err
    here = pj.atlas(np.linspace(1e5, 3e5, n), np.linspace(2e4, 1e5, n), 0.1)
    np.testing.assert_allclose(np.load(path), here.amplitude_deg.values, rtol=1e-12)


_FORKED = """
import multiprocessing as mp, time
import pamjoint as pj
from pamjoint._numerics import tiers
pulse = pj.Pulse(1.5e5, 0.4e5, 0.1)
pj.find_limit_cycle(pulse)  # interpreted: the background compiles meanwhile
def child(q):
    t0 = time.monotonic()
    while time.monotonic() - t0 < 500:
        pj.find_limit_cycle(pulse)
        entry = next(t for t in tiers._TIERED.values() if t.where[1] == "solve_path")
        if entry._ready:
            q.put(time.monotonic() - t0)
            return
        time.sleep(0.2)
    q.put(None)
t0 = time.monotonic()
ctx = mp.get_context("fork")
q = ctx.Queue()
p = ctx.Process(target=child, args=(q,))
p.start()
took = q.get()
p.join()
print(took)
"""


@pytest.mark.slow
def test_a_forked_child_reaches_the_compiled_kernels(tmp_path):
    """A child forked while the parent's background compiles (multiprocessing's fork,
    Dask's local workers) runs compiled once the compilation is done: it forgets the
    parent's jobs and asks again, so it finds the kernels in the cache."""
    out, _ = _fresh(_FORKED, tmp_path)
    took = out.split()[-1]
    assert took != "None", "the child never ran compiled"
    assert float(took) < 300  # within a compilation's time (30-60 s here)


_SOLVE = """
import numpy as np
from pamjoint._numerics import linalg
x = np.zeros(2)
linalg.lin_solve(np.array([[2.0, 0.0], [0.0, 4.0]]), np.array([1.0, 1.0]), 2, x)
print(x[0], x[1])
"""


@pytest.mark.parametrize("part", [".nbi", pytest.param(".nbc", marks=pytest.mark.slow)])  # 8 s each
def test_a_damaged_cache_file_is_set_aside_and_rebuilt(tmp_path, part):
    """A truncated index or data file of numba's cache: one line says it is set aside,
    the kernel compiles again and answers; the next run loads the rebuilt file quietly."""
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path), tiers.ENV: "0"}

    def solve():
        r = subprocess.run([sys.executable, "-c", _SOLVE], env=env, capture_output=True,
                           text=True, check=False)  # fmt: skip
        assert r.returncode == 0, r.stderr
        assert r.stdout.split() == ["0.5", "0.25"]
        return [line for line in r.stderr.splitlines() if "numba's cache" in line]

    assert solve() == []
    # the file of lin_solve as Python calls it
    damaged = next(p for p in tmp_path.rglob(f"linalg.lin_solve.python-*{part}"))
    with open(damaged, "r+b") as fh:
        fh.truncate(10)
    said = solve()
    assert len(said) == 1 and "could not be read" in said[0] and "set aside" in said[0]
    assert damaged.with_name(damaged.name + ".damaged").exists()
    assert solve() == []
