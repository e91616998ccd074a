"""Every quantity option takes a unit, through one option type; a plain pressure below
1000 Pa is refused with a hint (a bar or kPa meant), written out as Pa it is taken."""

import click
import pytest

from pamjoint.cli import QuantityParam, main
from pamjoint.errors import ParameterError
from pamjoint.units import parse_quantity


@pytest.mark.parametrize(
    "text, unit, value",
    [
        ("250kPa", "Pa", 2.5e5),
        ("1.5bar", "Pa", 1.5e5),
        ("1.5Pa", "Pa", 1.5),
        ("0", "Pa", 0.0),
        ("1500", "Pa", 1500.0),
        ("1kHz", "Hz", 1000.0),
        ("100ms", "s", 0.1),
        ("180deg", "rad", 3.141592653589793),
        ("10deg/s", "rad/s", 0.17453292519943295),
        ("-3.4", "s/rad", -3.4),
    ],
)
def test_quantities_in_any_unit_of_their_kind(text, unit, value):
    assert parse_quantity(text, unit, "--x") == pytest.approx(value, rel=1e-15)


def test_a_bare_small_pressure_is_refused_with_a_hint():
    with pytest.raises(ParameterError, match=r"--p: 1.5 alone is 1.5 Pa; did you mean 1.5bar"):
        parse_quantity("1.5", "Pa", "--p")
    assert parse_quantity(1.5, "Pa", "p") == 1.5  # a number from Python is SI as given


def _options(group, path=()):
    for name, cmd in group.commands.items():
        if isinstance(cmd, click.Group):
            yield from _options(cmd, (*path, name))
        else:
            for p in cmd.params:
                yield " ".join((*path, name)), p


def test_every_option_has_help_and_no_quantity_is_a_bare_float():
    """A bare click FLOAT would take no unit: each quantity goes through QuantityParam; the only
    floats left are dimensionless shares (FloatRange 0..1)."""
    for command, p in _options(main):
        if isinstance(p, click.Option):
            assert p.help, f"{command} {p.opts[0]} has no help text"
        if type(p.type) is click.types.FloatParamType:
            raise AssertionError(f"{command} {p.opts[0]} is a plain float: give it a unit")
        if isinstance(p.type, click.FloatRange):
            assert (p.type.min, p.type.max) == (0, 1) and "share" in p.help.lower(), (
                command,
                p.opts,
            )
        if isinstance(p.type, QuantityParam) and p.help:
            assert f"[{p.type.unit}]" in p.help, f"{command} {p.opts[0]} does not name its unit"


def test_units_parse_whatever_pint_caches_elsewhere(tmp_path):
    """pint's ``:auto:`` disk cache is shared by every environment and names the files it
    was built from: once a cache built by another installation of pint that has since been
    removed is there, pint's cached registry fails; pamjoint's registry reads no disk cache
    and parses on."""
    import os
    import shutil
    import subprocess
    import sys

    import pint

    other = tmp_path / "other-venv"
    shutil.copytree(os.path.dirname(pint.__file__), other / "pint")
    env = {**os.environ, "XDG_CACHE_HOME": str(tmp_path / "cache"), "HOME": str(tmp_path)}
    build = "import pint; pint.UnitRegistry(cache_folder=':auto:')"
    subprocess.run([sys.executable, "-c", build], env={**env, "PYTHONPATH": str(other)}, check=True)
    shutil.rmtree(other)  # that environment is gone, its cache stays
    cached = subprocess.run([sys.executable, "-c", build], env=env, capture_output=True)
    ours = subprocess.run(
        [sys.executable, "-c", "from pamjoint.units import parse_quantity as p; "
         "print(p('1.5bar', 'Pa'))"],
        env=env, capture_output=True, text=True,
    )  # fmt: skip
    assert ours.returncode == 0 and ours.stdout.strip() == "150000.0", ours.stderr
    print("pint's own cached registry after the other environment went:", cached.returncode)
