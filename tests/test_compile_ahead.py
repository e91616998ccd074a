"""``pamjoint compile`` / ``pj.compile_kernels``: a plant's kernel set compiled ahead, so that
the first calls of a later process load every compiled form they need and compile none."""

import os
import subprocess
import sys

import pytest

import pamjoint as pj
from pamjoint.errors import ParameterError

# a later process's first calls, as a user makes them: what numba compiled (pamjoint's
# kernels only), how many calls ran as Python, and what was said on stderr
_FIRST_CALLS = """
import json
from numba.core import event
compiled = []
class Listener(event.Listener):
    def on_start(self, e):
        f = e.data["dispatcher"].py_func
        if f.__module__.startswith("pamjoint"):
            compiled.append(f.__qualname__)
    def on_end(self, e):
        pass
event.register("numba:compile", Listener())
import pamjoint as pj
from pamjoint._numerics import tiers
{calls}
print(json.dumps({{"compiled": compiled, "interpreted": tiers.interpreted_calls()}}))
"""
FIRST_CALLS = {
    "joint": "pulse = pj.Pulse(1.5e5, 0.4e5, 0.1)\n"
    "pj.find_limit_cycle(pulse)\n"
    "pj.simulate(pulse, 2.0, disturbances=[pj.Impulse(time=1.0, delta_omega=0.2)])\n"
    "pj.fit_damping(pj.synthetic.free_swing(seed=2, p_nominal=1.2e5), p_nominal=1.2e5)",
    "simplest": "w = pj.SimplestWalker(0.009)\npj.simulate_walk(w, 3, state=pj.find_gait(w).state)",
}


def test_a_plant_nobody_knows_is_refused_naming_the_choices():
    with pytest.raises(ParameterError, match="plants: each one of joint, simplest, pneumatic"):
        pj.compile_kernels(["walker"])
    with pytest.raises(ParameterError, match="got 'walker'"):
        pj.compile_kernels("walker")


@pytest.mark.slow  # a plant's compile on an empty cache: 20-35 s each
@pytest.mark.parametrize("plant", sorted(FIRST_CALLS))
def test_after_compile_the_first_calls_compile_nothing(plant, tmp_path):
    import json

    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache")}
    ahead = subprocess.run(
        [sys.executable, "-m", "pamjoint", "compile", plant],
        capture_output=True, text=True, env=env, timeout=600,
    )  # fmt: skip
    assert ahead.returncode == 0, ahead.stderr
    what = pj.kernels.PLANTS[plant][0]
    assert ahead.stderr.startswith(f"pamjoint: compiling the kernels of {what} (1 of 1")
    assert len(ahead.stderr.splitlines()) == 1, ahead.stderr  # no compile notice besides
    assert ahead.stdout.split()[-1] == "s" and what in ahead.stdout
    later = subprocess.run(
        [sys.executable, "-c", _FIRST_CALLS.format(calls=FIRST_CALLS[plant])],
        capture_output=True, text=True, env=env, timeout=600,
    )  # fmt: skip
    assert later.returncode == 0, later.stderr
    assert json.loads(later.stdout) == {"compiled": [], "interpreted": 0}
    assert later.stderr == ""  # no notice: nothing to compile, nothing run as Python


@pytest.mark.slow  # 4 s: a compile started in a child, then stopped
def test_ctrl_c_stops_it_at_once_with_one_line(tmp_path):
    """Ctrl-C (to the whole process group, as a terminal sends it) while a plant compiles:
    the command stops within a second or two, says one line, and no child is left."""
    import signal
    import time

    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache")}
    proc = subprocess.Popen(
        [sys.executable, "-m", "pamjoint", "compile", "simplest"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env,
        start_new_session=True,
    )  # fmt: skip
    time.sleep(4.0)  # the child is compiling by now
    os.killpg(proc.pid, signal.SIGINT)
    start = time.perf_counter()
    _, err = proc.communicate(timeout=60)
    assert time.perf_counter() - start < 5.0
    assert proc.returncode == 130, err
    lines = [line for line in err.splitlines() if line]
    assert lines[-1] == "pamjoint: interrupted (the kernels compiled before it stay in the cache)"
    assert len(lines) == 2 and "Traceback" not in err, err
    with pytest.raises(ProcessLookupError):  # the group is gone: the child too
        os.killpg(proc.pid, 0)
