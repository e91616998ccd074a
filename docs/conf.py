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
numpydoc_validation_checks = set()
autodoc_default_options = {"members": True, "undoc-members": False}
autodoc_typehints = "none"
html_theme = "alabaster"
html_title = f"pamjoint {release}"
suppress_warnings = ["myst.header"]
