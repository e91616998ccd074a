"""The muscle laws' registry: a law is one module, and a fifth one, defined in a test file
(tests/fifth_law.py), works everywhere a law does without an edit of the package: the
joint takes it, the kernels dispatch to it (interpreted and compiled), fit-muscle fits
it, and its cycles are the paper's law's (the law restates eq. 5)."""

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
import fifth_law  # registers the law: before the first computation
import pamjoint as pj
pulse = pj.Pulse(1.5e5, 0.4e5, 0.1)
paper = pj.find_limit_cycle(pulse)
joint = pj.Joint(muscle_model="original-eq5")
fifth = pj.find_limit_cycle(pulse, joint=joint)
fit = pj.fit_muscle(pj.synthetic.stretch_test(seed=1), joint=joint)
print(json.dumps({{
    "paper": [paper.status, paper.amplitude_rad, paper.period, paper.multiplier],
    "fifth": [fifth.status, fifth.amplitude_rad, fifth.period, fifth.multiplier],
    "fit": fit.values, "model": fit.model, "slack": joint.slack_elongation,
    "compiled": {compiled},
}}))
"""


def _run_fifth(compiled: bool, tmp_path):
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache")}
    if compiled:
        env["PAMJOINT_BACKGROUND_COMPILE"] = "0"
    code = _RUN.format(here=str(HERE), compiled=compiled)
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=900
    )
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout.strip().splitlines()[-1])


def _same_swing(d):
    assert d["fifth"][0] == d["paper"][0] == "ok"
    for mine, paper in zip(d["fifth"][1:], d["paper"][1:], strict=True):
        assert mine == pytest.approx(paper, rel=1e-9, abs=1e-12)
    assert abs(d["slack"]) < 1e-14  # its slack length, by a root search, is L_0
    assert d["model"] == "original-eq5"
    assert d["fit"]["thread_length"] == pytest.approx(0.1126, rel=0.01)  # the record's b
    assert d["fit"]["turns"] == pytest.approx(1.83, rel=0.01)


def test_a_fifth_law_from_a_test_file_swings_as_the_law_it_restates(tmp_path):
    """Interpreted (a fresh cache: the background compiles while Python answers)."""
    _same_swing(_run_fifth(False, tmp_path))


@pytest.mark.slow
def test_a_fifth_law_compiled_swings_as_the_law_it_restates(tmp_path):
    """Compiled in the calling process: the kernels' dispatch reaches the fifth law."""
    _same_swing(_run_fifth(True, tmp_path))
