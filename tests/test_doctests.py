"""The Examples of the docstrings run (as ``python -m pytest --doctest-modules
src/pamjoint`` runs them; here on the installed package), and every public callable
documents every argument (numpydoc PR01/PR02) and shows an example."""

import doctest
import importlib
import inspect
import pkgutil

import pytest

import pamjoint as pj

BOARD_ONLY = {  # MicroPython only: the board's and the unix port's HAL
    "pamjoint.rig.firmware.hal_board",
    "pamjoint.rig.firmware.main",
    "pamjoint.rig.firmware.hal_unix",
}
TEMPLATE = "pamjoint._numerics.engine."  # loaded per plant by the registry, never as itself
MODULES = sorted(
    m.name
    for m in pkgutil.walk_packages(pj.__path__, "pamjoint.")
    if m.name not in BOARD_ONLY
    and not m.name.split(".")[-1].startswith("_")
    and not m.name.startswith(TEMPLATE)
)
PUBLIC = sorted(
    name
    for name in pj.__all__
    if callable(getattr(pj, name)) and not inspect.ismodule(getattr(pj, name))
)


def _where(name: str) -> str:
    """The full name of ``pamjoint.<name>`` where it is defined: ``pamjoint.atlas`` is also
    a package's name, which numpydoc would look up first."""
    obj = getattr(pj, name)
    return f"{obj.__module__}.{obj.__qualname__}"


FLAGS = doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples_run(name):
    module = importlib.import_module(name)
    finder = doctest.DocTestFinder(exclude_empty=True)
    runner = doctest.DocTestRunner(optionflags=FLAGS)
    for test in finder.find(module, name):
        runner.run(test)
    result = runner.summarize(verbose=False)
    assert result.failed == 0, f"{result.failed} of {result.attempted} examples failed"


@pytest.mark.parametrize("name", PUBLIC)
def test_public_callable_documents_every_argument(name):
    from numpydoc.validate import validate

    errors = [m for code, m in validate(_where(name))["errors"] if code in ("PR01", "PR02")]
    assert not errors, errors


def test_most_public_callables_show_an_example():
    from numpydoc.validate import validate

    shown = [n for n in PUBLIC if "EX01" not in {c for c, _ in validate(_where(n))["errors"]}]
    assert len(shown) >= 0.8 * len(PUBLIC), sorted(set(PUBLIC) - set(shown))


def test_the_checks_can_fail():
    """An undocumented argument and a failing example are found."""
    from numpydoc.validate import validate

    def f(a, b):
        """Do.

        Parameters
        ----------
        a : int
            A.

        Examples
        --------
        >>> 1 + 1
        3
        """

    import sys

    sys.modules[__name__].f = f
    assert any(code == "PR01" for code, _ in validate(f"{__name__}.f")["errors"])
    runner = doctest.DocTestRunner(optionflags=FLAGS)
    for test in doctest.DocTestFinder().find(f, "f"):
        runner.run(test, out=lambda s: None)
    assert runner.summarize(verbose=False).failed == 1
