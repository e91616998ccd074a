import numpy as np
import pytest

from pamjoint.model import muscle


def test_force_equals_eq5_original_form(joint):
    """Eq. (5) as printed, b^2 P/(4 pi n^2) (3 L0^2 (1+eps)^2/b^2 - 1), for eps > 0."""
    b, n, L0 = joint.thread_length, joint.turns, joint.rest_length
    eps = np.linspace(0.01, 0.4, 40)
    p = 1.7e5
    eq5 = b**2 * p / (4 * np.pi * n**2) * (3 * L0**2 * (1 + eps) ** 2 / b**2 - 1)
    np.testing.assert_allclose(muscle.force(eps, p, joint.force_coefficient), eq5, rtol=1e-12)


def test_slack_muscle_pulls_nothing(joint):
    c = joint.force_coefficient
    assert muscle.force(-0.1, 2e5, c) == 0.0
    assert muscle.force(0.0, 2e5, c) == 0.0
    assert muscle.force_dstrain(-0.1, 2e5, c) == 0.0
    assert muscle.force_dpressure(-0.1, c) == 0.0


def test_force_derivatives_match_finite_differences(joint):
    c, e, p, h = joint.force_coefficient, 0.17, 1.9e5, 1e-6
    fd = (muscle.force(e + h, p, c) - muscle.force(e - h, p, c)) / (2 * h)
    assert muscle.force_dstrain(e, p, c) == pytest.approx(fd, rel=1e-8)
    assert muscle.force_dpressure(e, c) == pytest.approx(muscle.force(e, p, c) / p, rel=1e-12)


def test_force_is_minus_pressure_times_dvolume(joint):
    """F = -P dV/dL (docs/model.md), checked by a finite difference of the volume."""
    b, c, L0 = joint.thread_length, joint.volume_coefficient, joint.rest_length
    L, p, h = L0 * 1.15, 2e5, 1e-9
    dv = (muscle.volume(L + h, b, c) - muscle.volume(L - h, b, c)) / (2 * h)
    assert muscle.volume_dlength(L, b, c) == pytest.approx(dv, rel=1e-6)
    f = muscle.force(L / L0 - 1, p, joint.force_coefficient)
    assert f == pytest.approx(-p * dv, rel=1e-6)


def test_volume_at_rest_is_table1_volume(joint):
    v0 = muscle.volume(joint.rest_length, joint.thread_length, joint.volume_coefficient)
    assert v0 == pytest.approx(13.06e-6, rel=1e-3)
    assert v0 == pytest.approx(joint.muscle_volume, rel=0.005)


def test_volume_change_at_18_percent_stretch(joint):
    """Paper section II-B: at most 5 % volume change at 18 % stretch (model: about 5.1 %)."""
    b, c, L0 = joint.thread_length, joint.force_coefficient, joint.rest_length
    change = 1 - muscle.volume(1.18 * L0, b, c) / muscle.volume(L0, b, c)
    print(f"volume change at 18 % stretch: {100 * change:.2f} % (paper: at most 5 %)")
    assert change == pytest.approx(0.0515, abs=0.001)


def test_strains_eq6(joint):
    e1, e2 = muscle.strains(0.1, joint.pre_elongation, joint.radius, joint.rest_length)
    assert e1 == pytest.approx((0.01 + 0.018 * 0.1) / joint.rest_length)
    assert e2 == pytest.approx((0.01 - 0.018 * 0.1) / joint.rest_length)
