"""A registry of laws (the muscle laws, the valve laws): each law one module, registered
under a name (what the joint's field and the command line take) and a tag (its code in
the kernels' parameter vector).

The kernels dispatch on the tag through functions built from the registry
(``on_register``), again at each registration until the registry is sealed: when the
first kernel set is loaded, whose compiled functions then hold the dispatch as it is. A
law from outside the package joins the kernels' cache stamp (``outside_stamp``) and the
background compiler imports its module (``outside_modules``).
"""

from __future__ import annotations

import hashlib
import importlib
import inspect
import sys
import threading
from pathlib import Path

from ..errors import ParameterError

__all__ = [
    "Registry",
    "compiled",
    "every_registry",
    "import_modules",
    "outside_modules",
    "outside_stamp",
    "seal_all",
]

_PACKAGE = Path(__file__).resolve().parent.parent
_REGISTRIES: list[Registry] = []


class _Names:
    """A registry's names, live (what a joint's field accepts)."""

    def __init__(self, registry):
        self._registry = registry

    def __iter__(self):
        return iter(self._registry.names())

    def __contains__(self, name):
        return name in self._registry._laws

    def __len__(self):
        return len(self._registry._laws)

    def __repr__(self):
        return repr(self._registry.names())


def compiled(law, attribute: str):
    """The law's compiled function ``attribute`` itself (read through an instance, a
    compiled function is bound to it as a method would be)."""
    found = inspect.getattr_static(law, attribute)
    return found.__func__ if isinstance(found, staticmethod) else found


class Registry:
    """The laws of one kind (``kind``: "muscle law"), each an instance of ``base`` with a
    ``name``, a ``tag`` and the compiled functions ``kernels``; ``field`` is the joint's
    field that names one."""

    def __init__(self, kind: str, field: str, base: type, kernels: tuple[str, ...]):
        self.kind, self.field, self.base, self.kernels = kind, field, base, kernels
        self._laws: dict[str, object] = {}
        self._lock = threading.RLock()
        self._sealed = False
        self._listeners: list = []
        self._outside_stamp: list[str] = []
        self.names_view = _Names(self)
        _REGISTRIES.append(self)

    def register(self, law):
        """Register ``law`` under its name; returns it (the one registered when the same
        class registers again, as a module imported twice does). Refused: not a
        ``base``, a compiled function missing, a name or tag taken, or the registry
        sealed."""
        if not isinstance(law, self.base):
            raise TypeError(f"a {self.kind} must be a {self.base.__name__}, got {law!r}")
        missing = [k for k in self.kernels if not hasattr(compiled(law, k), "py_func")]
        if missing:
            raise TypeError(f"the {self.kind} {law.name!r} has no compiled {', '.join(missing)}")
        with self._lock:
            known = self._laws.get(law.name)
            if known is not None and type(known) is type(law):
                return known
            if known is not None:
                raise ValueError(f"a {self.kind} named {law.name!r} is registered")
            if law.tag < 0 or any(m.tag == law.tag for m in self._laws.values()):
                raise ValueError(f"{self.kind} tag {law.tag} is taken or negative")
            if self._sealed:
                raise RuntimeError(
                    f"register the {self.kind} {law.name!r} before the first computation "
                    f"(the kernels are loaded)"
                )
            self._laws[law.name] = law
            for listener in self._listeners:
                listener(self.laws())
        return law

    def on_register(self, listener) -> None:
        """Call ``listener(laws)`` now and at each registration."""
        with self._lock:
            self._listeners.append(listener)
            listener(self.laws())

    def law(self, name: str):
        """The registered law ``name``."""
        try:
            return self._laws[name]
        except KeyError:
            raise ParameterError(
                f"{self.field} must be one of {', '.join(self.names())}, got {name!r}"
            ) from None

    def laws(self) -> list:
        """Every registered law, by tag."""
        return sorted(self._laws.values(), key=lambda m: m.tag)

    def names(self) -> tuple[str, ...]:
        """The registered laws' names, by tag."""
        return tuple(m.name for m in self.laws())

    def seal(self) -> None:
        """No more laws: a kernel set is being loaded."""
        with self._lock:
            self._sealed = True

    def outside_modules(self) -> list[str]:
        """The modules of the registered laws from outside the package."""
        found = []
        for m in self._laws.values():
            path = getattr(sys.modules.get(type(m).__module__), "__file__", None)
            if path and not Path(path).resolve().is_relative_to(_PACKAGE):
                found.append(type(m).__module__)
        return found

    def outside_stamp(self) -> str:
        """sha256 over the sources of the laws from outside the package ("" for none)."""
        if self._outside_stamp:
            return self._outside_stamp[0]
        modules = self.outside_modules()
        h = hashlib.sha256()
        for name in modules:
            h.update(name.encode())
            h.update(Path(sys.modules[name].__file__).read_bytes())
        stamp = h.hexdigest() if modules else ""
        if self._sealed:  # no law joins now: the stamp stands for the process
            self._outside_stamp.append(stamp)
        return stamp


def every_registry() -> list[Registry]:
    """The registries made so far (the muscle laws', the valve laws')."""
    return list(_REGISTRIES)


def seal_all() -> None:
    """Seal every registry (a kernel set is being loaded)."""
    for r in _REGISTRIES:
        r.seal()


def outside_modules() -> list[str]:
    """Every registry's laws from outside the package."""
    return [m for r in _REGISTRIES for m in r.outside_modules()]


def outside_stamp() -> str:
    """Every registry's :meth:`Registry.outside_stamp`, joined."""
    return "".join(r.outside_stamp() for r in _REGISTRIES)


def import_modules(modules) -> None:
    """Import law modules by name (the background compiler, for its parent's laws)."""
    for name in modules:
        importlib.import_module(name)
