"""The documentation in the repository says what the code does."""

import re
import subprocess
import sys
from pathlib import Path

import pytest

from pamjoint import status as S

DOCS = Path(__file__).resolve().parent.parent / "docs"


def _table_rows(text, header):
    """Rows (lists of cells) of the markdown table that starts with ``header``."""
    lines = text[text.index(header) :].splitlines()[2:]
    rows = []
    for line in lines:
        if not line.startswith("|"):
            break
        cells = [c.strip().replace("\\|", "|") for c in re.split(r"(?<!\\)\|", line)[1:-1]]
        rows.append(cells)
    return rows


def test_status_table_of_the_model_page_is_the_code_table():
    rows = _table_rows((DOCS / "model.md").read_text(), "| code | name | meaning |")
    assert rows == [[str(s.code), s.name, s.sentence] for s in S.STATUSES]


FILES = (DOCS / "files.md").read_text() if (DOCS / "files.md").exists() else ""


def test_files_page_lists_every_measurement_column_with_its_range():
    from pamjoint.analysis.identify import COLUMNS

    rows = _table_rows(FILES, "| column | meaning | range |")
    assert [r[0].strip("`") for r in rows] == list(COLUMNS)
    for r in rows:
        low, high, _ = COLUMNS[r[0].strip("`")]
        lo_txt, hi_txt = r[2].split(" .. ")
        lo_txt = lo_txt.replace("π", "3.141592653589793")
        hi_txt = hi_txt.split()[0].replace("π", "3.141592653589793")
        assert abs(float(lo_txt) - low) <= 1e-9 * max(1.0, abs(low)), r
        assert abs(float(hi_txt) - high) <= 1e-9 * max(1.0, abs(high)), r


def test_files_page_lists_every_atlas_variable_with_its_unit():
    import pamjoint as pj
    from pamjoint.atlas.atlas import _VARIABLES

    rows = _table_rows(FILES, "| variable | unit | meaning |")
    listed = {r[0].strip("`"): r[1] for r in rows}
    variables = pj.Joint.FIGURES | _VARIABLES
    for name, (unit, _) in variables.items():
        assert listed.get(name) == unit, name
    assert set(listed) == set(variables) | {"in_working_area", "stable", "status"}
    ds = pj.atlas(1.5e5, 4e4, 0.1)
    assert set(ds.data_vars) == set(listed)


def test_files_page_toml_example_is_what_to_toml_writes(tmp_path):
    import pamjoint as pj

    pj.Joint.paper().to_toml(tmp_path / "j.toml")
    written = (tmp_path / "j.toml").read_text().splitlines()
    block = FILES[FILES.index("```toml") + 8 :]
    block = block[: block.index("```")].splitlines()
    assert [line for line in block if line != "..."] == written[: len(block) - 1]


@pytest.mark.slow
def test_documentation_builds_without_a_warning(tmp_path):
    """The Sphinx site (pages, examples, API reference from the docstrings) builds with
    warnings as errors."""
    pytest.importorskip("sphinx")
    pytest.importorskip("myst_parser")
    pytest.importorskip("numpydoc")
    res = subprocess.run(
        [sys.executable, "-m", "sphinx", "-W", "-q", "-b", "html", str(DOCS), str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert res.returncode == 0, res.stderr[-3000:]
    api = (tmp_path / "api.html").read_text()
    for name in ("find_limit_cycle", "atlas", "simulate", "PulseWidthController", "fit_damping"):
        assert name in api, name


def _python_blocks(page):
    return re.findall(r"```python\n(.*?)```", (DOCS / page).read_text(), re.S)


_LONG_PAGES = {"walking.md"}  # half a minute: two animations, three walkers (CI runs it slow)


@pytest.mark.parametrize(
    "page",
    [
        pytest.param(p, marks=pytest.mark.slow) if p in _LONG_PAGES else p
        for p in sorted(p.name for p in DOCS.glob("*.md") if _python_blocks(p.name))
    ],
)
def test_documentation_examples_run(page, tmp_path, monkeypatch):
    """Each page's python blocks, one after another as a reader would paste them, in a
    fresh folder."""
    blocks = _python_blocks(page)
    import matplotlib

    matplotlib.use("Agg")
    monkeypatch.chdir(tmp_path)
    namespace = {"__name__": "__main__"}
    for k, code in enumerate(blocks):
        exec(compile(code, f"{page}, example {k + 1}", "exec"), namespace)


def test_files_page_states_the_animations_frame_budget():
    from pamjoint import plotting

    assert f"at most {plotting.MAX_FRAMES} frames" in FILES.replace("\n", " ")
