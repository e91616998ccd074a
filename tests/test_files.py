"""What one command writes, every command that takes that kind of file reads."""

import json

import numpy as np
import pytest
import xarray as xr
from click.testing import CliRunner

import pamjoint as pj
from pamjoint.cli import main

PULSE = pj.Pulse(1.5e5, 0.4e5, 0.1)
PULSE_ARGS = ["--p-nominal", "1.5e5", "--delta-p", "4e4", "--width", "0.1"]


def cli(*args):
    res = CliRunner().invoke(main, [str(a) for a in args])
    assert res.exit_code == 0, res.stderr
    return res.stdout


def test_simulated_run_is_a_pulsed_run_for_compare(tmp_path):
    """`simulate --csv` (also with a push, which repeats a time) -> `compare`."""
    run = tmp_path / "run.csv"
    cli(
        "simulate",
        *PULSE_ARGS,
        "--duration",
        "6",
        "--theta0",
        "8deg",
        "--push",
        "3:0.2",
        "--csv",
        run,
    )
    d = json.loads(cli("compare", run, *PULSE_ARGS, "--json"))
    assert d["unpaired_peaks"] == {"measured": 0, "model": 0}
    assert d["worst_peak_error_deg"] > 0.1  # the model does not know about the push
    plain = tmp_path / "plain.csv"
    cli("simulate", *PULSE_ARGS, "--duration", "6", "--theta0", "8deg", "--csv", plain)
    d = json.loads(cli("compare", plain, *PULSE_ARGS, "--json"))
    assert d["worst_peak_error_deg"] < 2e-3  # itself: what peaks fitted to samples allow
    trajectory_csv = pj.simulate(PULSE, 4.0, theta0=0.15)
    trajectory_csv.to_csv(tmp_path / "py.csv")
    assert pj.compare(tmp_path / "py.csv", PULSE).to_dict()["worst_peak_error_deg"] < 2e-3


def test_synthetic_files_feed_the_fits(tmp_path):
    """synthetic.* files -> fit-damping, fit-muscle, compare; their TOML -> --params."""
    swing, stretch, run = tmp_path / "swing.csv", tmp_path / "stretch.csv", tmp_path / "run.csv"
    pj.synthetic.free_swing(seed=1, path=swing)
    pj.synthetic.stretch_test(seed=1, path=stretch)
    pj.synthetic.pulsed_run(PULSE, seed=1, path=run)
    rig = tmp_path / "rig.toml"
    cli("fit-damping", swing, "--p-nominal", "1.5e5", "-o", rig)
    cli("fit-muscle", stretch, "--params", rig, "-o", rig)  # adds b and n to the fitted beta
    joint = pj.Joint.from_toml(rig)
    assert joint.beta != pj.Joint().beta or joint.turns != pj.Joint().turns
    d = json.loads(cli("compare", run, *PULSE_ARGS, "--params", rig, "--json"))
    assert d["worst_peak_error_deg"] < 0.5
    json.loads(cli("cycle", *PULSE_ARGS, "--params", rig, "--json"))


def test_joint_toml_round_trip(tmp_path):
    j = pj.Joint(beta=0.02, valve="iso6358", volume_model="geometric", dead_volume=1e-6)
    j.to_toml(tmp_path / "j.toml")
    assert pj.Joint.from_toml(tmp_path / "j.toml") == j
    out = json.loads(cli("params", "--params", tmp_path / "j.toml", "--json"))
    assert out["joint"] == j.to_dict()


def test_atlas_store_feeds_the_scheduled_controller_and_plots(tmp_path):
    """`atlas -o` -> read back by `atlas`, opened by xarray, used by the scheduled
    controller; `reproduce`'s atlas.nc likewise."""
    nc = tmp_path / "a.nc"
    cli(
        "atlas",
        "--p-nominal",
        "1.2e5:2e5:5",
        "--delta-p",
        "3e4:6e4:4",
        "--width",
        "0.1",
        "-o",
        nc,
        "--quiet",
    )
    with xr.open_dataset(nc, engine="h5netcdf") as ds:
        table = ds.load()
    assert nc.read_bytes()[-96:-65] == b"\npamjoint atlas store 1 sha256="  # its checksum
    with xr.open_dataset(nc) as plain:  # xarray finds the format by itself
        xr.testing.assert_identical(plain.load(), table)
    ctl = pj.ScheduledPulseWidthController(table, 1.5e5, 4e4)
    assert ctl.gain == pytest.approx(pj.find_limit_cycle(PULSE).deadbeat_gain, rel=0.02)
    again = pj.atlas(np.linspace(1.2e5, 2e5, 5), np.linspace(3e4, 6e4, 4), 0.1, store=nc)
    xr.testing.assert_identical(again, table)
    pj.plotting.plot_atlas(table)


@pytest.mark.slow
def test_reproduction_files_are_read_back(tmp_path):
    out = tmp_path / "r"
    cli("reproduce", "-o", out)
    with xr.open_dataset(out / "atlas.nc", engine="h5netcdf") as ds:
        table = ds.load()
    pj.ScheduledPulseWidthController(table, 1.5e5, 4e4)
    rows = json.loads((out / "comparison.json").read_text())
    import csv

    with open(out / "comparison.csv", newline="") as fh:
        assert [r["key"] for r in csv.DictReader(fh)] == [r["key"] for r in rows]
    with open(out / "table1.csv", newline="") as fh:
        t1 = {r["name"]: r for r in csv.DictReader(fh)}
    for name in pj.model.joint.TABLE_I:
        assert float(t1[name]["value"]) == getattr(pj.Joint(), name)
        assert t1[name]["description"] == pj.model.joint.FIELDS[name].description
    cli("reproduce", "-o", out)  # its own folder: written again without asking


def test_python_writers_do_not_replace_a_users_file(tmp_path):
    """to_csv, to_toml, the synthetic records and the rig's logs refuse a file pamjoint
    did not write unless told, and rewrite their own."""
    from pamjoint.errors import ParameterError
    from pamjoint.rig import RigSession

    mine = tmp_path / "notes.txt"
    mine.write_text("a user's notes\n")
    pulse = pj.Pulse(1.5e5, 4e4, 0.1)
    traj = pj.simulate(pulse, 1.0)
    writers = [
        lambda **kw: traj.to_csv(mine, **kw),
        lambda **kw: pj.Joint().to_toml(mine, **kw),
        lambda **kw: pj.synthetic.free_swing(seed=1, path=mine, **kw),
    ]
    for write in writers:
        with pytest.raises(ParameterError, match="exists and was not written by pamjoint"):
            write()
        assert mine.read_text() == "a user's notes\n"
    with pytest.raises(ParameterError, match="log .* exists: a measurement is never replaced"):
        RigSession("/dev/nonexistent", pj.find_limit_cycle(pulse), log=mine)
    run = tmp_path / "run.csv"
    traj.to_csv(run)
    traj.to_csv(run)  # its own file: rewritten
    traj.to_csv(mine, overwrite=True)
    assert mine.read_text().splitlines()[1].startswith("time_s,")
    # a user's record in the documented format (the same header) is the user's: refused
    record = tmp_path / "myrecord.csv"
    record.write_text("time_s,theta_rad\n0,0.1\n0.01,0.09\n")
    with pytest.raises(ParameterError, match="myrecord.csv' exists and was not written"):
        traj.to_csv(record)
    res = CliRunner().invoke(main, ["simulate", *PULSE_ARGS, "--duration", "1", "--csv",
                                    str(record)])  # fmt: skip
    assert res.exit_code == 2 and "was not written by pamjoint" in res.stderr
    assert record.read_text().startswith("time_s,theta_rad\n0,0.1")


# --- ownership is proved by what pamjoint wrote; measurements and folders are never lost --
def _invoke(*args):
    return CliRunner().invoke(main, [str(a) for a in args])


def test_a_file_that_merely_looks_like_pamjoints_is_the_users(tmp_path):
    """An SVG or PDF of the user's that carries the word "pamjoint", and a CSV with
    pamjoint's mark copied in: refused (one line, exit 2, before any work), untouched."""
    svg = tmp_path / "notes.svg"
    svg.write_text('<svg xmlns="http://www.w3.org/2000/svg"><!-- pamjoint notes --></svg>')
    pdf = tmp_path / "paper.pdf"
    pdf.write_bytes(b"%PDF-1.4 ... /Creator (pamjoint) ...")
    csv = tmp_path / "mine.csv"
    csv.write_text("# written by pamjoint 0.1.0: a copy\ntime_s,theta_rad\n0,0.1\n")
    run = ["simulate", *PULSE_ARGS, "--duration", "1"]
    for opt, path in (("--plot", svg), ("--plot", pdf), ("--csv", csv)):
        before = path.read_bytes()
        res = _invoke(*run, opt, path)
        assert res.exit_code == 2 and res.stderr.count("\n") == 1, res.stderr
        assert f"{opt} '{path}' exists and was not written by pamjoint" in res.stderr
        assert path.read_bytes() == before


def test_a_file_pamjoint_wrote_is_written_again_until_someone_edits_it(tmp_path):
    fig = tmp_path / "run.svg"
    run = ["simulate", *PULSE_ARGS, "--duration", "1", "--plot", fig]
    assert _invoke(*run).exit_code == 0
    assert _invoke(*run).exit_code == 0  # its own, unchanged: replaced without asking
    fig.write_text(fig.read_text().replace("</svg>", "<!-- my note --></svg>"))
    edited = fig.read_bytes()
    res = _invoke(*run)
    assert res.exit_code == 2 and "was changed since pamjoint wrote it" in res.stderr
    assert fig.read_bytes() == edited
    assert _invoke(*run, "--overwrite").exit_code == 0 and fig.read_bytes() != edited


def test_overwrite_never_removes_a_folder(tmp_path):
    """A folder given as an output file, with a user's file in it: refused even with
    --overwrite, and nothing in it is touched."""
    for opt, name in (("--csv", "out.csv"), ("--plot", "out.png")):
        folder = tmp_path / name
        folder.mkdir()
        (folder / "data.txt").write_text("keep")
        res = _invoke("simulate", *PULSE_ARGS, "--duration", "1", opt, folder, "--overwrite")
        assert res.exit_code == 2 and res.stderr.count("\n") == 1
        assert "never replaces a folder" in res.stderr or "is a directory" in res.stderr
        assert (folder / "data.txt").read_text() == "keep"


def test_a_rig_log_is_never_lost(tmp_path):
    """An existing log (a measurement, even one pamjoint wrote) is refused without
    --overwrite; with it, a session whose device never answers (a port that opens, a
    silent board) leaves the file as it was: the log is written beside it and moved in
    place only once something was recorded."""
    import os
    import tty

    log = tmp_path / "session.csv"
    pj.synthetic.free_swing(seed=1, path=log)  # a measurement pamjoint wrote
    before = log.read_bytes()
    master, slave = os.openpty()
    tty.setraw(slave)
    try:
        base = ["rig", "run", *PULSE_ARGS, "--port", os.ttyname(slave), "--log", log, "--quiet",
                "--reply-timeout", "0.2"]  # fmt: skip
        res = _invoke(*base)
        assert res.exit_code == 2 and "a measurement is never replaced unasked" in res.stderr
        res = _invoke(*base, "--overwrite")
        assert res.exit_code == 1 and "the link failed" in res.stderr
    finally:
        os.close(master)
        os.close(slave)
    assert log.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == [".pamjoint-written.json", "session.csv"]


def test_fit_damping_refuses_a_pulsed_run_unless_told_which_stretch_is_free(tmp_path):
    """A pulsed run (the valve's pulses in p_activation_pa) is no free swing: one line,
    exit 2. A record that swings free and then is pulsed fits on its free stretch."""
    run = tmp_path / "run.csv"
    pj.synthetic.pulsed_run(PULSE, seed=1, path=run)
    res = _invoke("fit-damping", run, "--p-nominal", "1.5e5")
    assert res.exit_code == 2 and res.stderr.count("\n") == 1
    assert "a pulsed run, not a free swing" in res.stderr and "--free-from" in res.stderr
    swing = pj.synthetic.free_swing(seed=1)
    t_free = swing["time_s"]
    pulsed = pj.synthetic.pulsed_run(PULSE, seed=1)
    cols = {
        "time_s": np.concatenate([t_free, t_free[-1] + 0.01 + pulsed["time_s"]]),
        "theta_rad": np.concatenate([swing["theta_rad"], pulsed["theta_rad"]]),
        "p_activation_pa": np.concatenate([np.full(t_free.size, 1.5e5), pulsed["p_activation_pa"]]),
    }
    both = tmp_path / "both.csv"
    pj.Measurement("free_swing", cols).to_csv(both)
    res = _invoke("fit-damping", both, "--p-nominal", "1.5e5")
    assert res.exit_code == 2 and "a pulsed run" in res.stderr
    d = json.loads(cli("fit-damping", both, "--p-nominal", "1.5e5", "--free-to",
                       f"{t_free[-1]}s", "--json"))  # fmt: skip
    assert d["beta"] == pytest.approx(pj.fit_damping(swing, 1.5e5).beta, rel=1e-9)
