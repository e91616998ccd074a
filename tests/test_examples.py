"""The worked examples in examples/ run as a user runs them, and write what they promise."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"

WRITES = {
    "design_a_joint.py": ("design.png", "design.toml"),
    "identify_a_rig.py": ("rig.toml", "rig.png", "swing.csv", "stretch.csv", "run.csv"),
    "map_and_control.py": ("map.png", "control.png"),
    "how_far_it_goes.py": ("branch.png", "envelope.png", "basin.png", "rig.csv"),
    "least_air.py": ("least_air.png", "least_air.toml"),
}


def test_every_example_is_listed():
    assert sorted(p.name for p in EXAMPLES.glob("*.py")) == sorted(WRITES)


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(WRITES))
def test_example_runs(name, tmp_path):
    res = subprocess.run(
        [sys.executable, str(EXAMPLES / name)],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=600,
        env={**os.environ, "MPLBACKEND": "Agg"},
    )
    assert res.returncode == 0, res.stderr[-3000:]
    for f in WRITES[name]:
        assert (tmp_path / f).stat().st_size > 0, f
    assert "Traceback" not in res.stderr
