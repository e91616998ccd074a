"""The README's two design questions as a user runs them (the CLI, kernels loaded), and the
mean first passage's chain at the second one's answer: as computed (most images
interpolated between exact ones) against every image computed (the same answer), and the
design's screening chain there.

    python benchmarks/bench_design.py [--save]

A design has no scipy counterpart here; its cycles are the kernels' (``bench_cycle.py``
compares them with the scipy reference) and its chain is checked against the chain of
exact images, to the bit, in ``tests/test_disturbances.py``.
"""

import os
import subprocess
import sys
import time

from _common import best_of, compiled_here, save

import pamjoint as pj
from pamjoint.analysis import _markov
from pamjoint.analysis._design_problem import SCREEN_BINS

PRESETS = ["--preset", "festo-dmsp-10-200", "--preset", "festo-mha2"]
QUESTIONS = {
    "least air": ["--amplitude", "10deg", *PRESETS, "--quiet"],
    "with a mean first passage": [
        *("--amplitude", "10deg", *PRESETS, "--require", "mean_first_passage>=1e6"),
        *("--noise", "delta_p=15kPa", "--quiet"),
    ],
}


def _command(args) -> float:
    """The wall time of ``pamjoint design ARGS`` in a new process as a user's runs [s]."""
    env = {k: v for k, v in os.environ.items() if k != "PAMJOINT_BACKGROUND_COMPILE"}
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "pamjoint", "design", *args], check=True,
                   capture_output=True, env=env)  # fmt: skip
    return time.perf_counter() - t0


def main():
    compiled_here()
    joint = pj.Joint.preset("festo-dmsp-10-200", "festo-mha2")
    cycle = pj.find_limit_cycle(pj.Pulse(69923.9, 28933.4, 0.0680499), joint=joint)
    pj.mean_first_passage(cycle, 1.5e4)  # load the kernels
    seconds = {}
    for name, args in QUESTIONS.items():
        seconds[name] = _command(args)
        print(f"pamjoint design, {name}: {seconds[name]:.1f} s", flush=True)
    chain_s = best_of(lambda: pj.mean_first_passage(cycle, 1.5e4), 3)
    screen_s = best_of(lambda: pj.mean_first_passage(cycle, 1.5e4, bins=SCREEN_BINS), 3)
    every, _markov.EXACT_EVERY = _markov.EXACT_EVERY, 1
    try:
        exact_s = best_of(lambda: pj.mean_first_passage(cycle, 1.5e4), 3)
    finally:
        _markov.EXACT_EVERY = every
    print(
        f"a mean first passage at the answer (600 cells x 9 nodes): {chain_s:.2f} s; every "
        f"image computed: {exact_s:.2f} s: ratio {exact_s / chain_s:.1f}x; the design's "
        f"screening chain ({SCREEN_BINS} cells): {screen_s:.2f} s"
    )
    if "--save" in sys.argv:
        save(
            "design",
            {
                "questions_s": seconds,
                "chain_s": chain_s,
                "exact_chain_s": exact_s,
                "screen_chain_s": screen_s,
                "screen_bins": SCREEN_BINS,
            },
        )


if __name__ == "__main__":
    main()
