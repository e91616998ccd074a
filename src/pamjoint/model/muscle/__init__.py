"""McKibben muscle laws, one module each, found through a registry; and the muscle's volume.

A muscle law gives a taut muscle's force from its stretch ``u`` beyond the rest length
``L_0`` (``u = U_0 +- r theta``, eq. 6) and its gauge pressure ``P``:

- a *braid* law ``F = P g(u)``: slack where ``g <= 0`` (a fixed stretch, whatever the
  pressure);
- a law *on a cable* ``F = P g(u) + h(u)``, ``h`` the rubber's own force at zero gauge
  pressure: slack wherever ``F <= 0``, which depends on the pressure.

The laws are the modules of this package, :mod:`.chou_hannaford` (the paper's eq. 5, the
default) first: ``names()`` lists them, ``law(name)`` gives one, ``Joint(muscle_model=
name)`` chooses one (``docs/model.md`` has their equations).

Adding a law
------------
A law is one module that defines a subclass of :class:`MuscleLaw` and registers an
instance of it (``register(MyLaw())``). It gives

- ``name``: the value of ``Joint.muscle_model`` and of ``fit-muscle --model``;
- ``tag``: its code in the kernels' parameter vector (an integer no other law has);
- ``on_cable``: ``False`` for a braid law, ``True`` for one on a cable;
- ``parts``: a compiled function (``pamjoint._numerics.kernel``) of ``(u, par)``
  returning ``(g, dg/du, h, dh/du)`` (``h = dh/du = 0`` for a braid law), reading its
  coefficients from ``par[P_LAW:]`` (``pamjoint._numerics.layout``), written as plain
  arithmetic on scalars;
- ``pack(par, joint)``: those coefficients into every row of ``par``, at most
  ``LAW_SIZE`` of them from ``P_LAW``;
- ``area(joint, u)`` and, on a cable, ``rubber(joint, u)``: ``(g, dg/du)`` and
  ``(h, dh/du)`` for numpy arrays (the Python side's force, slack and stiffness);
- optionally ``check(joint)`` (what a joint with this law must satisfy),
  ``slack_elongation(joint)`` (a braid law's closed form; a root search otherwise),
  ``longest_length(joint)``, ``fitted`` (the joint's fields ``fit_muscle`` fits),
  ``start(joint, L, P, F)`` and ``fit(...)``.

Register a law before the first computation of the process: the kernels' dispatch on the
law's tag is built from the registry until a kernel set is first loaded, and a law from
outside the package adds its module's source to the kernels' cache stamp (so that a cache
compiled without it is never loaded with it). ``tests/test_muscle_laws.py`` adds a fifth
law that way, from the test file alone.

Volume (Chou-Hannaford geometry): ``V(L) = L (b^2 - L^2)/(4 pi n^2)``; for the
Chou-Hannaford law ``F = -P dV/dL``. The volume functions take ``1/(4 pi n^2)``.
"""

from __future__ import annotations

import importlib
import math
import pkgutil
import warnings

import numpy as np

from ...errors import ParameterError
from ..measurement import MeasurementError
from ..registry import Registry, compiled

__all__ = [
    "MuscleLaw",
    "chou_hannaford_area",
    "chou_hannaford_area_dstrain",
    "force",
    "force_dpressure",
    "force_dstrain",
    "law",
    "laws",
    "names",
    "register",
    "strains",
    "volume",
    "volume_dlength",
    "volume_dlength2",
]


class MuscleLaw:
    """A muscle law as the joint, the kernels and ``fit_muscle`` use it (the rules are in
    this module's docstring: "Adding a law")."""

    name: str = ""
    tag: int = -1
    on_cable: bool = False
    fitted: tuple[str, ...] = ()  # the joint's fields fit_muscle fits by default
    parts = None  # compiled (u, par) -> (g, dg/du, h, dh/du)

    def pack(self, par, joint) -> None:
        raise NotImplementedError

    def area(self, joint, u):
        """(g, dg/du) [m^2, m] of a taut muscle of ``joint`` stretched by u (arrays)."""
        raise NotImplementedError

    def rubber(self, joint, u):
        """(h, dh/du) [N, N/m]: the force at zero gauge pressure (zero for a braid law)."""
        return np.zeros_like(u), np.zeros_like(u)

    def check(self, joint) -> None:
        """Refuse (ParameterError) a joint this law cannot describe."""

    def slack_elongation(self, joint) -> float:
        """The stretch u [m] below which a braid law's muscle is slack (g(u) = 0)."""
        return joint.zero_force_elongation(1.0)

    def measured(self, joint):
        """(shortest, longest) length [m] the law may be asked at; None: anywhere."""
        return None

    def longest_length(self, joint) -> float:
        """The longest the muscle may be [m]: its braid's thread length."""
        return joint.thread_length

    def start(self, joint, L, P, F) -> dict:
        """First guesses of the fitted fields from the rows that pull (the joint's own)."""
        return {}

    def check_free(self, free) -> tuple:
        """The fields to fit: ``free`` (some of :attr:`fitted`), or all of them."""
        free = self.fitted if free is None else tuple(free)
        if not free or any(f not in self.fitted for f in free):
            raise ParameterError(f"free must name some of {', '.join(self.fitted)}, got {free!r}")
        return free

    def fit(self, joint, rows, free, source, path=None):
        """Fit ``free`` to a stretch test's rows (L, P, F) [m, Pa, N] (``path``: its
        file, when it is one), by least squares on the relative force errors of the rows
        that pull: ``(fitted joint, values, 95 % intervals, extra)``, ``extra`` any of
        the fit's figures it sets itself (else the caller computes them on the rows that
        pull). A fit that cannot be had raises MeasurementError, saying why."""
        from scipy.optimize import least_squares

        L, P, F = (np.asarray(r)[rows[2] > 0.0] for r in rows)
        start = self.start(joint, L, P, F)
        base = joint.replace(muscle_model=self.name)

        def law_at(z):
            try:
                return base.replace(**dict(zip(free, z, strict=True)))
            except ParameterError:
                return None  # outside the fields' ranges

        def residual(z):
            j = law_at(z)
            return np.full(F.size, 1e3) if j is None else j.muscle_force(L, P) / F - 1.0

        z0 = np.array([start.get(f, getattr(joint, f)) for f in free])
        if law_at(z0) is None:  # the start is outside the fields' ranges
            z0 = np.array([getattr(joint, f) for f in free])
        lower = np.array([1.0 if f == "end_effect" else 1e-6 for f in free])
        fit = least_squares(residual, z0, bounds=(lower, np.inf), x_scale=z0)
        fitted = law_at(fit.x)
        if fitted is None:
            raise MeasurementError(
                f"{source}: the fitted {', '.join(free)} leave the joint's ranges "
                f"({', '.join(f'{v:.4g}' for v in fit.x)}); is the record a stretch test "
                f"of this muscle?"
            )
        values = {f: float(v) for f, v in zip(free, fit.x, strict=True)}
        half = half_widths(fit)
        ci = {f: (values[f] - half[k], values[f] + half[k]) for k, f in enumerate(free)}
        return fitted, values, ci, {"rows": (L, P, F)}


def nominal_question(joint) -> str:
    """The advice of a law that does not fit where the joint mounts the muscle."""
    return (
        f"is {joint.nominal_length:g} m this muscle's nominal length? (give it: "
        f"--nominal-length, nominal_length=; the muscle is mounted at it)"
    )


def half_widths(fit) -> list[float]:
    """95 % half widths of a scipy ``least_squares`` result's parameters, from J^T J and
    the residual's variance."""
    J = fit.jac
    dof = max(1, J.shape[0] - J.shape[1])
    s2 = 2 * fit.cost / dof
    cov = np.linalg.pinv(J.T @ J) * s2
    return [1.96 * math.sqrt(max(cov[k, k], 0.0)) for k in range(J.shape[1])]


# --- the registry -----------------------------------------------------------------------
REGISTRY = Registry("muscle law", "muscle_model", MuscleLaw, ("parts",))
NAMES = REGISTRY.names_view
register = REGISTRY.register
law = REGISTRY.law
laws = REGISTRY.laws
names = REGISTRY.names
on_register = REGISTRY.on_register


def compiled_parts(muscle_law: MuscleLaw):
    """The law's compiled ``parts``."""
    return compiled(muscle_law, "parts")


# --- the braid's geometry ----------------------------------------------------------------
def volume(length, thread_length, coefficient):
    """V(L) = L (b^2 - L^2)/(4 pi n^2) [m^3]; ``coefficient`` = 1/(4 pi n^2)."""
    return coefficient * length * (thread_length * thread_length - length * length)


def volume_dlength(length, thread_length, coefficient):
    """dV/dL [m^2]; F = -P dV/dL for a stretched Chou-Hannaford muscle."""
    return coefficient * (thread_length * thread_length - 3.0 * length * length)


def volume_dlength2(length, thread_length, coefficient):
    """d^2V/dL^2 [m]."""
    return -6.0 * coefficient * length


def strains(theta, pre_elongation, radius, rest_length):
    """Strains of muscle 1 and muscle 2 at the joint angle theta, eq. (6)."""
    e1 = (pre_elongation + radius * theta) / rest_length
    e2 = (pre_elongation - radius * theta) / rest_length
    return e1, e2


# the built-in laws: every module of this package (each registers its law)
BUILT_IN = tuple(
    importlib.import_module(f"{__name__}.{m.name}") for m in pkgutil.iter_modules(__path__)
)
# the paper's law by its old names
from .chou_hannaford import area as chou_hannaford_area  # noqa: E402
from .chou_hannaford import area_dstrain as chou_hannaford_area_dstrain  # noqa: E402
from .chou_hannaford import force, force_dpressure, force_dstrain  # noqa: E402


def __getattr__(name):
    """The old names of the other laws' formulas (``tondu_lopez_area`` is now
    ``tondu_lopez.area``), with a DeprecationWarning, for one release."""
    for module in BUILT_IN:
        prefix = module.__name__.rsplit(".", 1)[1] + "_"
        if name.startswith(prefix) and hasattr(module, name[len(prefix) :]):
            new = f"{module.__name__}.{name[len(prefix) :]}"
            warnings.warn(
                f"pamjoint.model.muscle.{name} has moved to {new}; the old name goes in "
                f"pamjoint 0.2",
                DeprecationWarning,
                stacklevel=2,
            )
            return getattr(module, name[len(prefix) :])
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
