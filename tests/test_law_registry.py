"""The laws' registries: a law is one module, and a fifth muscle law and a third valve law,
each defined in a test file (tests/fifth_law.py, tests/third_valve.py), work where a law
does without an edit of the package: the joint takes them, the kernels dispatch to them
(interpreted and compiled), fit-muscle fits the muscle law, and their cycles are those
of the laws they restate (eq. 5; the hose's resistance)."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

import pamjoint as pj
from pamjoint.errors import ParameterError
from pamjoint.model import muscle

HERE = Path(__file__).resolve().parent


def test_the_four_laws_are_registered_in_order_of_their_tags():
    assert muscle.names() == ("chou-hannaford", "tondu-lopez", "sarosi", "tabulated")
    assert [m.tag for m in muscle.laws()] == [0, 1, 2, 3]
    assert pj.Joint.paper().law is muscle.law("chou-hannaford")


def test_an_unknown_law_is_refused_with_the_names_of_the_known():
    with pytest.raises(ParameterError, match="muscle_model must be one of chou-hannaford, "):
        pj.Joint(muscle_model="hill")


def test_a_law_cannot_join_once_the_kernels_are_loaded():
    """(this process has loaded them: the dispatch on the tags is built)"""
    pj.find_limit_cycle(pj.Pulse(1.5e5, 0.4e5, 0.1))
    law = muscle.law("chou-hannaford")

    class Late(type(law)):
        name, tag = "late", 99

    with pytest.raises(RuntimeError, match="before the first computation"):
        muscle.register(Late())
    assert "late" not in muscle.names()


def test_a_taken_name_or_tag_is_refused():
    law = muscle.law("sarosi")

    class Again(type(law)):
        name = "tondu-lopez"

    with pytest.raises(ValueError, match="named 'tondu-lopez' is registered"):
        muscle.register(Again())

    class SameTag(type(law)):
        name = "another"

    with pytest.raises(ValueError, match="tag 2 is taken"):
        muscle.register(SameTag())


def test_the_old_names_of_the_formulas_warn_and_work():
    with pytest.warns(DeprecationWarning, match="muscle.sarosi.area"):
        f = muscle.sarosi_area
    assert f is muscle.sarosi.area
    assert muscle.chou_hannaford_area is muscle.chou_hannaford.area  # the paper's: no warning


def test_the_sarosi_law_is_named_in_three_modules_at_most():
    src = Path(pj.__file__).parent
    naming = sorted(
        str(p.relative_to(src)) for p in src.rglob("*.py") if "sarosi" in p.read_text().lower()
    )
    assert len(naming) <= 3, naming


_RUN = """
import json, sys
sys.path.insert(0, {here!r})
import fifth_law, third_valve  # register the laws: before the first computation
import pamjoint as pj
def figures(c):
    return [c.status, c.amplitude_rad, c.period, c.multiplier]
pulse = pj.Pulse(1.5e5, 0.4e5, 0.1)
paper = pj.find_limit_cycle(pulse)
joint = pj.Joint(muscle_model="original-eq5")
fifth = pj.find_limit_cycle(pulse, joint=joint)
fit = pj.fit_muscle(pj.synthetic.stretch_test(seed=1), joint=joint)
rc = pj.find_limit_cycle(pulse, joint=pj.Joint(volume_model="geometric"))
third = pj.find_limit_cycle(pulse, joint=pj.Joint(volume_model="geometric", valve="conductance"))
print(json.dumps({{
    "paper": figures(paper), "fifth": figures(fifth), "rc": figures(rc),
    "third": figures(third), "air": [rc.air_mass_high, third.air_mass_high],
    "fit": fit.values, "model": fit.model, "slack": joint.slack_elongation,
}}))
"""


def _run_fifth(compiled: bool, tmp_path):
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache")}
    if compiled:
        env["PAMJOINT_BACKGROUND_COMPILE"] = "0"
    code = _RUN.format(here=str(HERE))
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=900
    )
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout.strip().splitlines()[-1])


def _same_swing(d):
    for mine, theirs in (("fifth", "paper"), ("third", "rc")):
        assert d[mine][0] == d[theirs][0] == "ok"
        for a, b in zip(d[mine][1:], d[theirs][1:], strict=True):
            assert a == pytest.approx(b, rel=1e-9, abs=1e-12)
    assert d["air"][1] == pytest.approx(d["air"][0], rel=1e-9)
    assert abs(d["slack"]) < 1e-14  # its slack length, by a root search, is L_0
    assert d["model"] == "original-eq5"
    assert d["fit"]["thread_length"] == pytest.approx(0.1126, rel=0.01)  # the record's b
    assert d["fit"]["turns"] == pytest.approx(1.83, rel=0.01)


@pytest.mark.slow  # 4 s
def test_laws_from_test_files_swing_as_the_laws_they_restate(tmp_path):
    """Interpreted (a fresh cache: the background compiles while Python answers)."""
    _same_swing(_run_fifth(False, tmp_path))


@pytest.mark.slow
def test_laws_from_test_files_compiled_swing_as_the_laws_they_restate(tmp_path):
    """Compiled in the calling process: the kernels' dispatch reaches both laws."""
    _same_swing(_run_fifth(True, tmp_path))


def test_the_two_valve_laws_are_registered_in_order_of_their_tags():
    assert pj.model.valve.names() == ("rc", "iso6358")
    with pytest.raises(ParameterError, match="valve must be one of rc, iso6358, got 'orifice'"):
        pj.Joint(valve="orifice")
