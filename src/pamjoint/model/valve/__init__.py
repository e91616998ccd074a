"""Valve laws, one module each, found through a registry: the paper's hose (:mod:`.rc`,
a linear resistance, the default) and ISO 6358 (:mod:`.iso6358`, a data sheet's valve).

A valve law gives the mass flow from a supply line into the pulsed muscle (gauge
pressures; reversed flow negative) and its derivatives. It may have pieces (ISO 6358's
laminar piece near equal pressures): the kernels integrate each piece smoothly and
switch at located events.

Adding a law
------------
A law is one module that defines a subclass of :class:`ValveLaw` and registers an
instance of it (``register(MyValve())``), giving ``name`` (the joint's ``valve``),
``tag`` (its code in the kernels' parameter vector), and three compiled functions
(``pamjoint._numerics.kernel``) reading its coefficients from ``par[P_VALVE:]``:

- ``flow(p_line, p, par, laminar)`` -> (mdot, d/d p_line, d/d p) on the piece
  ``laminar`` names;
- ``laminar(p_line, p, par)`` -> bool: the piece at these pressures;
- ``events(line, p, pdot, par, laminar, g, gd, k)``: two events, k and k+1, that fall
  through zero where the piece changes (``g = 1, gd = 0`` for a law of one piece);

with ``pack(par, joint)`` writing its coefficients (at most ``VALVE_SIZE`` from
``P_VALVE``) and ``slope(joint)``, its d mdot/d(pressure drop) near equal pressures
[kg/(s Pa)] (which sets the pressure's fastest time constant). Register before the first
computation (:mod:`pamjoint.model.registry`).

The ISO 6358 functions and constants keep their names here
(``pamjoint.model.valve.mass_flow``).
"""

from __future__ import annotations

import importlib
import pkgutil

from ..registry import Registry

__all__ = ["ValveLaw", "law", "laws", "names", "register"]


class ValveLaw:
    """A valve law as the joint and the kernels use it (the rules: "Adding a law")."""

    name: str = ""
    tag: int = -1
    flow = laminar = events = None  # compiled, see the module's docstring

    def pack(self, par, joint) -> None:
        """The law's coefficients into every row of ``par`` (none by default)."""

    def slope(self, joint) -> float:
        raise NotImplementedError

    def time_constant(self, joint) -> float:
        """The pulsed muscle's fastest pressure time constant [s]: C_M over the slope."""
        return joint.capacitance / self.slope(joint)


REGISTRY = Registry("valve law", "valve", ValveLaw, ("flow", "laminar", "events"))
NAMES = REGISTRY.names_view
register = REGISTRY.register
law = REGISTRY.law
laws = REGISTRY.laws
names = REGISTRY.names
on_register = REGISTRY.on_register

# the built-in laws: every module of this package (each registers its law)
BUILT_IN = tuple(
    importlib.import_module(f"{__name__}.{m.name}") for m in pkgutil.iter_modules(__path__)
)
from .iso6358 import (  # noqa: E402  (their names before the laws had modules)
    ISO_LAMINAR_RATIO,
    ISO_REFERENCE_DENSITY,
    ISO_REFERENCE_TEMPERATURE,
    STANDARD_NOMINAL_FLOW_PRESSURES,
    flow_coefficient,
    iso6358_flow,
    iso6358_piece,
    laminar_slope,
    mass_flow,
    sonic_conductance_from_nominal_flow,
)

__all__ += [
    "ISO_LAMINAR_RATIO",
    "ISO_REFERENCE_DENSITY",
    "ISO_REFERENCE_TEMPERATURE",
    "STANDARD_NOMINAL_FLOW_PRESSURES",
    "flow_coefficient",
    "iso6358_flow",
    "iso6358_piece",
    "laminar_slope",
    "mass_flow",
    "sonic_conductance_from_nominal_flow",
]
