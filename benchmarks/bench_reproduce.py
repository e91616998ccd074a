"""`pamjoint reproduce`, the quick start's main job, as a new user runs it.

    python benchmarks/bench_reproduce.py [--save]

The command in a fresh process, timed from outside (the interpreter's start and the
import included), with the interpreted tier on as a user's process has it: on an empty
numba cache (the first run of a new machine: its kernels compile in a background
process, and the atlas, too long to run as Python, waits for them), then twice more on
the cache it wrote (the later one is what later runs cost). The empty-cache run is made
REPEATS times (a shared machine's speed swings by 1.5x within minutes): the median is
printed and saved, with the range and each step's seconds as the command states them.
"""

import statistics
import sys
import tempfile

from _common import fresh_process, machine, save

_REPRODUCE = """
import json, re, subprocess, sys, tempfile, time
out = tempfile.mkdtemp()
start = time.perf_counter()
done = subprocess.run([sys.executable, "-m", "pamjoint", "reproduce", "-o", out],
                      capture_output=True, text=True, check=True)
seconds = time.perf_counter() - start
steps = {m[2]: float(m[3]) for m in re.finditer(r"^\\[(\\d+)/\\d+\\] (.+) \\(([\\d.]+) s\\)$",
                                                 done.stdout, re.M)}
print(json.dumps({"seconds": seconds, "steps": steps}))
"""

REPEATS = 3


def main():
    cold, warm = [], []
    for _ in range(REPEATS):
        with tempfile.TemporaryDirectory() as cache:
            cold.append(fresh_process(_REPRODUCE, cache, background=True))
            fresh_process(_REPRODUCE, cache, background=True)  # what the first left
            warm.append(fresh_process(_REPRODUCE, cache, background=True))
    runs = [r["seconds"] for r in cold]
    median = statistics.median(runs)
    steps = {k: statistics.median(r["steps"][k] for r in cold) for k in cold[0]["steps"]}
    longest = max(steps, key=steps.get)
    later = statistics.median(r["seconds"] for r in warm)
    later_steps = {k: statistics.median(r["steps"][k] for r in warm) for k in steps}
    print(f"pamjoint reproduce on {machine()} (median of {REPEATS}, range):")
    print(f"  empty cache: {median:.1f} s ({min(runs):.1f}-{max(runs):.1f})")
    print(
        f"    its longest step: {longest} ({steps[longest]:.1f} s; "
        f"later {later_steps[longest]:.1f} s)"
    )
    print(f"  later runs: {later:.1f} s")
    if "--save" in sys.argv:
        save(
            "reproduce",
            {
                "median": median,
                "runs": runs,
                "steps": steps,
                "longest": longest,
                "later": later,
                "later_steps": later_steps,
            },
        )


if __name__ == "__main__":
    main()
