"""Long runs in bounded memory: a long simulation drawn, a long walk, a damping fit to a
million-row record, each in a fresh process, peak resident memory at most 300 MB."""

import subprocess
import sys

import pytest

LIMIT_MB = 300
PAPER = ["--p-nominal", "1.5e5", "--delta-p", "4e4", "--width", "0.1"]

# VmHWM, the high-water mark of this process's own memory: ru_maxrss would carry over the
# RSS of the (large) pytest process the child was forked from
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


def _peak_mb(args):
    out = subprocess.run(
        [sys.executable, "-c", _RUN.format(args=[str(a) for a in args])],
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    _, kb, code = out.strip().splitlines()[-1].split()
    assert code in ("0", "None"), out[-2000:]
    return int(kb) / 1024


@pytest.mark.slow
def test_long_runs_stay_within_300_mb(tmp_path):
    import pamjoint as pj

    record = tmp_path / "swing.csv"
    pj.synthetic.free_swing(duration=1000.0, rate=1000.0, path=record)  # a million rows
    runs = {
        "simulate 2e4 s --plot": [
            "simulate", *PAPER, "--duration", "2e4", "--plot", tmp_path / "long.png"
        ],
        "walk --steps 100000": ["walk", "--steps", "100000"],
        "fit-damping on 1e6 rows": ["fit-damping", record, "--p-nominal", "1.5e5"],
    }  # fmt: skip
    peaks = {name: _peak_mb(args) for name, args in runs.items()}
    print("peak resident memory:", {k: f"{v:.0f} MB" for k, v in peaks.items()})
    assert all(v <= LIMIT_MB for v in peaks.values()), peaks
