import math

import pytest

import pamjoint as pj
from pamjoint.errors import ParameterError


def test_paper_preset_and_derived_values(joint):
    """Table I and docs/model.md: L_0 = b/sqrt(3), C_M (3), tau = R C_M, omega_B."""
    assert joint == pj.Joint()
    assert joint.rest_length == pytest.approx(0.06501, abs=1e-5)
    assert joint.rest_length == pytest.approx(0.065, rel=0.01)  # the paper lists 0.065 m
    assert joint.capacitance == pytest.approx(1.558e-10, rel=1e-3)
    print(f"tau = {joint.time_constant:.5f} s (paper 0.043 s)")
    assert joint.time_constant == pytest.approx(0.043, rel=0.02)
    assert joint.time_constant == pytest.approx(0.0436, rel=1e-3)
    assert joint.natural_frequency(1.5e5) == pytest.approx(7.674, abs=1e-3)
    assert joint.slack_angle == pytest.approx(math.radians(31.83), rel=1e-3)


def test_natural_frequency_slope_matches_finite_difference(joint):
    h = 10.0
    fd = (joint.natural_frequency(1.5e5 + h) - joint.natural_frequency(1.5e5 - h)) / (2 * h)
    assert joint.natural_frequency_slope(1.5e5) == pytest.approx(fd, rel=1e-7)


def test_replace_and_validation(joint):
    j2 = joint.replace(beta=0.03)
    assert j2.beta == 0.03 and joint.beta == 0.026
    with pytest.raises(ParameterError, match="unknown Joint parameter 'betta'.*'beta'"):
        joint.replace(betta=1.0)


@pytest.mark.parametrize(
    "name",
    [
        "mass",
        "inertia",
        "radius",
        "thread_length",
        "turns",
        "hose_resistance",
        "muscle_volume",
        "p_max",
    ],
)
@pytest.mark.parametrize("value", [-1.0, 0.0, float("nan"), float("inf")])
def test_joint_rejects_bad_values(joint, name, value):
    with pytest.raises(ParameterError) as err:
        joint.replace(**{name: value})
    msg = str(err.value)
    assert msg.startswith(f"{name} must be") and "got" in msg and "\n" not in msg


def test_beta_zero_allowed_negative_not(joint):
    assert joint.replace(beta=0.0).beta == 0.0
    with pytest.raises(ParameterError, match=r"beta must be >= 0.*, got -0.1"):
        joint.replace(beta=-0.1)


def test_pre_elongation_must_be_below_rest_length(joint):
    with pytest.raises(ParameterError, match="pre_elongation must be < rest_length"):
        joint.replace(pre_elongation=0.07)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (
            dict(p_nominal=-1e5, delta_p=4e4, width=0.1),
            r"p_nominal must be > 0 Pa.*, got -100000.0",
        ),
        (dict(p_nominal=1.5e5, delta_p=0.0, width=0.1), r"delta_p must be > 0 Pa.*, got 0.0"),
        (dict(p_nominal=1.5e5, delta_p=4e4, width=float("nan")), r"width must be > 0 s.*, got nan"),
        (dict(p_nominal=float("inf"), delta_p=4e4, width=0.1), r"p_nominal must be > 0 Pa"),
        (
            dict(p_nominal="abc", delta_p=4e4, width=0.1),
            r"p_nominal must be a number > 0 Pa.*, got 'abc'",
        ),
    ],
)
def test_pulse_validation(kwargs, match):
    with pytest.raises(ParameterError, match=match):
        pj.Pulse(**kwargs)


def test_pulse_limits_that_need_the_joint(joint):
    with pytest.raises(ParameterError, match=r"p_nominal \+ delta_p must be <= p_max = 350000"):
        pj.Pulse(3e5, 1e5, 0.1).check_for(joint)
    with pytest.raises(ParameterError, match=r"width must be > 0 s and <= half the natural"):
        pj.Pulse(1.5e5, 4e4, 0.5).check_for(joint)
    pj.Pulse(1.5e5, 4e4, 0.4).check_for(joint)


def test_toml_round_trip(tmp_path, joint):
    j = joint.replace(beta=0.031, radius=0.02)
    path = tmp_path / "rig.toml"
    j.to_toml(path)
    assert pj.Joint.from_toml(path) == j


def test_toml_partial_and_table(tmp_path):
    p = tmp_path / "a.toml"
    p.write_text("[joint]\nbeta = 0.05\n")
    assert pj.Joint.from_toml(p).beta == 0.05
    assert pj.Joint.from_toml(p).mass == 0.309


def test_toml_errors(tmp_path):
    p = tmp_path / "bad.toml"
    p.write_text("bta = 0.05\n")
    with pytest.raises(ParameterError, match=r"unknown key 'bta' \(did you mean 'beta'\?\)"):
        pj.Joint.from_toml(p)
    p.write_text("beta = \n")
    with pytest.raises(ParameterError, match="not valid TOML"):
        pj.Joint.from_toml(p)
    p.write_text("beta = -1.0\n")
    with pytest.raises(ParameterError, match="beta must be >= 0"):
        pj.Joint.from_toml(p)
    with pytest.raises(ParameterError, match="does not exist"):
        pj.Joint.from_toml(tmp_path / "missing.toml")
