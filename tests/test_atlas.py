"""The atlas: equal to find_limit_cycle and the scipy reference, statuses, Dask, resume."""

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
from click.testing import CliRunner

import pamjoint as pj
from pamjoint import status as S
from pamjoint.atlas import atlas as A
from pamjoint.cli import main
from pamjoint.errors import ParameterError

from .reference.joint_model import reference_cycle
from .spring_pendulum import SpringPendulum

SPRING = SpringPendulum()

PN = np.linspace(1e5, 3e5, 9)
DP = np.linspace(2e4, 1e5, 7)


@pytest.fixture(scope="module")
def small():
    return pj.atlas(PN, DP, 0.1)


def test_structure_and_metadata(small):
    ds = small
    assert ds.sizes == {"p_nominal": 9, "delta_p": 7}
    assert float(ds["width"]) == 0.1 and ds["width"].attrs["units"] == "s"
    assert ds["p_nominal"].attrs["units"] == "Pa" and ds["delta_p"].attrs["units"] == "Pa"
    for name in (
        "amplitude_deg",
        "period",
        "multiplier",
        "power_mW",
        "dmap_dwidth",
        "deadbeat_gain",
        "in_working_area",
        "status",
    ):
        assert name in ds
    assert ds["amplitude_deg"].attrs["units"] == "deg"
    assert ds.attrs["joint_beta"] == 0.026 and ds.attrs["pamjoint_version"] == pj.__version__
    assert "0: ok" in ds.attrs["status_meanings"]
    assert "invalid-setting" in ds.attrs["status_meanings"]


def test_equal_to_find_limit_cycle(small):
    """Each atlas point is the limit cycle find_limit_cycle gives (to Newton's tolerance)."""
    for pn in PN[::3]:
        for dp in DP[::2]:
            p = small.sel(p_nominal=pn, delta_p=dp)
            if pn + dp > 3.5e5:
                assert int(p.status) == S.INVALID and np.isnan(p.amplitude_deg)
                continue
            c = pj.find_limit_cycle(pj.Pulse(pn, dp, 0.1))
            assert int(p.status) == S.OK and bool(p.in_working_area)
            assert float(p.amplitude_deg) == pytest.approx(c.amplitude_deg, abs=1e-8)
            assert float(p.period) == pytest.approx(c.period, abs=1e-9)
            assert float(p.multiplier) == pytest.approx(c.multiplier, abs=1e-8)
            assert float(p.power_mW) == pytest.approx(c.power_mW, rel=1e-8)
            assert float(p.dmap_dwidth) == pytest.approx(c.dmap_dwidth, abs=1e-8)
            assert float(p.deadbeat_gain) == pytest.approx(c.deadbeat_gain, rel=1e-7)


@pytest.mark.parametrize("ij", [(0, 0), (2, 3), (4, 6), (6, 1), (8, 2)])
def test_against_scipy_reference(small, ij, joint):
    """The reproduction's tolerances: 1e-4 deg, 1e-6 s, multiplier 1e-5, power 0.1 %."""
    p = small.isel(p_nominal=ij[0], delta_p=ij[1])
    pulse = pj.Pulse(float(p.p_nominal), float(p.delta_p), 0.1)
    ref = reference_cycle(pulse, joint, guess=np.radians(float(p.amplitude_deg)) * 1.03)
    assert abs(float(p.amplitude_deg) - ref["amplitude_deg"]) < 1e-4
    assert abs(float(p.period) - ref["period"]) < 1e-6
    assert abs(float(p.multiplier) - ref["multiplier"]) < 1e-5
    assert abs(float(p.power_mW) / ref["power_mW"] - 1) < 1e-3


def test_statuses_and_nan(joint):
    """No cycle (overdamped), slack muscle and invalid settings each get their status."""
    ds = pj.atlas([1.5e5, 2e5], [0.4e5, 1e5, 1.8e5], 0.15, axes={"beta": [0.026, 2.0]})
    assert ds.sizes == {"beta": 2, "p_nominal": 2, "delta_p": 3}
    over = ds.sel(beta=2.0).drop_sel(p_nominal=2e5)  # overdamped: the swing dies out
    assert np.all(over.status == S.DIES_OUT) and np.all(np.isnan(over.amplitude_deg))
    assert int(ds.status.sel(beta=2.0, p_nominal=2e5, delta_p=1.8e5)) == S.INVALID
    slack = ds.sel(beta=0.026, p_nominal=2e5, delta_p=1e5)
    assert int(slack.status) == S.SLACK and not bool(slack.in_working_area)
    assert float(slack.amplitude_deg) > np.degrees(joint.slack_angle)  # value kept, flagged
    assert int(ds.status.sel(beta=0.026, p_nominal=2e5, delta_p=1.8e5)) == S.INVALID
    assert int(ds.status.sel(beta=0.026, p_nominal=1.5e5, delta_p=0.4e5)) == S.OK


def test_width_beyond_half_period_is_outside_working_area(joint):
    """A width allowed on input (<= pi/omega_B) but beyond T_F/2 is computed but flagged."""
    w = np.pi / joint.natural_frequency(2e5)
    ds = pj.atlas(2e5, 0.5e5, [0.1, w])
    assert list(ds.status.values) == [S.OK, S.OUTSIDE]
    assert float(ds.width[1]) > float(ds.period[1]) / 2 and np.isfinite(ds.period[1])


def test_joint_axes_match_replaced_joints(joint):
    ds = pj.atlas(1.5e5, [0.3e5, 0.5e5], 0.1, axes={"beta": [0.02, 0.03], "radius": [0.017, 0.019]})
    assert ds.sizes == {"beta": 2, "radius": 2, "delta_p": 2}
    c = pj.find_limit_cycle(
        pj.Pulse(1.5e5, 0.5e5, 0.1), joint=joint.replace(beta=0.03, radius=0.017)
    )
    assert float(ds.amplitude_deg.sel(beta=0.03, radius=0.017, delta_p=0.5e5)) == pytest.approx(
        c.amplitude_deg, abs=1e-8
    )


def test_all_pulse_settings_as_dimensions():
    ds = pj.atlas([1.5e5, 2e5], [0.3e5, 0.4e5], [0.08, 0.1, 0.12])
    assert ds.sizes == {"width": 3, "p_nominal": 2, "delta_p": 2}
    assert np.all(ds.status == S.OK)


def test_workers_give_identical_results(small):
    xr.testing.assert_identical(pj.atlas(PN, DP, 0.1, workers=1), small)


def test_dask_local_cluster_identical(small):
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None
    ) as cluster:
        with distributed.Client(cluster) as client:
            ds = pj.atlas(PN, DP, 0.1, client=client)
    xr.testing.assert_identical(ds, small)


def test_interrupted_run_resumes_identically(tmp_path, monkeypatch):
    monkeypatch.setattr(A, "_POINTS_PER_CHUNK", 7)  # one row per chunk: 9 chunks
    uninterrupted = pj.atlas(PN, DP, 0.1)
    store = tmp_path / "atlas.nc"
    calls = []

    def stop_after_three(done, total):
        calls.append(done)
        if done == 3:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        pj.atlas(PN, DP, 0.1, store=store, progress=stop_after_three, workers=1)
    partial = tmp_path / "atlas.nc.partial"
    assert len(list(partial.glob("chunk_*.npy"))) >= 3 and not store.exists()
    seen = []
    ds = pj.atlas(PN, DP, 0.1, store=store, progress=lambda d, t: seen.append(d), workers=1)
    assert seen[0] >= 3  # finished chunks counted as done at once, not recomputed
    assert len(seen) == 9 - seen[0] + 1
    xr.testing.assert_identical(ds, uninterrupted)
    assert store.exists() and not partial.exists()
    with xr.open_dataset(store, engine="h5netcdf") as saved:
        xr.testing.assert_allclose(saved.load(), ds)
    # a complete store is read back, not recomputed
    again = pj.atlas(PN, DP, 0.1, store=store, progress=lambda d, t: seen.append(-1))
    assert -1 not in seen
    xr.testing.assert_identical(again, uninterrupted)


def test_store_of_another_atlas_is_refused(tmp_path):
    store = tmp_path / "a.nc"
    (tmp_path / "a.nc.partial").mkdir()
    (tmp_path / "a.nc.partial" / "manifest.json").write_text(json.dumps({"signature": "x"}))
    with pytest.raises(ParameterError, match="holds the chunks of another atlas"):
        pj.atlas(PN, DP, 0.1, store=store)


@pytest.mark.slow
def test_killed_cli_run_resumes(tmp_path):
    """kill -9 of `pamjoint atlas -o` in the middle; the same command finishes the job."""
    store = tmp_path / "k.nc"
    args = [
        sys.executable,
        "-m",
        "pamjoint",
        "atlas",
        "--p-nominal",
        "1e5:3e5:60",
        "--delta-p",
        "2e4:1e5:60",
        "--width",
        "0.1",
        "-o",
        str(store),
        "--workers",
        "1",
        "--quiet",
    ]
    proc = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    partial = tmp_path / "k.nc.partial"
    deadline = time.time() + 60
    while time.time() < deadline and len(list(partial.glob("chunk_*.npy"))) < 2:
        time.sleep(0.01)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    n_done = len(list(partial.glob("chunk_*.npy")))
    assert n_done >= 2 and not store.exists()
    res = subprocess.run(args, capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    with xr.open_dataset(store, engine="h5netcdf") as ds:
        ds = ds.load()
    direct = pj.atlas(np.linspace(1e5, 3e5, 60), np.linspace(2e4, 1e5, 60), 0.1)
    from pamjoint.atlas.store import _stored_digest, content_digest

    assert _stored_digest(Path(store)) == content_digest(Path(store))  # the whole file's sum
    xr.testing.assert_identical(ds, direct)
    assert not (tmp_path / "k.nc.lock").exists()  # the killed writer's lock was taken over


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(p_nominal=[], delta_p=4e4, width=0.1), "p_nominal must be a value or a non-empty"),
        (
            dict(p_nominal=[1e5, np.nan], delta_p=4e4, width=0.1),
            "p_nominal must be > 0 Pa.*, got nan",
        ),
        (dict(p_nominal=1e5, delta_p=[-1.0], width=0.1), "delta_p must be > 0 Pa.*, got -1.0"),
        (dict(p_nominal=1e5, delta_p=4e4, width=np.inf), "width must be > 0 s.*, got inf"),
        (
            dict(p_nominal=[2e5, 1e5], delta_p=4e4, width=0.1),
            "strictly increasing, got 100000.0 after",
        ),
        (dict(p_nominal=[1e5, 1e5], delta_p=4e4, width=0.1), "strictly increasing"),
        (
            dict(p_nominal=["1e5"], delta_p=4e4, width=0.1),
            "p_nominal must be a number > 0 Pa.*, got '1e5'",
        ),
        (
            dict(p_nominal=1e5, delta_p=True, width=0.1),
            "delta_p must be a number > 0 Pa.*, got True",
        ),
        (
            dict(p_nominal=1e5, delta_p=4e4, width=0.1, axes={"bta": [0.1]}),
            r"unknown axis 'bta' \(did you mean 'beta'\?\)",
        ),
        (
            dict(p_nominal=1e5, delta_p=4e4, width=0.1, axes={"beta": [-0.1]}),
            "beta must be >= 0.*, got -0.1",
        ),
        (
            dict(p_nominal=1e5, delta_p=4e4, width=0.1, axes={"width": [0.1]}),
            "width is given both as an argument and in axes",
        ),
        (dict(p_nominal=1e5, delta_p=4e4, width=0.1, workers=0), "workers must be an integer"),
        (dict(p_nominal=1e5, delta_p=4e4, width=0.1, store="x.txt"), "store must end in .nc"),
        (dict(p_nominal=1e5, delta_p=4e4, width=0.1, model=pj.SimplestWalker()), "as walker="),
        (
            dict(p_nominal=1e5, delta_p=4e4, width=0.1, model=object()),
            "without par_for, orbit_from, replace",
        ),
        (dict(p_nominal=1e5, delta_p=4e4, width=0.1, model=SpringPendulum), "an instance"),
        (
            dict(p_nominal=1e5, delta_p=4e4, width=0.1, model=SPRING, joint=pj.Joint.paper()),
            "a joint or a model, not both",
        ),
        (
            dict(p_nominal=1e5, delta_p=4e4, width=0.1, model=SPRING, axes={"dampng": [0.1]}),
            r"unknown axis 'dampng' \(did you mean 'damping'\?\); expected a SpringPendulum",
        ),
        (
            dict(p_nominal=1e5, delta_p=4e4, width=0.1, model=SPRING, axes={"damping": ["x"]}),
            "damping must be a finite number, got .x.",
        ),
    ],
)
def test_bad_input(kwargs, match):
    with pytest.raises(ParameterError, match=match):
        pj.atlas(**kwargs)


def test_the_joint_is_a_model_like_any_other():
    """The joint keeps the plant protocol: given as model= it maps as joint= does."""
    j = pj.Joint.paper().replace(mass=1.4)
    a = pj.atlas([1.4e5, 1.6e5], [3e4, 5e4], 0.1, joint=j)
    b = pj.atlas([1.4e5, 1.6e5], [3e4, 5e4], 0.1, model=j)
    assert a.identical(b) and "power_mW" in b and "p_activation" in b


def run_cli(*args):
    res = CliRunner().invoke(main, list(args))
    return res.exit_code, res.stdout, res.stderr


def test_cli_atlas_json_and_plot(tmp_path):
    png, nc = tmp_path / "fig2.png", tmp_path / "a.nc"
    code, out, err = run_cli(
        "atlas",
        "--p-nominal",
        "100kPa:300kPa:11",
        "--delta-p",
        "2e4:1e5:9",
        "--width",
        "100ms",
        "-o",
        str(nc),
        "--plot",
        str(png),
        "--json",
    )
    assert code == 0, err
    d = json.loads(out)
    assert d["dims"] == {"p_nominal": 11, "delta_p": 9}
    assert d["status_counts"]["ok"] + d["status_counts"]["invalid-setting"] == 99
    lo, hi = d["ranges_in_working_area"]["multiplier"]
    assert 0.8 < lo < hi < 0.95
    assert png.stat().st_size > 30_000
    with xr.open_dataset(nc, engine="h5netcdf") as ds:
        assert ds.sizes == {"p_nominal": 11, "delta_p": 9}
    code, out, _ = run_cli(
        "atlas",
        "--p-nominal",
        "1e5:3e5:5",
        "--delta-p",
        "4e4",
        "--width",
        "0.1",
        "--axis",
        "beta=0.02:0.03:3",
    )
    assert code == 0 and "beta (3) x p_nominal (5)" in out, _


@pytest.mark.parametrize(
    "args, needle",
    [
        (
            ["--p-nominal", "1e5:3e5:0", "--delta-p", "4e4", "--width", "0.1"],
            "COUNT must be an integer from 1 to 100000",
        ),
        (["--p-nominal", "1e5:3e5", "--delta-p", "4e4", "--width", "0.1"], "START:STOP:COUNT"),
        (
            ["--p-nominal", "1e5:nan:3", "--delta-p", "4e4", "--width", "0.1"],
            "START and STOP must be finite",
        ),
        (
            ["--p-nominal", "1e5", "--delta-p", "4e4", "--width", "0.1", "--axis", "bta=1:2:3"],
            "unknown axis 'bta'",
        ),
        (
            ["--p-nominal", "1e5", "--delta-p", "4e4", "--width", "0.1", "--axis", "beta"],
            "--axis takes NAME=START:STOP:COUNT",
        ),
        (
            ["--p-nominal", "1e5", "--delta-p", "4e4", "--width", "0.1", "--workers", "0"],
            "--workers",
        ),
        (
            [
                "--p-nominal",
                "1e5",
                "--delta-p",
                "4e4",
                "--width",
                "0.1",
                "--scheduler",
                "tcp://127.0.0.1:9",
                "--connect-timeout",
                "300ms",
            ],
            "cannot reach the Dask scheduler",
        ),
    ],
)
def test_cli_bad_input(args, needle):
    code, out, err = run_cli("atlas", *args)
    assert code == 2, (out, err)
    assert needle in err and len(err.strip().splitlines()) == 1


@pytest.mark.parametrize("address", ["abc", "1:2:0"])
def test_a_scheduler_address_dask_cannot_parse_is_one_line_as_the_process_ends(address):
    """A dask Client made for an address without a port never closes: the refusal's line
    was followed, 20 s later as the interpreter ended, by a traceback from its __del__."""
    args = ["--p-nominal", "1e5:3e5:3", "--delta-p", "4e4", "--width", "0.1"]
    res = subprocess.run(
        [sys.executable, "-m", "pamjoint", "atlas", *args, "--scheduler", address],
        capture_output=True, text=True, timeout=120, check=False,
    )  # fmt: skip
    assert res.returncode == 2 and res.stdout == ""
    assert res.stderr.startswith("pamjoint: error: --scheduler: cannot reach the Dask")
    assert res.stderr.count("\n") == 1, res.stderr


def test_plot_atlas_needs_the_two_pressures():
    from pamjoint.plotting import plot_atlas

    with pytest.raises(ParameterError, match="needs p_nominal and delta_p"):
        plot_atlas(pj.atlas(1.5e5, [3e4, 4e4], 0.1))
