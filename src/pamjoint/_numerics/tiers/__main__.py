"""The background process that compiles a process's kernels (see the package)."""

from . import _serve

if __name__ == "__main__":
    _serve()
