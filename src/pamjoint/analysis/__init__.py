"""What one *asks* of a model: its limit cycle, a simulation, continuation, the envelope,
robustness, the inverse (settings for a wanted swing), control, design by optimisation,
and identification from measurements.

Arrows run down: an analysis uses :mod:`pamjoint.model` and :mod:`pamjoint._numerics`,
never an atlas or an app. See ``docs/architecture.md``.
"""
