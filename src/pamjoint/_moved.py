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
import types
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
}
# an old module split in several: its names are found in each, in this order
SPLIT = {"walking": ("model.walkers", "analysis.gait", "atlas.gaits")}


def new_home(name: str) -> str | None:
    """Where the old module ``pamjoint.<old>`` has gone (its new name, or the names of the
    modules it was split in), else None."""
    package, _, old = name.partition(".")
    if package != "pamjoint" or (old not in MOVED and old not in SPLIT):
        return None
    if old in SPLIT:
        parts = [f"pamjoint.{p}" for p in SPLIT[old]]
        return ", ".join(parts[:-1]) + " and " + parts[-1]
    return f"pamjoint.{MOVED[old]}"


def moved_module(name: str):
    """The module ``name`` has moved to, imported, with the warning that says where (for
    a split module, a module that finds each name in the parts)."""
    warnings.warn(
        f"{name} has moved to {new_home(name)}; the old name goes in pamjoint 0.2",
        DeprecationWarning,
        stacklevel=3,
    )
    old = name.partition(".")[2]
    if old in MOVED:
        return importlib.import_module(f"pamjoint.{MOVED[old]}")
    parts = [importlib.import_module(f"pamjoint.{p}") for p in SPLIT[old]]
    view = types.ModuleType(name, f"{name}: moved to {new_home(name)}.")

    def find(attribute):
        for part in parts:
            if hasattr(part, attribute):
                return getattr(part, attribute)
        raise AttributeError(f"module {name!r} has no attribute {attribute!r}")

    view.__getattr__ = find
    return view


class _Loader(importlib.abc.Loader):
    def create_module(self, spec):
        module = moved_module(spec.name)
        self.own_spec = getattr(module, "__spec__", None)
        return module

    def exec_module(self, module):
        # the new module ran when it was imported; the import system has given it the old
        # name's spec, and its relative imports need its own back
        if self.own_spec is not None:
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
