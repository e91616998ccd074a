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
    assert len(table.attrs.pop("data_sha256")) == 64  # the file's checksum of its data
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
    for name in pj.joint.TABLE_I:
        assert float(t1[name]["value"]) == getattr(pj.Joint(), name)
        assert t1[name]["description"] == pj.joint.FIELDS[name].description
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
    with pytest.raises(ParameterError, match="log .* exists and was not written by pamjoint"):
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
