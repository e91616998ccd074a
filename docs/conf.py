"""Sphinx configuration: ``python -m sphinx docs docs/_build`` builds the documentation
(the pages in this folder, the worked examples and the API reference from the
docstrings)."""

import importlib.metadata

project = "pamjoint"
author = "the pamjoint developers"
copyright = "2026, the pamjoint developers"
release = importlib.metadata.version("pamjoint")
version = release

extensions = [
    "myst_parser",
    "numpydoc",
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.mathjax",
    "sphinx.ext.viewcode",
]
source_suffix = {".md": "markdown", ".rst": "restructuredtext"}
exclude_patterns = ["_build"]
myst_heading_anchors = 3
numpydoc_show_class_members = False
# every argument documented, none extra: checked on the public API, pamjoint.__all__
# (tests/test_doctests.py checks the same; the modules' other members are not yet held to it)
numpydoc_validation_checks = {"PR01", "PR02", "PR10"}


def _public_names():
    import inspect
    import re

    import pamjoint

    names = []
    for name in pamjoint.__all__:
        obj = getattr(pamjoint, name)
        if callable(obj) and not inspect.ismodule(obj):
            names.append(re.escape(f"{obj.__module__}.{obj.__qualname__}"))
    return names


numpydoc_validation_exclude = {rf"^(?!({'|'.join(_public_names())})$)"}
autodoc_default_options = {"members": True, "undoc-members": False}
autodoc_typehints = "none"
html_theme = "alabaster"
html_title = f"pamjoint {release}"
suppress_warnings = ["myst.header"]
