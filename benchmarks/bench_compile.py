"""What a user waits for the first time: numba compiling the kernels, path by path.

    python benchmarks/bench_compile.py [--save]

Runs the README's paths (a limit cycle, a simulation, a controller, an atlas, a fit) in a
fresh process with an empty cache (compiling), then in another fresh process with the cache
that run wrote (loading), and prints the wall time of each step in both.
"""

import sys
import tempfile

from _common import fresh_process, save

_PATHS = """
import json, time
t = {}
t0 = time.perf_counter()
import numpy as np, pamjoint as pj
t["import"] = time.perf_counter() - t0
pulse = pj.Pulse(1.5e5, 0.4e5, 0.1)
def step(name, fn):
    s = time.perf_counter(); fn(); t[name] = time.perf_counter() - s
step("limit cycle", lambda: pj.find_limit_cycle(pulse))
step("simulate", lambda: pj.simulate(pulse, 3.0))
step("dead-beat control", lambda: pj.simulate(
    pulse, 3.0, controller=pj.PulseWidthController.deadbeat(pulse)))
step("exact control", lambda: pj.simulate(
    pulse, 3.0, controller=pj.ExactPulseWidthController.at(pulse)))
step("atlas 10 x 10", lambda: pj.atlas(
    np.linspace(1e5, 3e5, 10), np.linspace(2e4, 1e5, 10), 0.1))
step("fit damping", lambda: pj.fit_damping(pj.synthetic.free_swing(seed=1), p_nominal=1.5e5))
t["total"] = time.perf_counter() - t0
print(json.dumps(t))
"""


def main():
    with tempfile.TemporaryDirectory() as cache:
        cold = fresh_process(_PATHS, cache)
        warm = fresh_process(_PATHS, cache)
    print("first run (compiling, empty cache) and later runs (cache warm), fresh processes:")
    print(f"  {'step':<20} {'first run':>10} {'later':>10}")
    for name in cold:
        print(f"  {name:<20} {cold[name]:>9.2f}s {warm[name]:>9.2f}s")
    if "--save" in sys.argv:
        save("compile", {"cold": cold, "warm": warm})


if __name__ == "__main__":
    main()
