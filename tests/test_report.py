"""`pamjoint reproduce`: every file, the comparison, and the report in a real browser."""

import json
import os
import re
import shutil
import subprocess
import tempfile

import numpy as np
import pytest
import xarray as xr
from click.testing import CliRunner

from pamjoint import claims
from pamjoint.cli import main


@pytest.fixture(scope="module")
def repro(tmp_path_factory):
    out = tmp_path_factory.mktemp("repro") / "out"
    res = CliRunner().invoke(main, ["reproduce", "-o", str(out)])
    assert res.exit_code == 0, res.output + res.stderr
    return out, res.stdout


def test_progress_and_files(repro):
    out, stdout = repro
    assert "[1/9]" in stdout and "[9/9]" in stdout and "done in" in stdout
    for name in (
        "table1.csv",
        "fig2.png",
        "fig4.png",
        "fig5.png",
        "pneumatics.png",
        "envelope.png",
        "atlas.nc",
        "comparison.csv",
        "comparison.json",
        "report.html",
    ):
        assert (out / name).stat().st_size > 0, name


FIGURES = ["fig2.png", "fig4.png", "fig5.png", "pneumatics.png", "envelope.png"]


@pytest.mark.parametrize("name", FIGURES)
def test_figures_decode_and_are_not_blank(repro, name):
    import matplotlib.image as mpimg

    img = mpimg.imread(repro[0] / name)
    assert img.ndim == 3 and img.shape[0] > 300 and img.shape[1] > 500
    assert float(img[..., :3].std()) > 0.05  # more than a flat page


@pytest.fixture(scope="module")
def rows(repro):
    return {r["key"]: r for r in json.loads((repro[0] / "comparison.json").read_text())}


@pytest.mark.parametrize("claim", claims.CLAIMS, ids=lambda c: c.quantity)
def test_each_claim_of_the_paper(claim, rows, report):
    """Every published claim has a row; the ones this model should reproduce agree within
    their stated tolerance; the others say why in a note."""
    r = rows[claim.key]
    assert r["quantity"] == claim.quantity and r["source"] == claim.source
    assert r["agrees"] == claims.judge(claim, r["computed"])
    report(
        f"claim {claim.quantity}: paper {r['paper']}, computed {r['computed']}, "
        f"{'agrees' if r['agrees'] else 'differs'}"
    )
    if claim.expected:
        assert r["agrees"], r
    else:
        assert claim.note or not r["agrees"]


def test_comparison_files(rows, repro):
    g = rows["gain"]
    assert g["paper"] == -3.38 and g["computed"] == pytest.approx(-3.388, abs=1e-3)
    assert g["rel_difference"] == pytest.approx((g["computed"] + 3.38) / 3.38)
    assert rows["volume-change"]["agrees"] is False  # 5.15 % is not "at most 5 %"
    csv = (repro[0] / "comparison.csv").read_text().splitlines()
    assert csv[0].startswith("key,quantity,paper,computed,unit,rel_difference,agrees")
    assert len(csv) == len(rows) + 1


def test_table1_and_atlas(repro):
    t1 = (repro[0] / "table1.csv").read_text()
    assert "thread_length,b,0.1126,m,False" in t1 and "time_constant,tau" in t1
    with xr.open_dataset(repro[0] / "atlas.nc", engine="h5netcdf") as ds:
        assert ds.sizes == {"p_nominal": 81, "delta_p": 81}
        assert float(ds.multiplier.where(ds.status == 0).max()) < 1


def test_report_is_self_contained(repro):
    text = (repro[0] / "report.html").read_text()
    assert text.count("data:image/png;base64,") == len(FIGURES)
    assert not re.search(r"(src|href)=\"https?://", text)
    assert "pamjoint reproduce" in text and "Table I" in text


def _chromium():
    return shutil.which("chromium") or shutil.which("chromium-browser")


@pytest.mark.slow  # 4 s: chromium started
def test_report_in_headless_chromium(repro):
    """Debian's chromium opens report.html from disk: every image loads (naturalWidth > 0)
    and a screenshot is not blank. Required in CI (.ci/run installs chromium)."""
    exe = _chromium()
    if exe is None:
        if os.environ.get("CI"):
            pytest.fail("chromium is not installed in CI")
        pytest.skip("chromium not installed (apt-get install chromium)")
    url = (repro[0] / "report.html").resolve().as_uri()
    flags = [
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-quic",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
    ]
    with tempfile.TemporaryDirectory() as profile:
        dom = subprocess.run(
            [
                exe,
                *flags,
                f"--user-data-dir={profile}",
                "--virtual-time-budget=10000",
                "--dump-dom",
                url,
            ],
            capture_output=True,
            text=True,
            timeout=120,
        ).stdout
    body = re.search(r"<body[^>]*>", dom).group(0)
    total = int(re.search(r'data-images-total="(\d+)"', body).group(1))
    loaded = int(re.search(r'data-images-loaded="(\d+)"', body).group(1))
    assert total == len(FIGURES) and loaded == total
    shot = repro[0] / "shot.png"
    with tempfile.TemporaryDirectory() as profile:
        subprocess.run(
            [
                exe,
                *flags,
                f"--user-data-dir={profile}",
                "--window-size=1200,2000",
                f"--screenshot={shot}",
                url,
            ],
            capture_output=True,
            timeout=120,
        )
    import matplotlib.image as mpimg

    img = mpimg.imread(shot)
    assert img.shape[0] >= 1000 and float(img[..., :3].std()) > 0.05
    assert np.mean(img[..., :3]) < 0.99  # not a white page
