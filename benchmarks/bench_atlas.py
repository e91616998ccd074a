"""Speed and accuracy of the atlas against the plain scipy implementation, in one run.

    python benchmarks/bench_atlas.py [--n 100] [--ref-points 20] [--workers N]

An n x n atlas at dt = 0.1 s over P_N 1-3e5 Pa and dP 0.2-1e5 Pa (after compilation),
then `ref-points` of its points with the scipy reference (solve_ivp DOP853 rtol 1e-12,
fsolve, finite differences). Prints the atlas wall time, the per-point time of both,
their ratio, the worst deviation, the numba compile time (a fresh process with an empty
cache) and the first atlas of a fresh process with the compile cache warm.
"""

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

import numpy as np
from tests.reference.joint_model import reference_cycle

import pamjoint as pj

_FRESH = """
import json, time
t0 = time.perf_counter()
import numpy as np, pamjoint as pj
t1 = time.perf_counter()
pj.atlas(np.linspace(1e5, 3e5, {n}), np.linspace(2e4, 1e5, {n}), 0.1)
t2 = time.perf_counter()
pj.atlas(np.linspace(1e5, 3e5, {n}), np.linspace(2e4, 1e5, {n}), 0.1)
t3 = time.perf_counter()
print(json.dumps({{"import": t1 - t0, "first": t2 - t1, "second": t3 - t2}}))
"""


def fresh_process(n, cache_dir):
    env = dict(os.environ, NUMBA_CACHE_DIR=cache_dir)
    out = subprocess.run(
        [sys.executable, "-c", _FRESH.format(n=n)],
        env=env,
        check=True,
        capture_output=True,
        text=True,
    ).stdout
    return json.loads(out.strip().splitlines()[-1])


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=100)
    ap.add_argument("--ref-points", type=int, default=20)
    ap.add_argument("--workers", type=int, default=None)
    args = ap.parse_args()
    n = args.n
    pn, dp = np.linspace(1e5, 3e5, n), np.linspace(2e4, 1e5, n)
    joint = pj.Joint.paper()

    with tempfile.TemporaryDirectory() as cache:
        cold = fresh_process(n, cache)  # empty cache: compiles
        warm = fresh_process(n, cache)  # cache written by the run before
    compile_time = cold["first"] - cold["second"]

    pj.atlas(pn[:3], dp[:3], 0.1)  # this process: load the kernels
    walls = []
    for _ in range(5):
        t0 = time.perf_counter()
        ds = pj.atlas(pn, dp, 0.1, workers=args.workers)
        walls.append(time.perf_counter() - t0)
    wall = min(walls)
    ok = np.argwhere(ds["status"].values == 0)
    rng = np.random.default_rng(0)
    pick = ok[rng.choice(len(ok), size=min(args.ref_points, len(ok)), replace=False)]
    worst_deg = worst_s = worst_mult = 0.0
    t0 = time.perf_counter()
    for i, j in pick:
        p = ds.isel(p_nominal=i, delta_p=j)
        pulse = pj.Pulse(float(p.p_nominal), float(p.delta_p), 0.1)
        ref = reference_cycle(pulse, joint, guess=np.radians(float(p.amplitude_deg)) * 1.02)
        worst_deg = max(worst_deg, abs(float(p.amplitude_deg) - ref["amplitude_deg"]))
        worst_s = max(worst_s, abs(float(p.period) - ref["period"]))
        worst_mult = max(worst_mult, abs(float(p.multiplier) - ref["multiplier"]))
    ref_per_point = (time.perf_counter() - t0) / len(pick)
    per_point = wall / ds["status"].size
    valid = int((ds["status"].values == 0).sum())
    print(
        f"atlas {n} x {n} at dt = 0.1 s ({valid} cycles in the working area, "
        f"{ds['status'].size - valid} invalid settings), workers = {args.workers or os.cpu_count()}"
    )
    print(f"  atlas wall time (best of 5, after compilation): {wall:.3f} s")
    print(
        f"  per point: atlas {1e6 * per_point:.1f} us (wall), scipy reference "
        f"{1e3 * ref_per_point:.1f} ms; ratio {ref_per_point / per_point:.0f}x"
    )
    print(f"  mean Newton evaluations per point: {float(ds['iterations'].mean()):.2f}")
    print(
        f"  worst deviation over {len(pick)} points: amplitude {worst_deg:.2e} deg, "
        f"period {worst_s:.2e} s, multiplier {worst_mult:.2e}"
    )
    print(f"  numba compile time (fresh process, empty cache): {compile_time:.1f} s")
    print(
        f"  fresh process, cache warm: import {warm['import']:.2f} s, first atlas "
        f"{warm['first']:.2f} s (import + first atlas {warm['import'] + warm['first']:.2f} s)"
    )


if __name__ == "__main__":
    main()
