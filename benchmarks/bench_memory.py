"""Peak resident memory of long runs, each in a fresh process.

    python benchmarks/bench_memory.py [--save]

`pamjoint simulate` over 1e5 s and `pamjoint control` over a million cycles: both keep
every peak and pulse, and at most a million samples of the motion (thinned evenly), so
their memory stays bounded however long they run.
"""

import subprocess
import sys
import time

_RUN = """
import resource, runpy, sys
sys.argv = ["pamjoint", *{args!r}]
try:
    runpy.run_module("pamjoint", run_name="__main__")
except SystemExit as exc:
    code = exc.code
print("MAXRSS", resource.getrusage(resource.RUSAGE_SELF).ru_maxrss, code)
"""

PAPER = ["--p-nominal", "1.5e5", "--delta-p", "4e4", "--width", "0.1"]
RUNS = {
    "simulate, 1e5 s": ["simulate", *PAPER, "--duration", "1e5", "--json"],
    "control, 1e6 cycles": ["control", *PAPER, "--push", "0.2", "--cycles", "1000000", "--json"],
}


def peak_mb(args):
    out = subprocess.run(
        [sys.executable, "-c", _RUN.format(args=args)], capture_output=True, text=True, check=True
    ).stdout
    line = next(x for x in out.splitlines() if x.startswith("MAXRSS"))
    _, kb, code = line.split()
    return int(kb) / 1024.0, code


def main():
    from _common import save

    found = {}
    base, _ = peak_mb(["params"])
    print(f"a fresh process running `pamjoint params`: {base:.0f} MB")
    for name, args in RUNS.items():
        t0 = time.perf_counter()
        mb, code = peak_mb(args)
        took = time.perf_counter() - t0
        found[name] = mb
        print(f"{name}: peak resident memory {mb:.0f} MB ({took:.0f} s, exit {code})")
    if "--save" in sys.argv:
        save("memory", found)


if __name__ == "__main__":
    main()
