"""The times a user is told are measured for the kernels they run: the first-compile
notice and the README's Speed table come from the benchmarks, stamped with the kernels'
sources, and a change of the kernels fails here until they are measured again."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from pamjoint._numerics import compile_notice, first_compile_times, kernel_stamp

ROOT = Path(__file__).resolve().parent.parent
RESULTS = ROOT / "benchmarks" / "results"
KERNEL_BENCHMARKS = (
    "compile",
    "compile_ahead",
    "reproduce",
    "cycle",
    "atlas",
    "envelope",
    "walker",
    "memory",
)

_COMPILE_TWICE = """
import numpy as np
from pamjoint._numerics import linalg
for _ in range(2):
    linalg.lin_solve(np.eye(2), np.ones(2), 2, np.zeros(2))
"""


def _run(code, cache):
    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache)}
    return subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True
    )


def test_a_first_compilation_is_announced_once_and_a_cached_one_not(tmp_path):
    first = _run(_COMPILE_TWICE, tmp_path)
    lines = [ln for ln in first.stderr.splitlines() if "compiling the numerical kernels" in ln]
    assert len(lines) == 1, first.stderr
    assert lines[0] == compile_notice("lin_solve")
    again = _run(_COMPILE_TWICE, tmp_path)  # loaded from the cache the first run wrote
    assert "compiling" not in again.stderr


def test_the_first_compile_times_are_measured_for_these_kernels():
    data = first_compile_times()
    assert data is not None, (
        "src/pamjoint/first_compile.json is missing or was measured for other kernel "
        "sources: run `python benchmarks/bench_compile.py --save` on a 2-core machine"
    )
    entry = "solve_path (joint_plant)"  # the way in of a limit cycle, an atlas
    assert entry in data["seconds"]
    assert {"solve_path (simplest_walker)", "solve_path (compass_walker)"} <= set(data["seconds"])
    seconds = data["seconds"][entry]
    assert f"about {seconds:.0f} s (measured on {data['machine']})" in compile_notice(entry)


@pytest.mark.parametrize("name", KERNEL_BENCHMARKS)
def test_the_speed_table_is_measured_for_these_kernels(name):
    res = json.loads((RESULTS / f"{name}.json").read_text())
    assert res.get("kernel_stamp") == kernel_stamp(), (
        f"benchmarks/results/{name}.json was measured for other kernel sources: run "
        f"`python benchmarks/bench_{name}.py --save` and `python tools/readme.py`"
    )


def test_the_speed_table_names_its_machine_date_and_stamp():
    text = (ROOT / "README.md").read_text()
    table = text[text.index("<!-- table: timings -->") : text.index("## Documentation")]
    res = json.loads((RESULTS / "compile.json").read_text())
    assert res["machine"] in table and res["date"] in table
    assert kernel_stamp()[:12] in table
