"""The compiled numerics: integrator, events, plants and the cycle machinery.

numba caches each compiled function keyed on its own source file only, so a cached
kernel would survive a change of a function it calls from another file (an edit, or an
upgrade of the package that changes one module). Every kernel here is therefore cached
under the hash of its own sources: its file and every kernel source it imports,
transitively (a plant's kernel set: the machinery's and its plant's), so an edit of one
plant invalidates that plant's kernels only.
"""

import functools
import hashlib
import json
import re
import sys
import threading
from pathlib import Path

from numba.core import event as _event

from . import numba_private

_PACKAGE = Path(__file__).resolve().parent.parent
_KERNEL_SOURCES = (
    "_numerics/*.py",
    "_numerics/engine/*.py",
    "model/muscle/*.py",
    "model/valve/*.py",
)
# Python only: an edit there needs no recompilation
_NOT_COMPILED = (
    "_numerics/pack.py",
    "_numerics/engine/__init__.py",
    "_numerics/numba_private.py",
)


def kernel_sources(root: Path = _PACKAGE) -> list[Path]:
    """Every source file the compiled kernels may depend on (under the package ``root``)."""
    found = []
    for pattern in _KERNEL_SOURCES:
        for path in sorted(root.glob(pattern)):
            if path.relative_to(root).as_posix() not in _NOT_COMPILED:
                found.append(path)
    return found


def _stamp(paths, root) -> str:
    h = hashlib.sha256()
    for path in paths:
        relative = path.relative_to(root).as_posix() if path.is_relative_to(root) else path.name
        h.update(relative.encode())
        h.update(path.read_bytes())
    return h.hexdigest()


@functools.lru_cache(maxsize=1)
def kernel_stamp() -> str:
    """sha256 over every source file the compiled kernels depend on (what the benchmarks'
    results are stamped with)."""
    return _stamp(kernel_sources(), _PACKAGE)


_IMPORT = re.compile(
    r"^[ \t]*(?:from[ \t]+(\.*)([\w.]*)[ \t]+import[ \t]+(\([^)]*\)|[^\n]*)|import[ \t]+([^\n]*))",
    re.M,
)


def _imported(path: Path, module: str) -> set[str]:
    """The names of the modules (and of the names in them) that the source ``path`` of
    ``module`` imports anywhere, relative imports resolved. Read by a pattern (a parse of
    every source would add a tenth of a second to each process's start): text that only
    looks like an import adds a file to a stamp, never takes one away."""
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    names = set()
    for dots, base, what, plain in _IMPORT.findall(path.read_text()):
        if plain:
            names.update(n.split()[0] for n in _names(plain))
            continue
        if dots:
            up = package.rsplit(".", len(dots) - 1)[0] if len(dots) > 1 else package
            base = f"{up}.{base}" if base else up
        names.add(base)
        names.update(f"{base}.{n.split()[0]}" for n in _names(what))
    return names


def _names(text: str) -> list[str]:
    """The names of an import's list (parentheses, comments and ``as`` dropped)."""
    text = re.sub(r"#[^\n]*", "", text).strip("() \t\n")
    return [n.strip() for n in text.split(",") if n.strip()]


def _file_of(name: str, root: Path) -> Path | None:
    """The source of the module ``pamjoint.<...>`` under ``root``, if there is one."""
    head, _, rest = name.partition(".")
    if head != "pamjoint" or not rest:
        return None  # other packages, and pamjoint's own __init__ (Python only)
    base = root.joinpath(*rest.split("."))
    for path in (base.with_suffix(".py"), base / "__init__.py"):
        if path.is_file():
            return path
    return None


def _module_of(path: Path, root: Path) -> str:
    parts = path.relative_to(root).with_suffix("").parts
    return ".".join(("pamjoint", *(parts[:-1] if parts[-1] == "__init__" else parts)))


def sources_of(origins, root: Path = _PACKAGE) -> list[Path]:
    """The kernel sources compiled functions defined in ``origins`` ((source file, module
    name) pairs) depend on: those files, and every kernel source (:func:`kernel_sources`)
    they import, transitively; a package of laws (``model/muscle/``) brings every module
    of it, which it imports by listing its folder."""
    allowed = set(kernel_sources(root))
    seen, todo = set(), [(Path(f), m) for f, m in origins]
    while todo:
        path, module = todo.pop()
        if path in seen:
            continue
        seen.add(path)
        found = [_file_of(name, root) for name in _imported(path, module)]
        if path.name == "__init__.py" and "_numerics" not in path.relative_to(root).parts:
            found += sorted(path.parent.glob("*.py"))  # a package of laws imports them all
        for f in found:
            if f is not None and f in allowed and f not in seen:
                todo.append((f, _module_of(f, root)))
    return sorted(seen)


@functools.cache
def sources_stamp(origins: tuple, root: Path = _PACKAGE) -> str:
    """sha256 over :func:`sources_of` ``origins``: what a compiled function's cache is
    stamped with, so that it is invalidated by its own sources and no others."""
    return _stamp(sources_of(origins, root), root)


def _ours(py_file) -> bool:
    try:
        return Path(py_file).resolve().is_relative_to(_PACKAGE)
    except (OSError, ValueError):
        return False


class _KernelSetLocator:
    """Our cache locators: the stamp of all the kernels' sources; a function of a plant's
    kernel set (the machinery loaded once per plant, see :mod:`.engine`) is filed under
    its set's name, and its stamp adds the plant's source."""

    _set = ""
    _origin = ()

    def get_source_stamp(self):
        from ..model.registry import outside_stamp
        from .engine import set_origins

        origins = set_origins(self._set) if self._set else None
        return sources_stamp(self._origin if origins is None else origins) + outside_stamp()

    def get_disambiguator(self):
        base = super().get_disambiguator()
        return f"{base}.{self._set.split('.')[2]}" if self._set else base

    @classmethod
    def from_function(cls, py_func, py_file):
        if not _ours(py_file):
            return None
        locator = super().from_function(py_func, py_file)
        if locator is not None:
            locator._origin = ((str(Path(py_file).resolve()), py_func.__module__),)
            if py_func.__module__.startswith("pamjoint._numerics.engine_"):
                locator._set = py_func.__module__
        return locator


_TIMES = _PACKAGE / "first_compile.json"  # written by benchmarks/bench_compile.py --save
_noticed = threading.Event()


def kernels_cached(entry) -> bool:
    """True when the compiled function ``entry`` is in numba's cache for the current
    sources. A plain Python function is refused (it has no cache to ask)."""
    if getattr(entry, "_cache", None) is None:
        raise TypeError(f"{entry!r} is not a compiled kernel")
    return numba_private.has_cached(entry)


@functools.lru_cache(maxsize=1)
def first_compile_times() -> dict | None:
    """What ``benchmarks/bench_compile.py --save`` measured for the current kernels:
    ``{"seconds": {entry kernel: s}, "machine": ..., "date": ..., "stamp": ...}``, the
    first call of each entry kernel in a fresh process with an empty cache; None when
    it was measured for other sources."""
    try:
        data = json.loads(_TIMES.read_text())
    except (OSError, ValueError):
        return None
    return data if data.get("stamp") == kernel_stamp() else None


def entry_name(py_func) -> str:
    """How the first-compile times name a way into the kernels: the function, and for a
    function of a plant's kernel set that plant's module (``"solve_path (joint_plant)"``)."""
    module = py_func.__module__
    if module.startswith("pamjoint._numerics.engine_"):
        return f"{py_func.__name__} ({module.split('.')[2].split('_', 2)[2]})"
    return py_func.__name__


def compile_notice(entry: str) -> str:
    """The line said before the first compilation of a process, which enters by the
    kernel named ``entry``."""
    data = first_compile_times()
    if data is None:
        how_long = "this takes a while (not measured for this version)"
    else:
        seconds = data["seconds"].get(entry, max(data["seconds"].values()))
        how_long = f"about {seconds:.0f} s (measured on {data['machine']})"
    return (
        "pamjoint: compiling the numerical kernels (once: later runs load them from the "
        f"cache); {how_long}"
    )


class _CompileNotice(_event.Listener):
    """numba announces each compilation it cannot load from the cache: the first one of
    one of pamjoint's kernels in a process (the entry the call goes in by; the kernels
    it calls compile inside it) is said on stderr before the wait."""

    def on_start(self, event):
        fn = getattr(event.data.get("dispatcher"), "py_func", None)
        if fn is None or _noticed.is_set() or not _ours(fn.__code__.co_filename):
            return
        _noticed.set()
        print(compile_notice(entry_name(fn)), file=sys.stderr, flush=True)

    def on_end(self, event):
        pass


_event.register("numba:compile", _CompileNotice())


def kernel(fn=None, *, python: bool = False, **extra):
    """The decorator of every compiled function: cached, GIL released, divisions without
    Python's zero check (a kernel checks its results for non-finite values), and, unless
    ``python`` (a way in that Python calls, and compiled functions too), no CPython
    wrapper: compiled functions call it natively, and a call from Python goes to its twin
    with the wrapper (:func:`numba_private.python_face`, compiled on its first such
    call)."""
    cache = extra.pop("cache", True)
    # the wrapper (unboxing each argument, boxing the result) was a sixth of a plant's
    # compile time when each of a set's 80 compiled functions had one
    options = {"nopython": True, "nogil": True, "error_model": "numpy", **extra}
    if not python:
        options["no_cpython_wrapper"] = True

    def compiled(f):
        return numba_private.compiled_function(f, options, cache)

    return compiled if fn is None else compiled(fn)


_UserProvidedLocator, _InTreeLocator, _UserWideLocator = numba_private.install_locators(
    _KernelSetLocator
)
numba_private.guard_cache_files()
