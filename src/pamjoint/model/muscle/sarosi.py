"""The Sarosi law: the empirical law of Sarosi and co-workers for Festo's fluidic muscles,
on a cable.

With the contraction ``kappa = (l_N - L)/l_N`` from the nominal (free, unpressurised)
length ``l_N`` (``nominal_length``): ``F = (a P + b) e^{c kappa} + d P kappa + e P + f``.
It is affine in the pressure, ``F = P g(kappa) + h(kappa)`` with ``g = a e^{c kappa} +
d kappa + e`` and the rubber's own force ``h = b e^{c kappa} + f`` (what the muscle pulls
at zero gauge pressure: positive stretched, negative contracted). On a cable the muscle
is slack where ``F <= 0``, which depends on the pressure. The coefficients are the
joint's ``sarosi_a`` .. ``sarosi_f`` (a, d, e in m^2, b and f in N, c dimensionless);
``pamjoint fit-muscle --model sarosi`` fits all six to a stretch test.
"""

from __future__ import annotations

import numpy as np

from ..._numerics import kernel
from ..._numerics.layout import J_L0, P_LAW
from ...errors import ParameterError
from ...validate import Field
from ..measurement import MeasurementError
from . import MuscleLaw, half_widths, nominal_question, register

__all__ = [
    "Sarosi",
    "area",
    "area_dcontraction",
    "rubber",
    "rubber_dcontraction",
]

# the coefficients: name, unit, |bound| (a P, d P kappa and e P are forces)
COEFFICIENTS = (
    ("a", "m^2", 1.0),
    ("b", "N", 1e6),
    ("c", "", 1e3),
    ("d", "m^2", 1.0),
    ("e", "m^2", 1.0),
    ("f", "N", 1e6),
)
FIELD_NAMES = tuple(f"sarosi_{name}" for name, _, _ in COEFFICIENTS)
_A, _B, _C, _D, _E, _F, _LN = (P_LAW + k for k in range(7))
_SCAN = np.linspace(-60.0, 60.0, 241)  # the exponent c scanned for the fit's start


def area(contraction, a, c, d, e):
    """g(kappa) = a e^{c kappa} + d kappa + e [m^2]: the force per pascal."""
    return a * np.exp(c * contraction) + d * contraction + e


def area_dcontraction(contraction, a, c, d):
    """dg/d(kappa) [m^2]."""
    return a * c * np.exp(c * contraction) + d


def rubber(contraction, b, c, f):
    """h(kappa) = b e^{c kappa} + f [N]: the force at zero gauge pressure."""
    return b * np.exp(c * contraction) + f


def rubber_dcontraction(contraction, b, c):
    """dh/d(kappa) [N]."""
    return b * c * np.exp(c * contraction)


_area = kernel(area)
_area_dcontraction = kernel(area_dcontraction)
_rubber = kernel(rubber)
_rubber_dcontraction = kernel(rubber_dcontraction)


@kernel
def parts(u, par):
    """(g, dg/du, h, dh/du) of a muscle stretched by u (L = L_0 + u)."""
    ln = par[_LN]
    kappa = (ln - par[J_L0] - u) / ln  # contraction from the nominal length
    a, c, d = par[_A], par[_C], par[_D]
    g = _area(kappa, a, c, d, par[_E])
    h = _rubber(kappa, par[_B], c, par[_F])
    dg = -_area_dcontraction(kappa, a, c, d) / ln
    return g, dg, h, -_rubber_dcontraction(kappa, par[_B], c) / ln


class Sarosi(MuscleLaw):
    """The empirical law of Festo's muscles, on a cable, with the rubber's own force."""

    name = "sarosi"
    tag = 2
    on_cable = True
    fitted = FIELD_NAMES
    parts = parts
    fields = tuple(
        Field(
            f"sarosi_{name}",
            unit,
            f"Sarosi law's {name}"
            + (": F = (a P + b) e^(c κ) + d P κ + e P + f" if name == "a" else ""),
            name,
            low=-bound,
            low_open=False,
            high=bound,
        )
        for name, unit, bound in COEFFICIENTS
    )

    def pack(self, par, joint) -> None:
        for slot, name in zip((_A, _B, _C, _D, _E, _F), FIELD_NAMES, strict=True):
            par[:, slot] = getattr(joint, name)
        par[:, _LN] = joint.nominal_length

    def _coefficients(self, joint):
        return [getattr(joint, name) for name in FIELD_NAMES]

    def area(self, joint, u):
        a, _, c, d, e, _ = self._coefficients(joint)
        k, ln = joint.contraction_at(u), joint.nominal_length
        return area(k, a, c, d, e), -area_dcontraction(k, a, c, d) / ln

    def rubber(self, joint, u):
        _, b, c, _, _, f = self._coefficients(joint)
        k = joint.contraction_at(u)
        return rubber(k, b, c, f), -rubber_dcontraction(k, b, c) / joint.nominal_length

    def check_free(self, free) -> tuple:
        if free is not None and set(free) != set(FIELD_NAMES):
            raise ParameterError(
                f"free must name all of {', '.join(FIELD_NAMES)} for the sarosi law"
            )
        return FIELD_NAMES

    def fit(self, joint, rows, free, source, path=None):
        """Least squares on the force [N] of every row: a row with a force (a data sheet's
        below zero too) is the law's value there, a zero row may be slack on the cable
        (the law's max(F, 0) is compared). Start: the rows that pull, where for a fixed
        exponent c the law is linear in a, b, d, e, f (solved exactly), c from a scan and
        a bounded 1-D search of that projected problem; then all six polished together on
        every row (their intervals from the full Jacobian)."""
        from scipy.optimize import least_squares, minimize_scalar

        L_all, P_all, F_all = rows
        ln = joint.nominal_length
        pulls = F_all > 0.0
        kappa_all = (ln - L_all) / ln
        P, F, kappa = P_all[pulls], F_all[pulls], kappa_all[pulls]

        def design(c):
            ex = np.exp(c * kappa)
            return np.column_stack([P * ex, ex, P * kappa, P, np.ones_like(P)])

        def projected(c):
            A = design(c)
            coef = np.linalg.lstsq(A, F, rcond=None)[0]
            return coef, float(np.sum((A @ coef - F) ** 2))

        costs = [projected(c)[1] for c in _SCAN]
        k = int(np.argmin(costs))
        lo, hi = _SCAN[max(k - 1, 0)], _SCAN[min(k + 1, _SCAN.size - 1)]
        c = minimize_scalar(lambda c: projected(c)[1], bounds=(lo, hi), method="bounded").x
        coef = projected(c)[0]
        z0 = np.array([coef[0], coef[1], c, coef[2], coef[3], coef[4]])
        slack = F_all == 0.0  # a zero row may be slack: there the law need only be <= 0

        def residual(z):
            a, b, c, d, e, f = z
            pull = (a * P_all + b) * np.exp(c * kappa_all) + d * P_all * kappa_all
            pull = pull + e * P_all + f
            return np.where(slack, np.maximum(pull, 0.0), pull) - F_all

        fit = least_squares(residual, z0, x_scale="jac", xtol=1e-15, ftol=1e-15, gtol=1e-15)
        values = {name: float(v) for name, v in zip(FIELD_NAMES, fit.x, strict=True)}
        a, b, c, d, e, f = fit.x
        kappa = (ln - joint.mounted_length) / ln  # where the joint's check asks for a pull
        pull = joint.p_max * area(kappa, a, c, d, e) + rubber(kappa, b, c, f)
        if not pull > 0.0:
            raise MeasurementError(
                f"{source}: the sarosi law fitted to this stretch test pushes (F = "
                f"{pull:.4g} N) where the joint mounts the muscle, "
                f"{joint.mounted_length:.4g} m at p_max: {nominal_question(joint)}"
            )
        fitted = joint.replace(muscle_model=self.name, **values)
        half = half_widths(fit)
        ci = {n: (values[n] - half[k], values[n] + half[k]) for k, n in enumerate(FIELD_NAMES)}
        return fitted, values, ci, {"rows": rows}


register(Sarosi())
