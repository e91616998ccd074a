"""The explorer as a user meets it: `pamjoint explore` started afresh, its joint page in a
real browser, the time from a field's change to the new amplitude on the page, for the
first change once the page's warm-up notice has gone and for later ones, on an empty
numba cache and on a warm one; beside them the scipy reference's time for one of the same cycles.

    python benchmarks/bench_explorer.py [--save] [--updates 8]

Needs Debian's chromium and chromium-driver and selenium (the test extras). The server is
a new process (`python -m pamjoint explore --no-browser`), so a cold run starts from no
compiled kernel at all, as a new user's first `pamjoint explore` does.
"""

import os
import signal
import socket
import statistics
import subprocess
import sys
import tempfile
import time

from _common import best_of, reference_cycle, save
from tests.browser import chromium, enter, wait_for

import pamjoint as pj

# widths typed one after the other (P_N 150 kPa, dP 40 kPa, the page's opening setting)
WIDTHS_MS = (80, 120, 90, 110, 70, 130, 100, 85, 115, 95)


def _free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _session(browser, cache: str, updates: int) -> dict:
    """One server process with numba's cache in ``cache``: [ms] of each update."""
    port = _free_port()
    env = dict(os.environ, NUMBA_CACHE_DIR=cache)
    args = [sys.executable, "-m", "pamjoint", "explore", "--port", str(port), "--no-browser"]
    server = subprocess.Popen(args, env=env, stderr=subprocess.PIPE, text=True)
    try:
        server.stderr.readline()  # the address: the server listens
        t0 = time.perf_counter()
        browser.get(f"http://127.0.0.1:{port}/")
        wait_for(browser, "amplitude", lambda s: s not in ("–", ""))
        opened = time.perf_counter() - t0
        wait_for(browser, "status", lambda s: "warming up" not in s, timeout=600)
        ready = time.perf_counter() - t0
        times = []
        for k in range(updates + 1):
            ms, _ = enter(browser, "width", f"{WIDTHS_MS[k % len(WIDTHS_MS)]}ms", "amplitude")
            if ms < 0:
                raise RuntimeError("the page did not change within 10 s of an input")
            times.append(ms)
    finally:
        server.send_signal(2)  # Ctrl-C, as a user stops it
        server.communicate(timeout=60)
    return {"page_shown_s": opened, "ready_s": ready, "first_ms": times[0], "later_ms": times[1:]}


def main():
    # started in the background by a non-interactive shell, this process has Ctrl-C
    # ignored and its children would inherit that: the server could not be stopped
    if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
        signal.signal(signal.SIGINT, signal.default_int_handler)
    updates = int(sys.argv[sys.argv.index("--updates") + 1]) if "--updates" in sys.argv else 8
    browser = chromium()
    if browser is None:
        sys.exit("bench_explorer needs chromium, chromium-driver (apt) and selenium (pip)")
    browser.set_script_timeout(30)
    rows = {}
    try:
        with tempfile.TemporaryDirectory() as cache:
            rows["empty cache"] = _session(browser, cache, updates)
            rows["warm cache"] = _session(browser, cache, updates)
    finally:
        browser.quit()
    pulse = pj.Pulse(1.5e5, 0.4e5, 0.1)
    ours = best_of(lambda: pj.find_limit_cycle(pulse), 5)
    ref = best_of(lambda: reference_cycle(pulse, pj.Joint.paper()), 1)
    for name, r in rows.items():
        later = r["later_ms"]
        print(
            f"{name}: page shown in {r['page_shown_s']:.1f} s, warmed up in "
            f"{r['ready_s']:.1f} s; then the first update "
            f"{r['first_ms']:.0f} ms, later ones median {statistics.median(later):.0f} ms, "
            f"longest {max(later):.0f} ms ({len(later)} updates)"
        )
    later = statistics.median(rows["warm cache"]["later_ms"])
    print(
        f"one cycle: find_limit_cycle {1e3 * ours:.1f} ms, the scipy reference "
        f"{1e3 * ref:.0f} ms; a warm page's later update (the cycle, two periods simulated, "
        f"the push response, the figures sent and drawn) takes {later / (1e3 * ref):.2f} x "
        f"the reference's cycle alone"
    )
    if "--save" in sys.argv:
        save("explorer", {"sessions": rows, "cycle_s": ours, "reference_cycle_s": ref})


if __name__ == "__main__":
    main()
