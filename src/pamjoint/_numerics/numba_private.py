"""Every use pamjoint makes of numba's private API, in one place: numba's public API does
not give a cache stamped by more than one source file, a key of a call's argument types
as cheap as numba's own dispatch, loading one signature from the cache without compiling
it when it is missing, the compiler lock, a cache that survives a damaged file, nor a
compiled function that refuses to be called from Python without its CPython wrapper.
``tests/test_tiers.py`` tests each entry point against the numba installed;
``pyproject.toml`` pins numba to the versions tested (``.ci/numba-range`` runs those tests
on the lowest and the highest). This module is Python only, outside the kernels' stamp.
"""

from __future__ import annotations

import os
import pickle
import sys
import threading
import types

from numba._dispatcher import compute_fingerprint
from numba.core import caching as _caching
from numba.core import config
from numba.core.compiler_lock import global_compiler_lock
from numba.core.registry import CPUDispatcher

__all__ = [
    "CACHE_LOCATORS",
    "compiler_lock",
    "guard_cache_files",
    "has_cached",
    "compiled_function",
    "install_locators",
    "load_cached",
    "python_face",
    "type_key",
]

compiler_lock = global_compiler_lock  # numba's lock around every compilation
# numba's ways of finding a cache folder: NUMBA_CACHE_DIR, beside the source, per user
# (older numba, 0.61 for one, names them with a leading underscore)
CACHE_LOCATORS = tuple(
    getattr(_caching, name, None) or getattr(_caching, f"_{name}")
    for name in ("UserProvidedCacheLocator", "InTreeCacheLocator", "UserWideCacheLocator")
)


def install_locators(mixin) -> list[type]:
    """numba's cache locators with ``mixin`` (get_source_stamp, get_disambiguator,
    from_function) in front, registered ahead of numba's own, in numba's order (returned
    in that order)."""
    made = [
        type(f"_Stamped{base.__name__}", (mixin, base), {"__doc__": base.__doc__})
        for base in CACHE_LOCATORS
    ]
    registered = _caching.CacheImpl._locator_classes
    registered[:] = made + [c for c in registered if not c.__name__.startswith("_Stamped")]
    return made


class _Internal(CPUDispatcher):
    """A compiled function built without numba's CPython wrapper (``no_cpython_wrapper``):
    other compiled functions call it natively; numba's own call from Python would jump to
    a null pointer, so a call from Python goes to :func:`python_face` instead."""

    def __call__(self, *args, **kwargs):
        return python_face(self)(*args, **kwargs)


_FACES_LOCK = [threading.Lock()]  # made anew in a forked child (a thread may hold it)
os.register_at_fork(after_in_child=lambda: _FACES_LOCK.__setitem__(0, threading.Lock()))


def compiled_function(fn, options: dict, cache: bool):
    """``fn`` compiled by numba with ``options`` (``cache``: in numba's cache). Asked for
    no CPython wrapper (``no_cpython_wrapper``), a dispatcher that sends a call from
    Python to its twin (:func:`python_face`); ``NUMBA_DISABLE_JIT=1``: ``fn`` itself, as
    numba's decorators give."""
    if config.DISABLE_JIT:
        return fn
    internal = options.get("no_cpython_wrapper", False)
    disp = (_Internal if internal else CPUDispatcher)(py_func=fn, locals={}, targetoptions=options)
    if cache:
        disp.enable_caching()
    disp._cached = cache
    return disp


def python_face(disp):
    """What Python calls for the compiled function ``disp``: ``disp`` itself, or for one
    built without the CPython wrapper by :func:`compiled_function` its twin with it (made
    once, the same source; its own entries in numba's cache, ``<function>.python``)."""
    if not isinstance(disp, _Internal):
        return disp
    face = disp.__dict__.get("_python_face")
    if face is None:
        with _FACES_LOCK[0]:
            face = disp.__dict__.get("_python_face")
            if face is None:
                py = disp.py_func
                twin = types.FunctionType(
                    py.__code__, py.__globals__, py.__name__, py.__defaults__, py.__closure__
                )
                twin.__qualname__ = f"{py.__qualname__}.python"
                twin.__doc__ = py.__doc__
                options = {k: v for k, v in disp.targetoptions.items() if k != "no_cpython_wrapper"}
                face = CPUDispatcher(py_func=twin, locals={}, targetoptions=options)
                if getattr(disp, "_cached", False):
                    face.enable_caching()
                disp.__dict__["_python_face"] = face
    return face


def has_cached(entry) -> bool:
    """True when the compiled function ``entry``'s cache index holds anything for the
    current sources (True too if numba's internals moved: say nothing rather than guess)."""
    entry = python_face(entry)
    try:
        return bool(entry._cache._cache_file._load_index())
    except AttributeError:
        return True


def type_key(args) -> tuple | None:
    """A key of the argument types of a call, as numba's dispatcher computes it for its
    own lookup (about 0.3 us an argument); None for a value numba has no fingerprint of."""
    try:
        return tuple(map(compute_fingerprint, args))
    except (NotImplementedError, ValueError, TypeError):  # numba types it the slow way
        return None


def load_cached(kernel, sig) -> bool:
    """Load ``kernel`` for the argument types ``sig`` from numba's cache if it is there
    (numba's Dispatcher.compile without its fallback of compiling); True if ``kernel``
    now has that signature."""
    kernel = python_face(kernel)
    if sig in kernel.overloads:
        return True
    with global_compiler_lock:
        cres = kernel._cache.load_overload(sig, kernel.targetctx)
        if cres is None:
            return False
        if not cres.objectmode:
            kernel.targetctx.insert_user_function(cres.entry_point, cres.fndesc, [cres.library])
        kernel.add_overload(cres)
    return True


# what a damaged file of numba's cache raises when it is read back
_DAMAGE = (pickle.UnpicklingError, EOFError, ValueError, TypeError, AttributeError,
           IndexError, KeyError, ImportError, MemoryError)  # fmt: skip
_said = threading.Lock()
_SET_ASIDE: list[str] = []


def _set_aside(path, exc) -> None:
    """Move a damaged cache file out of numba's way (numba then compiles the kernel again
    and writes it anew) and say so, once per file."""
    target = f"{path}.damaged"
    try:
        os.replace(path, target)
    except OSError:
        target = None
    with _said:
        if str(path) in _SET_ASIDE:
            return
        _SET_ASIDE.append(str(path))
    where = f"set aside as {target}" if target else "left (it cannot be moved)"
    print(
        f"pamjoint: a file of numba's cache could not be read ({type(exc).__name__}: "
        f"{str(exc)[:80]}): {where}; its kernels compile again",
        file=sys.stderr,
        flush=True,
    )


def guard_cache_files() -> None:
    """A damaged index or data file of numba's cache (a truncated write, a bad disk) is
    set aside and rebuilt, with one line on stderr, instead of failing every call."""
    cls = _caching.IndexDataCacheFile
    if getattr(cls, "_pamjoint_guarded", False):
        return
    load_index, load_data = cls._load_index, cls._load_data

    def _load_index(self):
        try:
            return load_index(self)
        except _DAMAGE as exc:
            _set_aside(self._index_path, exc)
            return {}

    def _load_data(self, name):
        try:
            return load_data(self, name)
        except _DAMAGE as exc:
            _set_aside(self._data_path(name), exc)
            raise OSError("damaged cache data") from None  # numba: as if removed

    cls._load_index, cls._load_data = _load_index, _load_data
    cls._pamjoint_guarded = True
