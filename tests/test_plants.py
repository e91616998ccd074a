"""The plant protocol: every registered plant implements every hook, an incomplete plant
or an unknown tag is refused, and each plant's kernel set is compiled and cached on its
own (a joint's cycle compiles no walker)."""

import subprocess
import sys
import types

import pytest

from pamjoint._numerics import _UserWideLocator, kernel
from pamjoint._numerics import layout as L
from pamjoint._numerics.engine import (
    HOOKS,
    PlantError,
    kernels,
    kernels_for,
    missing_hooks,
    plants,
    register,
)


def test_every_registered_plant_implements_every_hook():
    registered = plants()
    builtin = {L.PLANT_JOINT, L.PLANT_SIMPLEST_WALKER, L.PLANT_PNEUMATIC_WALKER}
    assert builtin <= set(registered)  # and any a test registered (the spring pendulum)
    for tag, name in registered.items():
        module = __import__(name, fromlist=["rhs"])
        assert missing_hooks(module) == [], name
        package = kernels(tag)
        assert package.model is module and package.tag == tag
        for part in ("plants", "integrator", "cycles"):
            assert getattr(package, part).__name__ == f"{package.__name__}.{part}"


def _incomplete_plant():
    module = types.ModuleType("an_incomplete_plant")
    for hook in HOOKS:
        if hook != "reset":
            setattr(module, hook, kernel(lambda *a: None))
    module.reset = lambda x, par, nbase, ncols: None  # plain Python: not a kernel
    sys.modules[module.__name__] = module
    return module


def test_a_plant_missing_a_hook_is_refused():
    module = _incomplete_plant()
    try:
        assert missing_hooks(module) == ["reset"]
        with pytest.raises(PlantError, match="lacks the hooks reset"):
            register(97, module)
        assert 97 not in plants()
    finally:
        del sys.modules[module.__name__]


def test_an_unknown_tag_is_an_error_not_a_fallback():
    with pytest.raises(PlantError, match="no plant is registered under tag 42"):
        kernels(42)
    par = [0.0] * L.NPAR
    par[L.P_PLANT] = 42.0
    with pytest.raises(PlantError, match="tag 42"):
        kernels_for(par)


def test_a_tag_taken_by_another_plant_is_refused():
    with pytest.raises(PlantError, match="taken by pamjoint._numerics.joint_plant"):
        register(L.PLANT_JOINT, "pamjoint._numerics.compass_walker")


def test_each_kernel_set_is_cached_under_its_own_name():
    """Two plants' copies of one function share its file and line: numba's cache would
    hand one plant the other's code unless each set is filed apart (and stamped with its
    plant's source)."""
    names = set()
    for tag in (L.PLANT_JOINT, L.PLANT_SIMPLEST_WALKER):
        segment = kernels(tag).integrator.segment
        locator = _UserWideLocator.from_function(
            segment.py_func, segment.py_func.__code__.co_filename
        )
        names.add(locator.get_disambiguator())
        assert ":" in locator.get_source_stamp()  # the kernels' stamp, then the plant's
    assert len(names) == 2


_JOINT_ONLY = """
import sys
import pamjoint as pj
from pamjoint._numerics import walkers
pj.find_limit_cycle(pj.Pulse(1.5e5, 0.4e5, 0.1))
prefix = "pamjoint._numerics.engine_"
sets = sorted(m for m in sys.modules if m.startswith(prefix) and m.count(".") == 2)
print(sets, walkers.compass_rhs.signatures, walkers.simplest_rhs.signatures)
"""


def test_a_joint_cycle_compiles_no_walker():
    out = subprocess.run(
        [sys.executable, "-c", _JOINT_ONLY], capture_output=True, text=True, check=True
    ).stdout
    assert out.strip() == "['pamjoint._numerics.engine_0_joint_plant'] [] []"
