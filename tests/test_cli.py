import json
import subprocess
import sys

import pytest
from click.testing import CliRunner

from pamjoint.cli import main

from .conftest import CYCLE_JSON_KEYS

PAPER = ["--p-nominal", "1.5e5", "--delta-p", "0.4e5", "--width", "0.1"]


def run(*args):
    res = CliRunner().invoke(main, list(args))
    return res.exit_code, res.stdout, res.stderr


def test_cycle_json_keys_and_values(paper_cycle):
    code, out, _ = run("cycle", *PAPER, "--json")
    assert code == 0
    d = json.loads(out)
    assert set(CYCLE_JSON_KEYS) <= set(d)
    assert d["amplitude_deg"] == pytest.approx(paper_cycle.amplitude_deg, abs=1e-9)
    assert d["multiplier"] == pytest.approx(paper_cycle.multiplier, abs=1e-9)
    assert d["status"] == "ok" and d["in_working_area"] is True


def test_units_are_accepted(paper_cycle):
    code, out, _ = run(
        "cycle", "--p-nominal", "1.5bar", "--delta-p", "40kPa", "--width", "100ms", "--json"
    )
    assert code == 0
    assert json.loads(out)["amplitude_deg"] == pytest.approx(paper_cycle.amplitude_deg, abs=1e-9)


def test_cycle_human_table():
    code, out, _ = run("cycle", *PAPER)
    assert code == 0
    assert "amplitude Theta_F" in out and "deg" in out and "mW" in out and "s/rad" in out


def test_params(tmp_path):
    code, out, _ = run("params", "--json", "--set", "beta=0.03")
    d = json.loads(out)
    assert code == 0 and d["joint"]["beta"] == 0.03
    assert d["derived"]["time_constant"] == pytest.approx(0.0436, rel=1e-3)
    code, out, _ = run("params")
    assert code == 0 and "time_constant" in out and "kg m^2" in out


def test_params_file_round_trip(tmp_path):
    import pamjoint as pj

    path = tmp_path / "rig.toml"
    pj.Joint.paper().replace(beta=0.02).to_toml(path)
    code, out, _ = run("cycle", *PAPER, "--params", str(path), "--json")
    assert code == 0
    direct = pj.find_limit_cycle(pj.Pulse(1.5e5, 4e4, 0.1), joint=pj.Joint(beta=0.02))
    assert json.loads(out)["amplitude_deg"] == pytest.approx(direct.amplitude_deg, abs=1e-9)


@pytest.mark.parametrize(
    "args, needle",
    [
        (
            ["cycle", "--p-nominal", "-1e5", "--delta-p", "4e4", "--width", "0.1"],
            "p_nominal must be > 0 Pa, got -100000.0",
        ),
        (
            ["cycle", "--p-nominal", "1.5e5", "--delta-p", "0", "--width", "0.1"],
            "delta_p must be > 0 Pa, got 0.0",
        ),
        (
            ["cycle", "--p-nominal", "nan", "--delta-p", "4e4", "--width", "0.1"],
            "p_nominal must be > 0 Pa, got nan",
        ),
        (
            ["cycle", "--p-nominal", "inf", "--delta-p", "4e4", "--width", "0.1"],
            "p_nominal must be > 0 Pa, got inf",
        ),
        (
            ["cycle", "--p-nominal", "3e5", "--delta-p", "1e5", "--width", "0.1"],
            "p_nominal + delta_p must be <= p_max = 350000 Pa, got 400000 Pa",
        ),
        (["cycle", *PAPER[:4], "--width", "0"], "width must be > 0 s, got 0.0"),
        (["cycle", *PAPER[:4], "--width", "0.5"], "width must be > 0 s and <= half the natural"),
        (["cycle", *PAPER, "--set", "betta=0.1"], "unknown Joint parameter 'betta'"),
        (["cycle", *PAPER, "--set", "beta=-1"], "beta must be >= 0, got -1.0"),
        (["cycle", *PAPER, "--set", "beta"], "--set takes NAME=VALUE"),
        (["cycle", *PAPER, "--set", "beta=abc"], "--set beta must be a number"),
        (["cycle", *PAPER, "--params", "/nonexistent.toml"], "does not exist"),
        (
            ["cycle", "--p-nominal", "1.5x", "--delta-p", "4e4", "--width", "0.1"],
            "p_nominal must be a number in Pa or with a unit",
        ),
        (["cycle", "--p-nominal", "1.5e5"], "Missing option '--delta-p'"),
        (["simulate", *PAPER, "--duration", "-2"], "duration must be > 0 s"),
        (["simulate", *PAPER, "--push", "x"], "--push takes TIME:DOMEGA"),
        (["nonsense"], "No such command"),
    ],
)
def test_bad_input_one_line_exit_2(args, needle):
    code, out, err = run(*args)
    assert code == 2, (out, err)
    assert needle in err
    assert len(err.strip().splitlines()) == 1
    assert "Traceback" not in err + out


def test_misspelled_toml_key(tmp_path):
    path = tmp_path / "rig.toml"
    path.write_text("mass = 0.3\nintertia = 0.03\n")
    code, _, err = run("cycle", *PAPER, "--params", str(path))
    assert code == 2
    assert "unknown key 'intertia' (did you mean 'inertia'?)" in err
    assert len(err.strip().splitlines()) == 1


def test_no_limit_cycle_is_reported():
    code, out, err = run("cycle", *PAPER, "--set", "beta=2")
    assert code == 1
    assert "no limit cycle" in err and "swing dies out" in err
    code, out, err = run("cycle", *PAPER, "--set", "beta=2", "--json")
    assert code == 1 and json.loads(out)["status"] == "dies-out"


def test_simulate_outputs(tmp_path):
    csv, png = tmp_path / "run.csv", tmp_path / "run.png"
    code, out, _ = run(
        "simulate",
        *PAPER,
        "--duration",
        "3",
        "--theta0",
        "8deg",
        "--push",
        "1.5:0.2",
        "--csv",
        str(csv),
        "--plot",
        str(png),
        "--json",
    )
    assert code == 0
    d = json.loads(out)
    assert d["peaks_deg"][0] == pytest.approx(8.0)
    assert len(d["trigger_times_s"]) == 4
    assert csv.read_text().startswith("time_s,theta_rad")
    assert png.stat().st_size > 10_000


def test_python_dash_m_and_entry_point():
    res = subprocess.run(
        [sys.executable, "-m", "pamjoint", "cycle", *PAPER, "--width", "x"],
        capture_output=True,
        text=True,
    )
    assert res.returncode == 2
    assert res.stderr.count("\n") == 1 and "Traceback" not in res.stderr
