"""Progress of long runs, the same for each (an atlas of cycles or of gaits, a simulation,
a walk): nothing for the first seconds, then a bar on a terminal or a line at each tenth
of the way elsewhere, on stderr; or a callback told after each step."""

import io

import numpy as np
import pytest

import pamjoint as pj
from pamjoint import progress as P
from pamjoint.model.walkers import SimplestWalker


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
        assert "left" in text and "took" in text
    else:
        started = "atlas: started, estimating the time left"  # QUIET_S < 0: at once
        lines = [ln for ln in text.splitlines() if ln != started]
        assert [ln.split(",")[0] for ln in lines] == [
            f"atlas: {k} of 10 chunks" for k in range(1, 11)
        ]
        assert all(ln.endswith(" s left") for ln in lines[:-1]) and "took" in lines[-1]


def test_the_time_left_is_the_pace_so_far(monkeypatch):
    """The estimate is the elapsed time over the share done (never 00:00:00
    before the first step: 'estimating'); a first step longer than QUIET_S says it started."""
    clock = [100.0]
    monkeypatch.setattr(P.time, "perf_counter", lambda: clock[0])
    report = P.Progress("atlas", 10, "chunks", True)
    assert report._left(0) == "estimating the time left"
    clock[0] += 120.0  # 2 chunks in 2 min: 8 more take 8 min
    assert report._left(2) == "8 min 00 s left"
    assert report._left(10) == "took 2 min 00 s"
    report.close()
    assert [P.duration_text(s) for s in (4.4, 65, 7300)] == ["4 s", "1 min 05 s", "2 h 01 min"]


@pytest.mark.parametrize("terminal", [False, True])
def test_a_long_first_step_says_that_it_started(monkeypatch, terminal):
    import time

    err = _Terminal() if terminal else io.StringIO()
    monkeypatch.setattr("sys.stderr", err)
    monkeypatch.setattr(P, "QUIET_S", 0.05)
    with P.Progress("atlas", 10, "chunks", True):
        time.sleep(0.5)
    text = err.getvalue()
    assert "atlas" in text and "estimating the time left" in text
    with P.Progress("atlas", 10, "chunks", None):  # silent when not asked
        time.sleep(0.2)
    assert err.getvalue() == text


def test_an_animation_shows_its_progress(tmp_path):
    """Writing an animation (21-23 s for a walk) reports its frames."""
    told = []
    run = pj.simulate(pj.Pulse(1.5e5, 0.4e5, 0.1), duration=0.4)
    run.animate(tmp_path / "run.gif", fps=10, progress=lambda done, total: told.append(done))
    assert told == list(range(1, len(told) + 1)) and len(told) >= 4


def test_atlases_of_cycles_and_of_gaits_report_alike(monkeypatch, capsys):
    monkeypatch.setattr(P, "QUIET_S", -1.0)
    pj.atlas(np.linspace(1.2e5, 1.8e5, 3), 4e4, 0.1, progress=True, workers=1)
    pj.atlas(None, None, None, axes={"slope": [0.008, 0.009]}, walker=SimplestWalker(),
             progress=True)  # fmt: skip
    lines = capsys.readouterr().err.splitlines()
    assert lines[-1].startswith("gait atlas: 2 of 2 points, took ")
    assert any(line.startswith("atlas: ") and " chunks, " in line for line in lines)
    told = []
    pj.atlas(None, None, None, axes={"slope": [0.008, 0.009]}, walker=SimplestWalker(),
             progress=lambda done, total: told.append((done, total)))  # fmt: skip
    assert told == [(1, 2), (2, 2)]
