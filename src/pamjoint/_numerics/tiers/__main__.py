"""The background process that compiles a process's kernels (see the package)."""

from . import _serve

_serve()
