"""The command line: its outputs, units for every quantity, and one error contract (exit 2
and one line for bad input, exit 1 and one line for no answer, never a traceback)."""

import json
import math
import subprocess
import sys

import pytest
from click.testing import CliRunner
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import pamjoint as pj
from pamjoint.cli import main

from .conftest import CYCLE_JSON_KEYS

PAPER = ["--p-nominal", "1.5e5", "--delta-p", "0.4e5", "--width", "0.1"]


def run(*args):
    """(exit code, stdout, stderr); bad input (exit 2) must be refused before any call
    into the kernels: on an empty cache, that is before any compile notice."""
    from pamjoint._numerics.tiers import kernel_calls

    before = kernel_calls()
    res = CliRunner().invoke(main, list(args))
    if res.exit_code == 2:
        assert kernel_calls() == before, f"{args}: refused after the work started"
    return res.exit_code, res.stdout, res.stderr


def test_cycle_json_keys_and_values(paper_cycle):
    code, out, _ = run("cycle", *PAPER, "--json")
    assert code == 0
    d = json.loads(out)
    assert set(CYCLE_JSON_KEYS) <= set(d)
    assert d["amplitude_deg"] == pytest.approx(paper_cycle.amplitude_deg, abs=1e-9)
    assert d["multiplier"] == pytest.approx(paper_cycle.multiplier, abs=1e-9)
    assert d["status"] == "ok" and d["in_working_area"] is True


@pytest.mark.parametrize(
    "args",
    [
        ["--p-nominal", "1.5bar", "--delta-p", "40kPa", "--width", "100ms"],
        ["--p-nominal", "150 kPa", "--delta-p", "0.04 MPa", "--width", "0.1 s"],
        [*PAPER, "--set", "radius=18mm"],
        [*PAPER, "--set", "com_distance=27.3cm", "--set", "mass=309g"],
        [*PAPER, "--set", "gas_temperature=19.85degC"],
    ],
)
def test_units_are_accepted_everywhere(args, paper_cycle):
    code, out, err = run("cycle", *args, "--json")
    assert code == 0, err
    assert json.loads(out)["amplitude_deg"] == pytest.approx(paper_cycle.amplitude_deg, abs=1e-6)


def test_units_for_angles_rates_and_times(tmp_path):
    code, out, err = run(
        "simulate",
        *PAPER,
        "--duration",
        "3000ms",
        "--theta0",
        "8deg",
        "--omega0",
        "0deg/s",
        "--push",
        "1.5s:0.2rad/s",
        "--json",
    )
    assert code == 0, err
    d = json.loads(out)
    assert d["peaks_deg"][0] == pytest.approx(8.0) and d["duration_s"] == 3.0
    same = run(
        "simulate",
        *PAPER,
        "--duration",
        "3",
        "--theta0",
        str(math.radians(8)),
        "--push",
        "1.5:0.2",
        "--json",
    )[1]
    assert json.loads(same)["peaks_deg"] == pytest.approx(d["peaks_deg"], abs=1e-9)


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
    path = tmp_path / "rig.toml"
    pj.Joint.paper().replace(beta=0.02).to_toml(path)
    code, out, _ = run("cycle", *PAPER, "--params", str(path), "--json")
    assert code == 0
    direct = pj.find_limit_cycle(pj.Pulse(1.5e5, 4e4, 0.1), joint=pj.Joint(beta=0.02))
    assert json.loads(out)["amplitude_deg"] == pytest.approx(direct.amplitude_deg, abs=1e-9)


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
    assert csv.read_text().splitlines()[1].startswith("time_s,theta_rad")
    assert png.stat().st_size > 10_000
    # written by pamjoint: a rerun may replace both
    assert run("simulate", *PAPER, "--duration", "1", "--csv", str(csv), "--plot", str(png))[0] == 0


def test_simulate_animation(tmp_path):
    """--animate writes the run's animation and names it (text and JSON); a file pamjoint
    did not write is refused before the run."""
    gif = tmp_path / "swing.gif"
    code, out, err = run("simulate", *PAPER, "--duration", "1", "--animate", str(gif))
    assert code == 0 and f"wrote animation to {gif}" in out and "writing" in err
    assert gif.read_bytes().startswith(b"GIF")
    code, out, _ = run("simulate", *PAPER, "--duration", "1", "--animate", str(gif), "--json")
    assert code == 0 and json.loads(out)["animation"] == str(gif)
    photo = tmp_path / "holiday.gif"
    photo.write_bytes(b"GIF89a someone else's")
    code, _, err = run("simulate", *PAPER, "--duration", "1", "--animate", str(photo))
    assert code == 2 and "was not written by pamjoint" in err
    assert photo.read_bytes() == b"GIF89a someone else's"


def test_control_animation(tmp_path):
    gif = tmp_path / "push.gif"
    args = ("control", *PAPER, "--push", "0.3", "--cycles", "3", "--animate", str(gif))
    code, out, _ = run(*args, "--json")
    assert code == 0 and json.loads(out)["animation"] == str(gif)
    assert gif.read_bytes().startswith(b"GIF")
    code, _, err = run(*args[:-1], str(tmp_path / "push.avi"))
    assert code == 2 and "--animate must end in .gif or .mp4" in err


def test_outputs_pamjoint_did_not_write_are_kept(tmp_path):
    mine = tmp_path / "notes.csv"
    mine.write_text("my data\n")
    code, _, err = run("simulate", *PAPER, "--duration", "1", "--csv", str(mine))
    assert code == 2 and "was not written by pamjoint" in err and mine.read_text() == "my data\n"
    assert run("simulate", *PAPER, "--duration", "1", "--csv", str(mine), "--overwrite")[0] == 0
    img = tmp_path / "photo.png"
    img.write_bytes(b"\x89PNG not ours")
    code, _, err = run("simulate", *PAPER, "--duration", "1", "--plot", str(img))
    assert code == 2 and img.read_bytes() == b"\x89PNG not ours"


def test_python_dash_m_and_broken_pipe():
    res = subprocess.run(
        [sys.executable, "-m", "pamjoint", "cycle", *PAPER[:4], "--width", "x"],
        capture_output=True,
        text=True,
    )
    assert res.returncode == 2
    assert res.stderr.count("\n") == 1 and "Traceback" not in res.stderr
    res = subprocess.run(
        f"{sys.executable} -m pamjoint simulate {' '.join(PAPER)} --duration 60 | head -n 2",
        shell=True,
        capture_output=True,
        text=True,
    )
    assert res.stdout.count("\n") == 2
    # the pipe's end is quiet: on stderr at most the compile notice and the run's
    # progress lines (on an empty cache the run is interpreted, and long enough for them)
    said = res.stderr.splitlines()
    assert all(line.startswith(("pamjoint: ", "simulate: ")) for line in said), said


def test_help_summaries_are_whole():
    code, out, _ = run("--help")
    assert code == 0
    for line in out.splitlines():
        if line.startswith("  ") and not line.startswith("   "):
            assert not line.rstrip().endswith("..."), line


# --- the error contract ---------------------------------------------------------------------
BAD = [
    (
        ["cycle", "--p-nominal", "-1e5", "--delta-p", "4e4", "--width", "0.1"],
        "p_nominal must be > 0 Pa and <= 1e+08 Pa, got -100000.0",
    ),
    (["cycle", "--p-nominal", "nan", "--delta-p", "4e4", "--width", "0.1"], "got nan"),
    (
        ["cycle", "--p-nominal", "1_0", "--delta-p", "4e4", "--width", "0.1"],
        "--p-nominal must be a number in Pa or with a unit",
    ),
    (["cycle", "--p-nominal", "1.5x", "--delta-p", "4e4", "--width", "0.1"], "unknown unit 'x'"),
    (
        ["cycle", "--p-nominal", "3s", "--delta-p", "4e4", "--width", "0.1"],
        "--p-nominal must be in Pa or a unit of the same kind",
    ),
    (
        ["cycle", "--p-nominal", "1.5", "--delta-p", "4e4", "--width", "0.1"],
        "--p-nominal: 1.5 alone is 1.5 Pa; did you mean 1.5bar or 1.5kPa? A pressure "
        "without a unit must be >= 1000 Pa (write 1.5Pa to mean pascals), got '1.5'",
    ),
    (["cycle", *PAPER[:4], "--width", "10kPa"], "--width must be in s or a unit of the same"),
    (["cycle", *PAPER, "--set", "p_max=6"], "--set p_max: 6 alone is 6 Pa; did you mean 6bar"),
    (
        ["continue", *PAPER, "--parameter", "delta_p", "--to", "250ms"],
        "--to must be in Pa or a unit of the same kind, got '250ms'",
    ),
    (["rig", "simulate", *PAPER, "--sample-rate", "1kPa"], "--sample-rate must be in Hz"),
    (["rig", "simulate", *PAPER, "--gyro-noise", "3bar"], "--gyro-noise must be in rad/s"),
    (["control", *PAPER, "--push", "0.1", "--gain", "2deg"], "--gain must be in s/rad"),
    (
        ["cycle", "--p-nominal", "3e5", "--delta-p", "1e5", "--width", "0.1"],
        "p_nominal + delta_p must be <= p_max = 350000 Pa, got 400000 Pa",
    ),
    (["cycle", *PAPER[:4], "--width", "0.5"], "width must be > 0 s and <= half the natural"),
    (["cycle", *PAPER, "--set", "betta=0.1"], "unknown Joint parameter 'betta'"),
    (["cycle", *PAPER, "--set", "beta=-1"], "beta must be >= 0 and <= 100, got -1.0"),
    (["cycle", *PAPER, "--set", "beta"], "--set takes NAME=VALUE"),
    (["cycle", *PAPER, "--set", "beta=abc"], "--set beta must be a number"),
    (["cycle", *PAPER, "--set", "beta=0.1", "--set", "beta=0.2"], "--set beta is given twice"),
    (["cycle", *PAPER, "--set", "turns=1e-300"], "turns must be > 0.01 and <= 1000"),
    (["cycle", *PAPER, "--set", "inertia=1e300"], "inertia must be > 1e-08 kg m^2"),
    (["cycle", *PAPER, "--set", "hose_resistance=1e-300"], "hose_resistance must be > 1000"),
    (["cycle", *PAPER, "--set", "radius=2"], "radius must be > 0.0001 m and <= 1 m, got 2.0"),
    (["cycle", *PAPER, "--set", "valve=magic"], "valve must be one of rc, iso6358"),
    (["cycle", *PAPER, "--params", "/nonexistent.toml"], "does not exist"),
    (["cycle", "--p-nominal", "1.5e5"], "Missing option '--delta-p'"),
    (["simulate", *PAPER, "--duration", "-2"], "duration must be > 0 s"),
    (["simulate", *PAPER, "--duration", "1e300"], "duration must be > 0 s and <= 1e+07 s"),
    (["simulate", *PAPER, "--push", "x"], "--push takes TIME:DOMEGA"),
    (["simulate", *PAPER, "--push", "1:1e10"], "Impulse.delta_omega must be"),
    (["simulate", *PAPER, "--omega0", "1e10"], "omega0 must be"),
    (["simulate", *PAPER, "--plot", "x.xyz"], "--plot must end in one of .png"),
    (["simulate", *PAPER, "--animate", "x.avi"], "--animate must end in .gif or .mp4"),
    (["control", *PAPER, "--push", "0.1", "--push-time", "1e300"], "push_time must be"),
    (["control", *PAPER, "--push", "0.1", "--seed", "-1"], "Invalid value for '--seed'"),
    (["control", *PAPER, "--push", "0.1", "--noise", "-1"], "noise must be >= 0 rad"),
    (["control", *PAPER, "--push", "0.1", "--noise", "nan"], "noise must be >= 0 rad"),
    (
        ["atlas", "--p-nominal", "1e5:3e5:100000", "--delta-p", "2e4:1e5:100000", "--width", "0.1"],
        "the atlas must have at most",
    ),
    (
        [
            "atlas",
            "--p-nominal",
            "1e5:3e5:5",
            "--delta-p",
            "4e4",
            "--width",
            "0.1",
            "--axis",
            "beta=0.02:0.03:2",
            "--axis",
            "beta=0.04:0.05:2",
        ],
        "--axis beta is given twice",
    ),
    (
        ["atlas", "--p-nominal", "3e5:1e5:5", "--delta-p", "4e4", "--width", "0.1"],
        "strictly increasing",
    ),
    (["nonsense"], "No such command"),
    (
        ["envelope", "--width", "0.1", "--at", "nan"],
        "--at must be > 0 Pa and <= 350000 Pa, got nan",
    ),
    (["walk", "--steps", "5", "--push", "1000:0.01"], "push step must be an integer from 0 to 4"),
    (["compile", "walker"], "'walker' is not one of 'joint', 'simplest'"),
    # one rule for a bare number: the option's documented unit in every command (an angle:
    # rad), refused naming the option and the value as typed; no unit of another kind
    (
        ["inverse", "--amplitude", "10", "--period", "0.75", "--width", "0.1"],
        "--amplitude must be > 0 and <= 180 deg (pi rad), got '10' (a plain number is in rad",
    ),
    (["design", "--amplitude", "10"], "--amplitude must be > 0 and <= 180 deg (pi rad), got '10'"),
    (
        ["inverse", "--amplitude", "10%", "--period", "0.75", "--width", "0.1"],
        "--amplitude must be in rad or a unit of the same kind, got '10%'",
    ),
    (["design", "--amplitude", "10%"], "--amplitude must be in rad or a unit of the same kind"),
    (["simulate", *PAPER, "--theta0", "5%"], "--theta0 must be in rad or a unit of the same kind"),
    (["control", *PAPER, "--push", "3%"], "--push must be in rad/s or a unit of the same kind"),
]


@pytest.mark.parametrize(
    "args, needle", BAD, ids=lambda a: " ".join(a) if isinstance(a, list) else ""
)
def test_bad_input_is_one_line_exit_2(args, needle):
    code, out, err = run(*args)
    assert code == 2, (out, err)
    assert needle in err, err
    assert len(err.strip().splitlines()) == 1
    assert "Traceback" not in err + out


def test_bad_measurement_files_are_one_line(tmp_path):
    f = tmp_path / "run.csv"
    f.write_text(
        "time_s,theta_rad\n" + "".join(f"{0.01 * k},{0.1}\n" for k in range(30)) + "0.5,4.0\n"
    )
    code, _, err = run("compare", str(f), *PAPER)
    assert (
        code == 2
        and "line 32, column theta_rad: must be >= -3.14159 and <= 3.14159, got 4.0" in err
    )
    f.write_text("time_s,theta_rad\n" + "".join(f"{0.01 * k},1e300\n" for k in range(30)))
    code, _, err = run("compare", str(f), *PAPER)
    assert code == 2 and "line 2, column theta_rad" in err and len(err.splitlines()) == 1


# the fuzz test: any option values, never a traceback, at most one line on stderr for bad input
_VALUE = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.integers(-(10**12), 10**12).map(str),
    st.sampled_from(
        [
            "",
            "x",
            "1_0",
            "0x10",
            "1e5Pa",
            "3 bar",
            "10deg",
            "-0",
            "1e-320",
            "True",
            "1:2",
            "1:2:0",
            "a,b",
            "=",
            "150kPa",
            "0.1s",
            "nan deg",
        ]
    ),
)
_COMMANDS = {
    "cycle": ["--p-nominal", "--delta-p", "--width", "--guess"],
    "simulate": [
        "--p-nominal",
        "--delta-p",
        "--width",
        "--duration",
        "--theta0",
        "--omega0",
        "--push",
        "--max-samples",
    ],
    "control": [
        "--p-nominal",
        "--delta-p",
        "--width",
        "--push",
        "--push-time",
        "--noise",
        "--seed",
        "--cycles",
        "--gain",
    ],
    "inverse": ["--amplitude", "--period", "--width", "--around"],
    "params": ["--p-nominal"],
    "walk": ["--walker", "--slope", "--p-nominal", "--delta-p", "--width", "--walker-set"],
    "atlas": ["--p-nominal", "--delta-p", "--width", "--walker", "--axis", "--walker-set"],
}
_OPTION_VALUES = {  # options whose values are mostly words: those, or any value
    "--walker": st.sampled_from(["simplest", "pneumatic"]) | _VALUE,
    "--walker-set": st.sampled_from(["hip_mass=12kg", "slope=0.5deg", "leg_length=-1"])
    | _VALUE.map(lambda v: f"hip_damping={v}"),
    "--axis": st.sampled_from(["slope=0.004:0.01:2", "beta=0.02,0.03", "hip_mass=8kg,10kg"])
    | _VALUE.map(lambda v: f"slope={v}"),
}


@st.composite
def _invocation(draw):
    cmd = draw(st.sampled_from(sorted(_COMMANDS)))
    base = {
        "--p-nominal": "1.5e5",
        "--delta-p": "4e4",
        "--width": "0.1",
        "--push": "0.1",
        "--amplitude": "10deg",
        "--period": "0.75",
        "--duration": "1",
        "--cycles": "2",
    }
    args = dict((k, v) for k, v in base.items() if k in _COMMANDS[cmd])
    for opt in draw(st.lists(st.sampled_from(_COMMANDS[cmd]), max_size=2, unique=True)):
        args[opt] = draw(_OPTION_VALUES.get(opt, _VALUE))
    if draw(st.booleans()):
        name = draw(st.sampled_from(["beta", "radius", "turns", "valve", "inertia", "bogus"]))
        args["--set"] = f"{name}={draw(_VALUE)}"
    out = [cmd]
    for k, v in args.items():
        out += [k, v]
    return out


@settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(_invocation())
def test_fuzz_the_command_line(args):
    code, out, err = run(*args)
    assert code in (0, 1, 2), (args, code, err)
    assert "Traceback" not in out + err and "internal error" not in err, (args, err)
    if code != 0:
        assert len(err.strip().splitlines()) <= 1, (args, err)


@pytest.mark.parametrize("method", ["exact", "linear"])
def test_inverse_where_the_cycle_does_not_move_with_the_settings(method):
    """A width so short (1e-320 s) that the pulse does nothing: found by the fuzzer as an
    internal error (a singular gradient of (Theta_F, T_F) by (P_N, dP)); every setting's
    swing is below the integrator's resolution, so: no answer, in one line."""
    code, _, err = run("inverse", "--width", "1e-320", "--amplitude", "10deg", "--period",
                       "0.75", "--method", method)  # fmt: skip
    assert code == 1 and len(err.strip().splitlines()) == 1 and "internal error" not in err
    expected = "has a cycle in the working area" if method == "exact" else "below-resolution"
    assert expected in err


def test_a_push_that_ends_the_swing_is_an_outcome_not_an_error():
    code, _, err = run("control", *PAPER, "--push", "15.0", "--cycles", "2")
    assert code == 1 and "ends the swing" in err and "overstretched" in err
    assert "internal error" not in err


def test_cycle_animation(tmp_path):
    gif = tmp_path / "cycle.gif"
    code, out, _ = run("cycle", *PAPER, "--animate", str(gif), "--json")
    assert code == 0 and json.loads(out)["animation"] == str(gif)
    assert gif.read_bytes().startswith(b"GIF")
    code, _, err = run("cycle", *PAPER, "--animate", str(tmp_path / "c.avi"))
    assert code == 2 and "--animate must end in .gif or .mp4" in err


# --- every option checked before any work (on an empty cache: before any notice) -----------
_BASES = {  # valid arguments of each command, to which one option's bad value is added
    "cycle": PAPER,
    "simulate": PAPER,
    "control": [*PAPER, "--push", "0.1"],
    "inverse": ["--amplitude", "10deg", "--period", "0.75s", "--width", "0.1"],
    "params": [],
    "walk": [],
    "atlas": ["--p-nominal", "1e5:3e5:3", "--delta-p", "4e4", "--width", "0.1"],
    "design": ["--amplitude", "10deg"],
    "continue": [*PAPER, "--parameter", "delta_p", "--to", "6e4"],
    "envelope": ["--width", "0.1"],
    "robustness": PAPER,
    "rig simulate": PAPER,
    "rig run": [*PAPER, "--port", "loop://"],
    "fit-damping": ["{swing}", "--p-nominal", "1.5e5"],
    "fit-muscle": ["{stretch}"],
    "compare": ["{run}", *PAPER],
}
_BAD_VALUES = ["nan", "-1e300", "1e300", "abc", "-1", "0", "1e-320", "/proc/x.png", "1:2:0"]


def _options(command):
    import click

    cmd = main
    for word in command.split():
        cmd = cmd.commands[word]
    return [
        max(p.opts, key=len)
        for p in cmd.params
        if isinstance(p, click.Option) and not p.is_flag and p.name not in ("params_file",)
    ]


def _until_work(args):
    """The command's result if it ends before its first call into the kernels; None if
    the work started (stopped there)."""
    from pamjoint._numerics.tiers import WorkStarted, stop_at_work

    try:
        with stop_at_work():
            res = CliRunner().invoke(main, args)
    except WorkStarted:
        return None
    return None if isinstance(res.exception, WorkStarted) else res


@pytest.mark.parametrize("command", sorted(_BASES))
def test_every_option_is_checked_before_any_work(command, tmp_path, monkeypatch):
    """Each option of each command, given each of a set of bad values: either refused in
    one line (exit 2) before the first call into the kernels, or taken (the work starts:
    stopped there; or, work without the kernels, done). Never a second line, a notice, a
    traceback or an answer of exit 1 before the work."""
    monkeypatch.chdir(tmp_path)  # "nan" is a file name too
    files = {
        "swing": pj.synthetic.free_swing(seed=1, path=tmp_path / "swing.csv"),
        "stretch": pj.synthetic.stretch_test(seed=1, path=tmp_path / "stretch.csv"),
        "run": pj.synthetic.pulsed_run(pj.Pulse(1.5e5, 4e4, 0.1), seed=1, path=tmp_path / "r.csv"),
    }
    base = [a.format(**{k: tmp_path / f"{k if k != 'run' else 'r'}.csv" for k in files})
            for a in _BASES[command]]  # fmt: skip
    for opt in _options(command):
        for value in _BAD_VALUES:
            args = [*command.split(), *base, opt, value]
            res = _until_work(args)
            if res is None or res.exit_code == 0:
                continue  # taken: the work started (here, stopped at once), or done
            err = res.stderr
            assert res.exit_code == 2, (args, res.exit_code, err, res.exception)
            assert len(err.strip().splitlines()) == 1 and "Traceback" not in err, (args, err)


_LATE = {
    "rig run": ["rig", "run", *PAPER, "--port", "loop://"],
    "design": ["design", *_BASES["design"]],
}
_IN_RANGE = "must be > 0 s and <= 60 s, got"
_POINTS = "pareto_points must be an integer from 3 to 40, got"


@pytest.mark.parametrize(
    "command, extra, needle",
    [
        ("rig run", ["--dead-time", "5"], "dead_time must be >= 0 s and <= 1 s, got 5.0"),
        ("rig run", ["--reply-timeout", "0"], f"reply_timeout {_IN_RANGE} 0.0"),
        ("rig run", ["--reply-timeout", "2min"], f"reply_timeout {_IN_RANGE} 120.0"),
        ("rig run", ["--duration", "1e300"], "duration must be > 0 s and <= 1e+07 s, got 1e+300"),
        ("design", ["--workers", "0"], "workers must be an integer >= 1, got 0"),
        ("design", ["--pareto-points", "-1"], f"{_POINTS} -1"),
        ("design", ["--pareto", "multiplier", "--pareto-points", "100"], f"{_POINTS} 100"),
    ],
    ids=lambda v: " ".join(v) if isinstance(v, list) else None,
)
def test_options_used_late_or_not_at_all_are_refused_before_the_work(command, extra, needle):
    """Values the every-option test above sees taken (the work started first, so it stops
    there): a rig session's own settings, refused once the cycle was computed (the
    duration once the device was configured), and the design's workers and front points,
    refused after the design or not at all. Each is refused before any call into the
    kernels, in one line."""
    args = [*_LATE[command], *extra]
    res = _until_work(args)
    assert res is not None, f"{args}: the work started before the refusal"
    assert res.exit_code == 2 and res.stderr.strip() == f"pamjoint: error: {needle}"


_QUICK = {  # arguments that keep each command's work short, for the full runs below
    "simulate": ["--duration", "0.5"],
    "control": ["--cycles", "2"],
    "rig simulate": ["--duration", "1"],
    "continue": ["--max-points", "3"],
    "atlas": ["--workers", "1"],
    "design": ["--quiet"],
}


@pytest.mark.slow  # rig run's work needs a device: its own settings are checked above
@pytest.mark.parametrize("command", sorted(set(_BASES) - {"rig run"}))
def test_no_option_is_refused_after_the_work_started(command, tmp_path, monkeypatch):
    """Each bad value that passes the checks before the work (above) run to its end: if it
    is refused after all (exit 2), no call into the kernels came before the refusal."""
    from pamjoint._numerics.tiers import kernel_calls

    monkeypatch.chdir(tmp_path)
    for name in ("swing", "stretch"):
        getattr(pj.synthetic, {"swing": "free_swing", "stretch": "stretch_test"}[name])(
            seed=1, path=tmp_path / f"{name}.csv"
        )
    pj.synthetic.pulsed_run(pj.Pulse(1.5e5, 4e4, 0.1), seed=1, path=tmp_path / "r.csv")
    base = [a.format(swing="swing.csv", stretch="stretch.csv", run="r.csv")
            for a in _BASES[command]]  # fmt: skip
    quick = _QUICK.get(command, [])
    late = []
    for opt in _options(command):
        for value in _BAD_VALUES:
            args = [*command.split(), *base, *quick, opt, value]
            if _until_work(args) is not None:
                continue  # refused or done before the work: the test above
            before = kernel_calls()
            res = CliRunner().invoke(main, args)
            if res.exit_code == 2 and kernel_calls() > before:
                late.append((args, res.stderr.strip()))
    assert not late, late


def test_an_option_takes_one_unit_in_every_command():
    """A bare number is the documented unit of its option ([unit] in its help), the same in
    every command that has the option (--noise is three quantities: dP's in robustness,
    the measured peak's in control, NAME=STD in design)."""
    import collections
    import re

    import click

    units = collections.defaultdict(set)

    def walk(group):
        for cmd in group.commands.values():
            if isinstance(cmd, click.Group):
                walk(cmd)
                continue
            for p in cmd.params:
                m = re.search(r"\[([^\]]+)\]", (getattr(p, "help", None) or ""))
                if isinstance(p, click.Option) and m and "default" not in m.group(1):
                    units[max(p.opts, key=len)].add(m.group(1))

    walk(main)
    mixed = {opt: u for opt, u in units.items() if len(u) > 1 and opt != "--noise"}
    assert not mixed and units["--amplitude"] == {"rad"}, mixed
