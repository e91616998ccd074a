"""The plants the kernels know, and the kernel set compiled for each one in use.

A plant is one module that defines every hook of :data:`HOOKS` as a compiled function
(``@kernel``) with the signature given there, and is registered once under an integer
tag (the ``par[P_PLANT]`` its parameter vectors carry). The machinery in this directory
(``plants.py``, ``integrator.py``, ``cycles.py``) is a template: :func:`kernels` loads it
once more for each plant asked for, as the package ``pamjoint._numerics.engine_<name>``
whose ``model`` module is the plant's, so numba types, optimises and caches the machinery
with that plant's functions and no other's. A set is compiled on its first call and
cached on its own (the cache locator adds the set's name to numba's file names and the
plant's source to its stamp).

Import the machinery through :func:`kernels` / :func:`kernels_for`, never directly:
``pamjoint._numerics.engine.integrator`` has no plant to call.
"""

from __future__ import annotations

import importlib
import re
import sys
import threading
import types
from pathlib import Path

import numpy as np

from ..layout import (
    P_PLANT,
    PLANT_JOINT,
    PLANT_KNEED_WALKER,
    PLANT_PNEUMATIC_WALKER,
    PLANT_SIMPLEST_WALKER,
)

_TEMPLATE = Path(__file__).resolve().parent
_PREFIX = "pamjoint._numerics.engine_"

# name: (signature, what it does); the machinery calls each hook this way
HOOKS = {
    "rhs": (
        "(x, par, mode, n, dx, jw)",
        "dx/dt of x[:n]; n > nbase: Jacobian in jw and the variational columns",
    ),
    "events": ("(x, f, par, mode, g, gd)", "every event's g (fires falling through 0) and dg/dt"),
    "action": (
        "(k) -> (act, arg)",
        "what event k does: an ACT_* code of the layout and its argument",
    ),
    "initial_mode": ("(x, par) -> int", "the mode at x with the valve closed"),
    "valve_mode": (
        "(x, par, mode, on) -> int",
        "the mode at x with the valve opened (on) or closed",
    ),
    "lift": (
        "(y, x, nbase, ncols)",
        "the state at section coordinates y, d x / d y as the first ncols columns",
    ),
    "reset": (
        "(x, par, nbase, ncols)",
        "the jump at the section on x and its columns (run when par[P_RESET])",
    ),
    "leaves_section": (
        "(x, f, gd0) -> bool",
        "True where the flow leaves the section the way a period starts",
    ),
    "section_gradient": ("(grad, nd)", "d g_0 / d x of the section event"),
    "relaxation_rate": (
        "(x, par, mode) -> float",
        "the fastest relaxation rate at x [1/s] (0: nothing stiff)",
    ),
    "is_slack": ("(mode) -> bool", "True when a muscle of the plant is slack in this mode"),
    "jump": (
        "(k, x, par, mode, n, ws) -> int",
        "an ACT_JUMP event k's impact on x and its columns; the new mode "
        "(variational.no_jump where there is none)",
    ),
}

_PLANTS: dict[int, str] = {  # tag: the plant's module
    PLANT_JOINT: "pamjoint._numerics.joint_plant",
    PLANT_SIMPLEST_WALKER: "pamjoint._numerics.simplest_walker",
    PLANT_PNEUMATIC_WALKER: "pamjoint._numerics.compass_walker",
    PLANT_KNEED_WALKER: "pamjoint._numerics.kneed_walker",
}
_SETS: dict[int, types.ModuleType] = {}
_PARTS = ("plants", "integrator", "cycles")  # the machinery, loaded once for each plant
# a set's name: the (source file, module) its functions' cache stamps are made from
_ORIGINS: dict[str, tuple] = {}
_LOCK = threading.RLock()


class PlantError(TypeError):
    """A plant module that does not implement the protocol, or a tag nobody registered."""


def missing_hooks(module) -> list[str]:
    """The hooks of :data:`HOOKS` that ``module`` does not define as a compiled function."""
    return [h for h in HOOKS if not hasattr(getattr(module, h, None), "py_func")]


def register(tag: int, module: str | types.ModuleType) -> int:
    """Register the plant ``module`` (a module or its import name) under ``tag``; returns
    the tag. Refused: a module missing a hook, a tag taken by another module."""
    name = module if isinstance(module, str) else module.__name__
    mod = importlib.import_module(name)
    missing = missing_hooks(mod)
    if missing:
        raise PlantError(f"plant module {name} lacks the hooks {', '.join(missing)}")
    with _LOCK:
        if _PLANTS.get(tag, name) != name:
            raise PlantError(f"plant tag {tag} is taken by {_PLANTS[tag]}")
        _PLANTS[tag] = name
    return tag


def plants() -> dict[int, str]:
    """{tag: plant module name} of every registered plant."""
    return dict(_PLANTS)


def _set_name(tag: int, module_name: str) -> str:
    return f"{_PREFIX}{tag}_{re.sub(r'[^0-9A-Za-z]', '_', module_name.rsplit('.', 1)[-1])}"


def kernels(tag: int) -> types.ModuleType:
    """The kernel set compiled for the plant registered under ``tag``: a package with
    ``plants``, ``integrator`` and ``cycles`` (compiled on first call, then cached)."""
    tag = int(tag)
    found = _SETS.get(tag)
    if found is not None:
        return found
    with _LOCK:
        if tag in _SETS:
            return _SETS[tag]
        if tag not in _PLANTS:
            known = ", ".join(f"{t} ({m})" for t, m in sorted(_PLANTS.items()))
            raise PlantError(f"no plant is registered under tag {tag} (known: {known})")
        from ...model.registry import seal_all

        seal_all()  # the plant's functions are compiled with the laws' dispatch as it is
        model = importlib.import_module(_PLANTS[tag])
        missing = missing_hooks(model)
        if missing:
            raise PlantError(f"plant module {model.__name__} lacks the hooks {', '.join(missing)}")
        name = _set_name(tag, model.__name__)
        _ORIGINS[name.rsplit(".", 1)[-1]] = (
            *((str(_TEMPLATE / f"{part}.py"), f"{__name__}.{part}") for part in _PARTS),
            (str(Path(model.__file__).resolve()), model.__name__),
        )
        package = types.ModuleType(name, f"The kernel set of the plant {model.__name__}.")
        package.__path__ = [str(_TEMPLATE)]
        package.__package__ = name
        package.model = model
        package.tag = tag
        sys.modules[name] = package
        sys.modules[f"{name}.model"] = model
        for part in _PARTS:
            setattr(package, part, importlib.import_module(f"{name}.{part}"))
        _SETS[tag] = package
        return package


def kernels_for(par):
    """The kernel set of the plant a parameter vector (or the first of its rows) names, as
    the Python side calls it: tiered (:mod:`pamjoint._numerics.tiers`: interpreted until
    numba has compiled it, in a background process)."""
    from ..tiers import tiered

    return tiered(kernels(np.asarray(par).reshape(-1)[P_PLANT]))


def set_origins(module_name: str) -> tuple | None:
    """The (source file, module) pairs whose sources, with the kernel sources they import,
    stamp the cache of the kernel set a compiled function belongs to (by its module's
    name): the machinery's and the plant's; None for a function of no set."""
    if not module_name.startswith(_PREFIX):
        return None
    return _ORIGINS.get(module_name[len("pamjoint._numerics.") :].split(".", 1)[0])
