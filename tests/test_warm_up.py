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


@pytest.mark.slow  # 5 s
def test_a_plant_compiles_only_when_no_other_compiles_into_the_cache(tmp_path, monkeypatch):
    """Every compile into one cache waits for the one lock, whichever plant it is for: the
    kernels the sets share (each law's link, a closure) are numbered in one numba index
    per function, and two processes adding to it at once can give two closures' code
    the same file (a lock per kernel set was tried, and dropped for this)."""
    cache = tmp_path / "cache"
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(cache))
    with machine_lock():
        child = subprocess.Popen(
            [sys.executable, "-m", "pamjoint", "compile", "kneed"],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            start_new_session=True,
        )
        try:
            time.sleep(5.0)
            assert child.poll() is None
            assert not (cache.exists() and list(cache.rglob("*.nbi")))  # it compiled nothing
        finally:
            os.killpg(child.pid, 9)
            child.wait()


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
