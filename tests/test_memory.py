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


@pytest.mark.slow  # 13 s: a 0.55 GB store written and read back
def test_a_store_larger_than_the_limit_is_read_within_it(tmp_path):
    """An atlas store of 0.55 GB read back by the same call, summarised and drawn: the
    store opened lazily and reduced as it is read, the atlas's arrays never made (a
    fresh process takes about 240 MB; the benchmark reads a few GB in a quarter)."""
    bench = _bench()
    mb, size = bench.store_peak_mb(tmp_path, grid=(400, 400, 30))
    print(f"a {size:.0f} MB store read back, summarised and drawn: peak {mb:.0f} MB")
    assert mb <= 400 < 0.75 * size, (mb, size)


def test_a_store_is_read_lazily_with_the_same_answers(tmp_path):
    import numpy as np

    import pamjoint as pj

    args = (np.linspace(1.4e5, 1.6e5, 3), np.linspace(3e4, 5e4, 4), 0.1)
    computed = pj.atlas(*args, store=tmp_path / "a.nc")
    read = pj.atlas(*args, store=tmp_path / "a.nc")
    assert read.encoding["pamjoint_store"] == "read"
    assert read["amplitude_deg"].chunks is not None  # dask: nothing read yet
    assert pj.atlas_summary(read) == pj.atlas_summary(computed)
    assert read.load().identical(computed)
