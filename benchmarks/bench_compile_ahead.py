"""`pamjoint compile`: every plant's kernel set compiled ahead, as a container image or a
CI job would run it before its first call.

    python benchmarks/bench_compile_ahead.py [--save]

In a fresh process with an empty numba cache, ``pj.compile_kernels()`` (each plant's set
in a child process of its own, one after another); then in another fresh process with
the cache it wrote (every set loaded: what a second run costs). The empty-cache run is
measured REPEATS times (a shared machine's speed swings by 1.5x within minutes): the
median is what is printed and saved, with the range, and with each plant's median.
"""

import statistics
import sys
import tempfile

from _common import fresh_process, machine, save

_AHEAD = """
import json
import pamjoint as pj
seconds = pj.compile_kernels(progress=False)
print(json.dumps({**seconds, "total": sum(seconds.values())}))
"""

REPEATS = 3


def main():
    runs, loads = [], []
    for _ in range(REPEATS):
        with tempfile.TemporaryDirectory() as cache:
            runs.append(fresh_process(_AHEAD, cache))
            loads.append(fresh_process(_AHEAD, cache))
    median = {k: statistics.median(r[k] for r in runs) for k in runs[0]}
    totals = [r["total"] for r in runs]
    loaded = statistics.median(r["total"] for r in loads)
    print(f"pamjoint compile, every plant, on {machine()} (median of {REPEATS}, range):")
    for name, seconds in median.items():
        spread = [r[name] for r in runs]
        print(f"  {name:<10} {seconds:6.1f} s ({min(spread):.0f}-{max(spread):.0f})")
    print(f"  again, loading them: {loaded:.1f} s")
    if "--save" in sys.argv:
        save("compile_ahead", {"median": median, "runs": totals, "loaded": loaded})


if __name__ == "__main__":
    main()
