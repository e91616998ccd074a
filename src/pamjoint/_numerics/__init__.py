"""The compiled numerics: integrator, events, plants and the cycle machinery.

numba caches each compiled function keyed on its own source file only, so a cached
kernel would survive a change of a function it calls from another file (an edit, or an
upgrade of the package that changes one module). Every kernel here is therefore cached
under one stamp: the hash of all the sources the kernels are built from.
"""

import functools
import hashlib
from pathlib import Path

from numba.core import caching as _caching

_PACKAGE = Path(__file__).resolve().parent.parent
_KERNEL_SOURCES = ("_numerics/*.py", "muscle.py", "valve.py", "status.py")
_NOT_COMPILED = ("pack.py",)  # Python only: an edit there needs no recompilation


@functools.lru_cache(maxsize=1)
def kernel_stamp() -> str:
    """sha256 over every source file the compiled kernels depend on."""
    h = hashlib.sha256()
    for pattern in _KERNEL_SOURCES:
        for path in sorted(_PACKAGE.glob(pattern)):
            if path.name in _NOT_COMPILED:
                continue
            h.update(path.name.encode())
            h.update(path.read_bytes())
    return h.hexdigest()


def _ours(py_file) -> bool:
    try:
        return Path(py_file).resolve().is_relative_to(_PACKAGE)
    except (OSError, ValueError):
        return False


class _UserProvidedLocator(_caching.UserProvidedCacheLocator):  # NUMBA_CACHE_DIR set
    def get_source_stamp(self):
        return kernel_stamp()

    @classmethod
    def from_function(cls, py_func, py_file):
        return super().from_function(py_func, py_file) if _ours(py_file) else None


class _InTreeLocator(_caching.InTreeCacheLocator):
    def get_source_stamp(self):
        return kernel_stamp()

    @classmethod
    def from_function(cls, py_func, py_file):
        return super().from_function(py_func, py_file) if _ours(py_file) else None


class _UserWideLocator(_caching.UserWideCacheLocator):
    def get_source_stamp(self):
        return kernel_stamp()

    @classmethod
    def from_function(cls, py_func, py_file):
        return super().from_function(py_func, py_file) if _ours(py_file) else None


_noticed = False


def kernels_cached(entry=None) -> bool:
    """True when the kernel ``entry`` (a compiled function; the atlas's by default) is in
    numba's cache for the current sources (unknown counts as cached: then nothing is
    said)."""
    try:
        if entry is None:
            from .cycles import solve_path as entry
        return bool(entry._cache._cache_file._load_index())
    except Exception:  # noqa: BLE001 - numba's internals moved: stay quiet
        return True


def notice_first_compile(entry=None) -> None:
    """Say on stderr, once, that the first use compiles the kernels (a pause of 15-20 s):
    when the kernel the caller enters by, ``entry``, is not cached yet."""
    global _noticed
    if _noticed:
        return
    _noticed = True
    if not kernels_cached(entry):
        import sys

        print(
            "pamjoint: compiling the numerical kernels (once: they are cached for later "
            "runs); this takes 15-20 s",
            file=sys.stderr,
            flush=True,
        )


def kernel(fn=None, **extra):
    """The decorator of every compiled function: cached, GIL released, and divisions
    without Python's zero check (a kernel checks its results for non-finite values)."""
    from numba import njit

    opts = {"cache": True, "nogil": True, "error_model": "numpy", **extra}
    return njit(**opts) if fn is None else njit(**opts)(fn)


_impl = _caching.CacheImpl
for _cls in (_UserWideLocator, _InTreeLocator, _UserProvidedLocator):
    if _cls not in _impl._locator_classes:
        _impl._locator_classes.insert(0, _cls)
