"""The README is what the code gives: every example runs, and its printed output and its
tables are exactly what this version computes (``python tools/readme.py`` rewrites them)."""

import importlib.util
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


def _tool():
    spec = importlib.util.spec_from_file_location("readme_tool", ROOT / "tools" / "readme.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.mark.slow
@pytest.mark.skipif(
    shutil.which("pamjoint") is None, reason="the pamjoint command is not installed"
)
def test_readme_examples_run_and_their_output_is_current(capsys):
    rc = _tool().main(["--check"])
    diff = capsys.readouterr().out
    assert rc == 0, "README.md is out of date; run `python tools/readme.py`:\n" + diff[-4000:]


def _readme_check(env: dict, what: str) -> None:
    """The README's generator rerun with ``env`` finds the text the README holds."""
    res = subprocess.run(
        [sys.executable, str(ROOT / "tools" / "readme.py"), "--check"],
        env={**os.environ, **env},
        capture_output=True,
        text=True,
    )
    assert res.returncode == 0, f"{what} the README reads:\n" + res.stdout[-4000:]


@pytest.mark.slow
@pytest.mark.skipif(
    shutil.which("pamjoint") is None, reason="the pamjoint command is not installed"
)
def test_readme_examples_print_the_same_on_an_empty_cache(tmp_path):
    """Cold is warm: the README's generator rerun on an empty numba cache (every kernel
    interpreted or compiled afresh, in the background or in the call) finds the same text
    the warm run above finds."""
    _readme_check({"NUMBA_CACHE_DIR": str(tmp_path / "empty-cache")}, "on an empty cache")


@pytest.mark.long
@pytest.mark.skipif(
    shutil.which("pamjoint") is None, reason="the pamjoint command is not installed"
)
def test_readme_numbers_hold_on_one_thread():
    """Every number the README prints survives another thread count: its generator rerun
    with one thread for pamjoint's maps, numba and the BLAS finds the same text."""
    names = ("PAMJOINT", "NUMBA_NUM", "OMP_NUM", "OPENBLAS_NUM", "MKL_NUM")
    _readme_check({f"{name}_THREADS": "1" for name in names}, "on one thread")


def test_readme_quick_start_is_two_commands():
    text = (ROOT / "README.md").read_text()
    quick = text[text.index("## Quick start") : text.index("## The reproduced figures")]
    blocks = [b.split("```", 1)[0].strip() for b in quick.split("```bash\n")[1:]]
    assert blocks[0].endswith("pip install . && pamjoint reproduce")
    assert blocks[1].endswith('pip install ".[test]" && python -m pytest')
    ci = (ROOT / ".ci" / "run").read_text()
    assert blocks[1] in ci  # CI runs the README's test command


def test_readme_command_synopsis_names_only_options_that_exist():
    """Each line of the README's command synopsis is a command and options it takes."""
    import re

    from pamjoint.cli import main

    text = (ROOT / "README.md").read_text()
    start = text.index("```bash\npamjoint params")
    block = text[start + len("```bash\n") : text.index("```", start + 8)]
    lines = [ln.split("  #")[0] for ln in block.replace("\\\n", " ").splitlines() if ln.strip()]
    seen = set()
    for line in lines:
        words = line.split()
        assert words[0] == "pamjoint" and words[1] in main.commands, line
        command = main.commands[words[1]]
        known = {o for p in command.params for o in (*p.opts, *p.secondary_opts)}
        for option in re.findall(r"(?<![\w-])(--[a-z][a-z-]*|-o)(?![\w-])", line):
            assert option in known, f"`pamjoint {words[1]}` has no {option}: {line}"
        seen.add(words[1])
    assert {"atlas", "walk", "reproduce", "design"} <= seen
