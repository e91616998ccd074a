"""The modules' old import paths, kept for one release (0.2 removes them): importing one,
``import pamjoint.sweep`` or ``from pamjoint.joint import Joint``, gives the module's new
home with a :class:`DeprecationWarning` naming it. ``pamjoint.simulate`` is the function
(its module, ``pamjoint.analysis.simulate``, had the same name, and every public name of
it is in ``pamjoint``)."""

from __future__ import annotations

import importlib
import importlib.abc
import importlib.util
import sys
import warnings

MOVED = {
    "adjust": "analysis.inverse",
    "atlas_engine": "atlas.engine",
    "boundaries": "analysis.envelope",
    "branch": "analysis.continuation",
    "control": "analysis.control",
    "feedback": "analysis.feedback",
    "identify": "analysis.identify",
    "joint": "model.joint",
    "limit_cycle": "analysis.limit_cycle",
    "measurement": "model.measurement",
    "muscle": "model.muscle",
    "muscle_table": "model.muscle_table",
    "optimize": "analysis.design",
    "periodic": "analysis.periodic",
    "pneumatics": "analysis.pneumatics",
    "presets": "model.presets",
    "robustness": "analysis.robustness",
    "store": "atlas.store",
    "sweep": "atlas.atlas",
    "synthetic": "analysis.synthetic",
    "valve": "model.valve",
    "walking": "model.walking",
}


def new_home(name: str) -> str | None:
    """``pamjoint.<new>`` for an old module name ``pamjoint.<old>``, else None."""
    package, _, old = name.partition(".")
    if package != "pamjoint" or old not in MOVED:
        return None
    return f"pamjoint.{MOVED[old]}"


def moved_module(name: str):
    """The module ``name`` has moved to, imported, with the warning that says where."""
    new = new_home(name)
    warnings.warn(
        f"{name} has moved to {new}; the old name goes in pamjoint 0.2",
        DeprecationWarning,
        stacklevel=3,
    )
    return importlib.import_module(new)


class _Loader(importlib.abc.Loader):
    def create_module(self, spec):
        module = moved_module(spec.name)
        self.own_spec = module.__spec__
        return module

    def exec_module(self, module):
        # the new module ran when it was imported; the import system has given it the old
        # name's spec, and its relative imports need its own back
        module.__spec__ = self.own_spec


class _Finder(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if new_home(name) is None:
            return None
        return importlib.util.spec_from_loader(name, _Loader())


def install() -> None:
    """Put the finder of the old names on ``sys.meta_path`` (once)."""
    if not any(isinstance(f, _Finder) for f in sys.meta_path):
        sys.meta_path.append(_Finder())
