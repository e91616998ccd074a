"""The ``pamjoint`` command line: thin commands over the library, one module per family of
commands (:mod:`._base` holds the group, the shared options, the error mapping and the
output helpers).

Every quantity takes a unit (``150kPa``, ``100ms``, ``10deg``, ``20mm``, ``30deg/s``); a plain
number is in the SI unit its ``--help`` names. Bad input ends with one line on stderr and
exit code 2; a setting the model has no answer for (no cycle, no convergence, an
unreachable target, a run stopped at the model's limit) with one line and exit code 1.
"""

from . import atlas, cycle, design, explore, files, kernels, maps, rig, run, walk  # noqa: F401 - they register
from ._base import QuantityParam, main, program

__all__ = ["main", "program", "QuantityParam"]
