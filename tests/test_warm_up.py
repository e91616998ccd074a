"""What lets the suite run on an empty numba cache while its kernels compile: the one
lock every compile into a cache takes, and the files run first because they call no
kernel."""

import os
import subprocess
import sys
import time

import pytest

from pamjoint._numerics.tiers import machine_lock

from .conftest import KERNEL_FREE

_FIRST_CYCLE = "import pamjoint as pj; pj.find_limit_cycle(pj.Pulse(1.5e5, 0.4e5, 0.1))"


@pytest.mark.slow  # 6 s each
@pytest.mark.parametrize(
    "command, tier",
    [(["-m", "pamjoint", "compile", "kneed"], "1"), (["-c", _FIRST_CYCLE], "0")],
    ids=["pamjoint compile", "a first cycle with the tier off"],
)
def test_nothing_compiles_into_a_cache_while_another_process_does(
    command, tier, tmp_path, monkeypatch
):
    """Every compile into one cache waits for its one lock, whoever asks and whichever
    plant it is for: here ``pamjoint compile`` of another plant than the one being
    compiled, and a call compiling in its caller (the tier off, as two such jobs on a
    shared home would). The kernels the sets share are numbered in one numba index per
    function (each law's link, a closure, among them), and two processes adding to it at
    once can give two closures' code the same file (a lock per kernel set was tried, and
    dropped for this; the tier off took no lock before)."""
    cache = tmp_path / "cache"
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(cache))
    env = {**os.environ, "PAMJOINT_BACKGROUND_COMPILE": tier}
    with machine_lock():
        child = subprocess.Popen(
            [sys.executable, *command],
            env=env,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            start_new_session=True,
        )
        try:
            time.sleep(6.0)
            assert child.poll() is None
            assert not (cache.exists() and list(cache.rglob("*.nbi")))  # it compiled nothing
        finally:
            os.killpg(child.pid, 9)
            child.wait()


def test_the_lock_is_reentrant_in_a_process(tmp_path, monkeypatch):
    """``pamjoint compile`` holds the lock while its calls, with the tier off, take it
    again: a second flock of the same file in one process would wait for ever."""
    import threading

    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))  # not the suite's: none holds it

    def nested():
        with machine_lock(), machine_lock():
            pass

    worker = threading.Thread(target=nested, daemon=True)
    worker.start()
    worker.join(timeout=10.0)
    assert not worker.is_alive()


_NO_KERNELS = """
import os
from numba.core import event

def _log(line):
    with open(os.environ["KERNELS_LOG"], "a") as log:
        log.write(line + "\\n")

def pytest_configure(config):
    class Listener(event.Listener):
        def on_start(self, e):
            f = e.data["dispatcher"].py_func
            if f.__module__.startswith("pamjoint"):
                _log(f"compiled {f.__module__}.{f.__qualname__}")

        def on_end(self, e):
            pass

    event.register("numba:compile", Listener())

def pytest_sessionfinish(session):
    from pamjoint._numerics import tiers

    if tiers.kernel_calls():
        _log(f"{tiers.kernel_calls()} calls into the kernel sets")
"""


@pytest.mark.slow  # 50 s: the files of the list run on an empty cache
def test_the_files_run_first_call_no_kernel(tmp_path):
    """The files the suite runs first (conftest.KERNEL_FREE), run on an empty cache, make
    no call into the kernel sets (which would run as Python or wait for their compile) and
    compile no kernel of pamjoint's in the process."""
    (tmp_path / "no_kernels.py").write_text(_NO_KERNELS)
    log = tmp_path / "kernels.txt"
    env = {
        **os.environ,
        "NUMBA_CACHE_DIR": str(tmp_path / "cache"),
        "KERNELS_LOG": str(log),
        "PYTHONPATH": os.pathsep.join([str(tmp_path), os.environ.get("PYTHONPATH", "")]),
    }
    here = os.path.dirname(__file__)
    files = [os.path.join(here, f) for f in KERNEL_FREE if f != "test_warm_up.py"]
    done = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-p", "no_kernels", "-p", "no:cacheprovider",
         *files],
        env=env, capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    assert done.returncode == 0, done.stdout[-2000:]
    assert not log.exists(), log.read_text()
