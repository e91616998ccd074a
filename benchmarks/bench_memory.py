"""Peak resident memory of long runs, each in a fresh process.

    python benchmarks/bench_memory.py [--save]

`pamjoint simulate` over 1e5 s and `pamjoint control` over a million cycles keep every
peak and pulse and at most a million samples of the motion (thinned evenly); a long run
only drawn, a long walk and a fit to a million-row record keep what a figure or a fit
needs: their memory stays bounded however long they run (tests/test_memory.py holds the
last three to 300 MB with ``peak_mb``).
"""

import subprocess
import sys
import tempfile
import time
from pathlib import Path

# VmHWM, the high-water mark of the process's own memory (ru_maxrss would carry over the
# RSS of a large process it was forked from, a test runner's)
_RUN = """
import runpy, sys
sys.argv = ["pamjoint", *{args!r}]
try:
    runpy.run_module("pamjoint", run_name="__main__")
except SystemExit as exc:
    code = exc.code
hwm = [ln.split()[1] for ln in open("/proc/self/status") if ln.startswith("VmHWM")][0]
print("MAXRSS", hwm, code)
"""

PAPER = ["--p-nominal", "1.5e5", "--delta-p", "4e4", "--width", "0.1"]


def long_runs(folder) -> dict:
    """The bounded runs, their files in ``folder`` (a million-row free swing written)."""
    import pamjoint as pj

    record = Path(folder) / "swing.csv"
    pj.synthetic.free_swing(duration=1000.0, rate=1000.0, path=record)
    return {
        "simulate 2e4 s, drawn": [
            "simulate", *PAPER, "--duration", "2e4", "--plot", str(Path(folder) / "long.png"),
        ],
        "walk, 1e5 steps": ["walk", "--steps", "100000"],
        "fit-damping, 1e6 rows": ["fit-damping", str(record), "--p-nominal", "1.5e5"],
    }  # fmt: skip


RUNS = {
    "simulate, 1e5 s": ["simulate", *PAPER, "--duration", "1e5", "--json"],
    "control, 1e6 cycles": ["control", *PAPER, "--push", "0.2", "--cycles", "1000000", "--json"],
}


def peak_mb(args):
    """(peak resident memory [MB], exit code) of ``pamjoint ARGS`` in a fresh process."""
    out = subprocess.run(
        [sys.executable, "-c", _RUN.format(args=[str(a) for a in args])],
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    line = next(x for x in out.splitlines() if x.startswith("MAXRSS"))
    _, kb, code = line.split()
    return int(kb) / 1024.0, code


def main():
    from _common import save

    found = {}
    base, _ = peak_mb(["params"])
    print(f"a fresh process running `pamjoint params`: {base:.0f} MB")
    folder = tempfile.mkdtemp()
    for name, args in {**RUNS, **long_runs(folder)}.items():
        t0 = time.perf_counter()
        mb, code = peak_mb(args)
        took = time.perf_counter() - t0
        found[name] = mb
        print(f"{name}: peak resident memory {mb:.0f} MB ({took:.0f} s, exit {code})")
    if "--save" in sys.argv:
        save("memory", found)


if __name__ == "__main__":
    main()
