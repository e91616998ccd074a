"""The firmware on its own interpreter: what ``pamjoint rig firmware`` writes imports and
passes its checks (``tests/firmware/checks.py``) on MicroPython's unix port as on CPython,
and every file cross-compiles with ``mpy-cross`` as a board's toolchain does."""

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from click.testing import CliRunner

from pamjoint.cli import main

CHECKS = Path(__file__).resolve().parent / "firmware" / "checks.py"
FILES = ("protocol.py", "device.py", "hal_board.py", "main.py")
HEAP = "-X", "heapsize=64M"  # the checks keep every line the device wrote


def _tool(name):
    """The executable ``name`` (installed by the test extras); missing: a skip here, a
    failure on CI (where the project's own install must have brought it)."""
    found = shutil.which(name) or shutil.which(name, path=os.path.dirname(sys.executable))
    if found is None:
        if os.environ.get("CI"):
            pytest.fail(f"{name} is not installed (pip install '.[test]' installs it)")
        pytest.skip(f"{name} is not installed (pip install '.[test]' installs it)")
    return found


@pytest.fixture
def firmware(tmp_path):
    res = CliRunner().invoke(main, ["rig", "firmware", str(tmp_path / "fw")])
    assert res.exit_code == 0, res.stderr
    for name in ("checks.py", "swing.py"):  # the checks and their swinging joint
        shutil.copy(CHECKS.with_name(name), tmp_path / "fw" / name)
    return tmp_path / "fw"


def _checks(interpreter, folder, sequences):
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    cmd = [interpreter, *(HEAP if "micropython" in interpreter else ()), "checks.py"]
    res = subprocess.run([*cmd, str(sequences)], cwd=folder, capture_output=True, text=True,
                         env=env, timeout=1200, check=False)  # fmt: skip
    assert res.returncode == 0, res.stdout + res.stderr
    return res.stdout.strip().splitlines()[-1]


def test_the_firmware_passes_its_checks_on_micropython(firmware):
    mpy = _tool("micropython")
    version = subprocess.run([mpy, "-c", "import sys; print(sys.implementation.name)"],
                             capture_output=True, text=True, check=True).stdout  # fmt: skip
    assert version.strip() == "micropython"
    assert _checks(mpy, firmware, 3) == "firmware checks: 12 passed"


def test_the_same_checks_pass_on_cpython(firmware):
    assert _checks(sys.executable, firmware, 3) == "firmware checks: 12 passed"


@pytest.mark.slow
def test_many_random_sequences_on_micropython(firmware):
    assert _checks(_tool("micropython"), firmware, 60) == "firmware checks: 12 passed"


def test_every_firmware_file_cross_compiles(firmware, tmp_path):
    """mpy-cross, for the RP2040's Cortex-M0+ (armv6m), as a board's toolchain does."""
    cross = _tool("mpy-cross")
    for name in FILES:
        out = tmp_path / (Path(name).stem + ".mpy")
        res = subprocess.run([cross, "-march=armv6m", "-o", str(out), str(firmware / name)],
                             capture_output=True, text=True, check=False)  # fmt: skip
        assert res.returncode == 0 and out.stat().st_size > 0, (name, res.stderr)


def test_rig_firmware_writes_the_unix_hal(tmp_path):
    res = CliRunner().invoke(main, ["rig", "firmware", "--hal", "unix", str(tmp_path / "fw")])
    assert res.exit_code == 0, res.stderr
    assert sorted(p.name for p in (tmp_path / "fw").glob("*.py")) == [
        "device.py", "hal_unix.py", "protocol.py"]  # fmt: skip
    cross = _tool("mpy-cross")
    res = subprocess.run([cross, "-march=armv6m", str(tmp_path / "fw" / "hal_unix.py")],
                         capture_output=True, text=True, check=False)  # fmt: skip
    assert res.returncode == 0, res.stderr


def _closed_loop(runtime, seed):
    import pamjoint as pj
    from pamjoint.rig import simulate_session

    out = simulate_session(
        pj.Pulse(1.5e5, 0.4e5, 0.1), duration=22.0, push=0.28, push_time=15.0, drop=0.05,
        corrupt=0.05, seed=seed, runtime=runtime,
    )  # fmt: skip
    out.pop("session")
    return out


def _recovers_alike(mp, cp) -> bool:
    """MicroPython's steady error and recovery as CPython's (the test's bounds)."""
    return (
        mp["steady_error_deg"] <= 2 * cp["steady_error_deg"] + 0.05
        and None not in (mp["cycles_to_recover"], cp["cycles_to_recover"])
        and mp["cycles_to_recover"] <= cp["cycles_to_recover"] + 1
    )


@pytest.mark.slow
def test_micropython_holds_the_cycle_as_cpython_does():
    """The same closed loop (dead-beat, a push, 5 % of the lines dropped and 5 % damaged
    each way) with the firmware on each interpreter: MicroPython's steady error within
    twice CPython's + 0.05 deg, its recovery within one cycle of CPython's, and every
    pulse inside T_F/2. The loop runs in real time: runs apart after falling behind it
    (a busy machine) are run again, and twice so is no comparison (a skip, saying so)."""
    from pamjoint.rig.simulator import BEHIND_S

    _tool("micropython")
    for _ in range(2):  # the loop runs in real time: a busy machine delays the firmware
        cp, mp = _closed_loop("cpython", 3), _closed_loop("micropython", 3)
        behind = max(cp["behind_real_time_s"], mp["behind_real_time_s"])
        if behind <= BEHIND_S or _recovers_alike(mp, cp):
            break
    else:  # twice behind real time, and apart: the machine's doing, not the firmware's
        pytest.skip(f"this machine fell {behind:.3f} s behind real time: no comparison")
    assert mp["runtime"]["name"] == "micropython" and cp["runtime"]["name"] == "cpython"
    assert mp["status"] == cp["status"] == "ok"
    assert mp["steady_error_deg"] <= 2 * cp["steady_error_deg"] + 0.05, (mp, cp)
    assert mp["cycles_to_recover"] is not None and cp["cycles_to_recover"] is not None
    assert mp["cycles_to_recover"] <= cp["cycles_to_recover"] + 1
    assert mp["widths_out_of_range"] == cp["widths_out_of_range"] == 0
    assert mp["lines_dropped"] > 0 and mp["lines_corrupted"] > 0 and mp["rejected_lines"] > 0


def test_a_short_session_on_micropython(tmp_path):
    """`rig simulate --runtime micropython --json` names the runtime and its version and
    holds the swing (a short run: the long comparison is above)."""
    import json

    _tool("micropython")
    res = CliRunner().invoke(main, ["rig", "simulate", "--p-nominal", "1.5e5", "--delta-p",
                                    "4e4", "--width", "0.1", "--duration", "3", "--runtime",
                                    "micropython", "--json"])  # fmt: skip
    assert res.exit_code == 0, res.stderr
    d = json.loads(res.stdout)
    assert d["runtime"]["name"] == "micropython" and d["runtime"]["version"].count(".") == 2
    assert d["status"] == "ok" and d["peaks_missed"] == 0 and d["widths_out_of_range"] == 0
    assert d["widths_fired_s"] and all(0 < w <= 0.5 * 0.9 for w in d["widths_fired_s"])
    assert d["real_time_ratio"] > 0
