"""What a thing *is*: the joint and its parts (muscle laws, valve laws, the feedback law on
the pulse width), the walkers, and the data-sheet presets.

Arrows run down: a model uses :mod:`pamjoint._numerics` (its kernels) and the package's
leaves (errors, validate, units, outputs), never an analysis or an app. See
``docs/architecture.md``.
"""
