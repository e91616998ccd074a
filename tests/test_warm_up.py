"""What lets the suite run on an empty numba cache while its kernels compile: the lock
each kernel set compiles under, and the files run first because they call no kernel."""

import fcntl
import os
import subprocess
import sys

import pytest

from pamjoint._numerics.tiers import machine_lock

from .conftest import KERNEL_FREE

_JOINT = "pamjoint._numerics.engine_0_joint_plant.cycles"
_KNEED = "pamjoint._numerics.engine_3_kneed_walker.integrator"


def _taken(path: str) -> bool:
    with open(path, "a") as f:
        try:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            return True
        return False


def test_each_kernel_set_compiles_under_its_own_lock():
    """While one plant's set compiles, the same set's lock is taken and another plant's,
    or the shared kernels', is free (one lock per cache made a process compiling the
    kneed walker wait for one compiling the joint)."""
    with machine_lock(_JOINT) as held:
        assert _taken(held.path)
        assert machine_lock(_JOINT + ".other").path == held.path  # one set, one lock
        assert not _taken(machine_lock(_KNEED).path)
        assert not _taken(machine_lock("pamjoint._numerics.linalg").path)
    assert not _taken(machine_lock(_JOINT).path)
    assert machine_lock("pamjoint._numerics.linalg").path == machine_lock().path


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
