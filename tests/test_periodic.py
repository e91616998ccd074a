"""One meaning per name on limit cycles and gaits: ``multiplier`` is the dominant
multiplier's real part, ``multiplier_modulus`` its modulus, written once for both."""

import numpy as np
import pytest

import pamjoint as pj
from pamjoint.analysis.gait import Gait, find_gait
from pamjoint.analysis.periodic import PeriodicOrbit
from pamjoint.model.walkers import SimplestWalker

SHARED = ("multiplier", "multiplier_modulus", "dominant_multiplier", "stable")


@pytest.mark.parametrize("cls", [pj.LimitCycle, Gait])
def test_cycles_and_gaits_share_one_definition(cls):
    assert issubclass(cls, PeriodicOrbit)
    for name in SHARED:
        assert name not in vars(cls), f"{cls.__name__} defines {name} again"


def test_a_complex_dominant_pair_names_its_parts_apart():
    """Garcia's walker at slope 0.009 has a complex pair of modulus 0.59 (docs/walking.md):
    the real part and the modulus differ, and each name says which it is."""
    gait = find_gait(SimplestWalker(0.009))
    lam = gait.multipliers[np.argmax(np.abs(gait.multipliers))]
    assert abs(lam.imag) > 0.1
    assert gait.multiplier == pytest.approx(lam.real, abs=1e-12)
    assert gait.multiplier_modulus == pytest.approx(abs(lam), abs=1e-12)
    assert gait.multiplier_modulus == pytest.approx(0.59, abs=0.01)
    assert abs(gait.multiplier - gait.multiplier_modulus) > 0.05
    d = gait.to_dict()
    assert d["multiplier"] == gait.multiplier and d["multiplier_modulus"] == gait.multiplier_modulus


def test_the_paper_cycle_real_part_and_modulus_agree(paper_cycle):
    assert paper_cycle.dominant_multiplier.imag == 0.0
    assert (
        paper_cycle.multiplier == paper_cycle.multiplier_modulus == pytest.approx(0.8596, abs=1e-4)
    )
    d = paper_cycle.to_dict()
    assert d["multiplier"] == d["multiplier_modulus"] == paper_cycle.multiplier
