"""Long runs in bounded memory: a long simulation drawn, a long walk, a damping fit to a
million-row record, each in a fresh process, peak resident memory at most 300 MB (the
runs and the measurement are benchmarks/bench_memory.py's)."""

import importlib.util
from pathlib import Path

import pytest

LIMIT_MB = 300


def _bench():
    path = Path(__file__).resolve().parent.parent / "benchmarks" / "bench_memory.py"
    spec = importlib.util.spec_from_file_location("bench_memory", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.mark.slow
def test_long_runs_stay_within_300_mb(tmp_path):
    bench = _bench()
    peaks = {}
    for name, args in bench.long_runs(tmp_path).items():
        mb, code = bench.peak_mb(args)
        assert code in ("0", "None"), (name, code)
        peaks[name] = mb
    print("peak resident memory:", {k: f"{v:.0f} MB" for k, v in peaks.items()})
    assert all(v <= LIMIT_MB for v in peaks.values()), peaks
