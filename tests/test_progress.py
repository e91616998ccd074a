"""Progress of long runs, the same for each (an atlas of cycles or of gaits, a simulation,
a walk): nothing for the first seconds, then a bar on a terminal or a line at each tenth
of the way elsewhere, on stderr; or a callback told after each step."""

import io

import numpy as np
import pytest

import pamjoint as pj
from pamjoint import progress as P
from pamjoint.walking import SimplestWalker


class _Terminal(io.StringIO):
    def isatty(self):
        return True


@pytest.mark.parametrize("terminal", [False, True])
def test_a_long_run_shows_its_progress_and_a_short_one_nothing(monkeypatch, terminal):
    err = _Terminal() if terminal else io.StringIO()
    monkeypatch.setattr("sys.stderr", err)
    with P.Progress("atlas", 10, "chunks", True) as report:
        report(5)  # within its first QUIET_S seconds
    assert err.getvalue() == ""
    monkeypatch.setattr(P, "QUIET_S", -1.0)
    with P.Progress("atlas", 10, "chunks", True) as report:
        for k in range(1, 11):
            report(k)
    text = err.getvalue()
    if terminal:
        assert "atlas" in text and "100%" in text and text.endswith("\n")
    else:
        assert text.splitlines() == [f"atlas: {k} of 10 chunks" for k in range(1, 11)]


def test_atlases_of_cycles_and_of_gaits_report_alike(monkeypatch, capsys):
    monkeypatch.setattr(P, "QUIET_S", -1.0)
    pj.atlas(np.linspace(1.2e5, 1.8e5, 3), 4e4, 0.1, progress=True, workers=1)
    pj.atlas(None, None, None, axes={"slope": [0.008, 0.009]}, walker=SimplestWalker(),
             progress=True)  # fmt: skip
    lines = capsys.readouterr().err.splitlines()
    assert lines[-1] == "gait atlas: 2 of 2 points"
    assert any(line.startswith("atlas: ") and line.endswith(" chunks") for line in lines)
    told = []
    pj.atlas(None, None, None, axes={"slope": [0.008, 0.009]}, walker=SimplestWalker(),
             progress=lambda done, total: told.append((done, total)))  # fmt: skip
    assert told == [(1, 2), (2, 2)]
