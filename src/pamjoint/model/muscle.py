"""McKibben muscle laws and the muscle's volume.

Both laws are linear in the pressure: the force is ``F = P g(L)`` with ``g`` an area that
depends on the muscle's length. The laws here are written once, as plain arithmetic, so
that the same functions serve numpy arrays from Python and scalars inside the compiled
kernels (which compile them with numba). A muscle cannot push: where ``g <= 0`` it is
slack and pulls nothing (:func:`force` applies that; the kernels do it with a mode bit
and located switching events instead, so that their right-hand side stays smooth).

Laws
----
Chou-Hannaford (the paper's eq. 5), with strain ``eps = L/L_0 - 1`` and ``L_0 = b/sqrt(3)``:
``g = b^2/(4 pi n^2) (3 L_0^2 (1+eps)^2/b^2 - 1) = b^2/(4 pi n^2) (2 eps + eps^2)``.

Tondu-Lopez (Tondu & Lopez, IEEE Control Systems 20(2), 2000), with contraction ratio
``c_r = 1 - L/l_0`` from the reference length ``l_0``, ``cos alpha_0 = l_0/b``,
``r_0 = b sin alpha_0/(2 pi n)`` and end-effect factor ``k >= 1``:
``g = pi r_0^2 (a (1 - k c_r)^2 - c)``, ``a = 3/tan^2 alpha_0``, ``c = 1/sin^2 alpha_0``.
With ``k = 1`` it is the same function of ``L`` as Chou-Hannaford.

Sarosi (the empirical law of Sarosi and co-workers for Festo's fluidic muscles), with the
contraction ``kappa = (l_N - L)/l_N`` from the nominal (free, unpressurised) length
``l_N``: ``F = (a P + b) e^{c kappa} + d P kappa + e P + f``. It is affine in the
pressure, ``F = P g(kappa) + h(kappa)`` with ``g = a e^{c kappa} + d kappa + e`` and the
rubber's own force ``h = b e^{c kappa} + f`` (what the muscle pulls at zero gauge
pressure: positive stretched, negative contracted). On a cable the muscle is slack where
``F <= 0``, which now depends on the pressure.

Tabulated (:mod:`pamjoint.model.muscle_table`): ``F = P G(L) + H(L)`` with each curve a
Chebyshev series over a stretch test's lengths, summed by :func:`tabulated_curve`.

Volume (Chou-Hannaford geometry): ``V(L) = L (b^2 - L^2)/(4 pi n^2)``; for the
Chou-Hannaford law ``F = -P dV/dL``. The volume functions take ``1/(4 pi n^2)``.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = [
    "chou_hannaford_area",
    "chou_hannaford_area_dstrain",
    "sarosi_area",
    "sarosi_area_dcontraction",
    "sarosi_rubber",
    "sarosi_rubber_dcontraction",
    "tondu_lopez_area",
    "tondu_lopez_area_dcontraction",
    "tondu_lopez_constants",
    "tabulated_curve",
    "force",
    "force_dstrain",
    "force_dpressure",
    "strains",
    "volume",
    "volume_dlength",
    "volume_dlength2",
]


def chou_hannaford_area(strain, coefficient):
    """g(eps) = b^2/(4 pi n^2) (2 eps + eps^2) [m^2], eq. (5); ``coefficient`` = b^2/(4 pi n^2).

    Taut-side formula (no slack cut-off): negative for eps < 0."""
    return coefficient * (2.0 * strain + strain * strain)


def chou_hannaford_area_dstrain(strain, coefficient):
    """dg/d(eps) [m^2]."""
    return coefficient * (2.0 + 2.0 * strain)


def tondu_lopez_area(contraction, area, a, c, k):
    """g(c_r) = pi r_0^2 (a (1 - k c_r)^2 - c) [m^2] (taut-side formula)."""
    w = 1.0 - k * contraction
    return area * (a * w * w - c)


def tondu_lopez_area_dcontraction(contraction, area, a, k):
    """dg/d(c_r) [m^2]."""
    return -2.0 * area * a * k * (1.0 - k * contraction)


def sarosi_area(contraction, a, c, d, e):
    """g(kappa) = a e^{c kappa} + d kappa + e [m^2]: the Sarosi force per pascal."""
    return a * np.exp(c * contraction) + d * contraction + e


def sarosi_area_dcontraction(contraction, a, c, d):
    """dg/d(kappa) [m^2]."""
    return a * c * np.exp(c * contraction) + d


def sarosi_rubber(contraction, b, c, f):
    """h(kappa) = b e^{c kappa} + f [N]: the Sarosi force at zero gauge pressure."""
    return b * np.exp(c * contraction) + f


def sarosi_rubber_dcontraction(contraction, b, c):
    """dh/d(kappa) [N]."""
    return b * c * np.exp(c * contraction)


def tabulated_curve(x, lo, hi, count, coefficients, derivative, ends):
    """(s, ds/dx) of a curve given over [lo, hi] as a Chebyshev series in
    t = (2x - lo - hi)/(hi - lo) of ``count`` terms (``derivative``: the series of ds/dt,
    one term shorter), each summed by Clenshaw's recurrence; continued beyond each end by
    its second-order Taylor polynomial there, so C^2 everywhere; ``ends`` = (s, ds/dx,
    d^2s/dx^2) at lo, then at hi. Scalar x."""
    if lo <= x <= hi:
        t = (2.0 * x - lo - hi) / (hi - lo)
        b1 = b2 = c1 = c2 = 0.0
        for k in range(count - 1, 0, -1):
            b1, b2 = 2.0 * t * b1 - b2 + coefficients[k], b1
            if k < count - 1:
                c1, c2 = 2.0 * t * c1 - c2 + derivative[k], c1
        value = t * b1 - b2 + coefficients[0]
        slope = (t * c1 - c2 + derivative[0]) * 2.0 / (hi - lo)
        return value, slope
    e = 0 if x < lo else 3
    d = x - (lo if x < lo else hi)
    return ends[e] + (ends[e + 1] + 0.5 * ends[e + 2] * d) * d, ends[e + 1] + ends[e + 2] * d


def tondu_lopez_constants(thread_length, turns, reference_length):
    """(pi r_0^2, a, c) of the Tondu-Lopez law for a braid of thread length b and n turns at
    the reference length l_0 (cos alpha_0 = l_0/b)."""
    cos_a = reference_length / thread_length
    sin2 = 1.0 - cos_a * cos_a
    r0 = thread_length * math.sqrt(sin2) / (2.0 * math.pi * turns)
    return math.pi * r0 * r0, 3.0 * cos_a * cos_a / sin2, 1.0 / sin2


def volume(length, thread_length, coefficient):
    """V(L) = L (b^2 - L^2)/(4 pi n^2) [m^3]; ``coefficient`` = 1/(4 pi n^2)."""
    return coefficient * length * (thread_length * thread_length - length * length)


def volume_dlength(length, thread_length, coefficient):
    """dV/dL [m^2]; F = -P dV/dL for a stretched Chou-Hannaford muscle."""
    return coefficient * (thread_length * thread_length - 3.0 * length * length)


def volume_dlength2(length, thread_length, coefficient):
    """d^2V/dL^2 [m]."""
    return -6.0 * coefficient * length


# --- numpy conveniences (slack applied) --------------------------------------------------
def force(strain, pressure, coefficient):
    """Chou-Hannaford force F(eps, P) [N], eq. (5); zero where the muscle is slack (eps <= 0)."""
    s = np.maximum(strain, 0.0)
    return pressure * chou_hannaford_area(s, coefficient)


def force_dstrain(strain, pressure, coefficient):
    """dF/d(eps) [N] (zero where slack)."""
    return (
        pressure
        * chou_hannaford_area_dstrain(np.maximum(strain, 0.0), coefficient)
        * (np.asarray(strain) > 0.0)
    )


def force_dpressure(strain, coefficient):
    """dF/dP [m^2] (zero where slack)."""
    return chou_hannaford_area(np.maximum(strain, 0.0), coefficient)


def strains(theta, pre_elongation, radius, rest_length):
    """Strains of muscle 1 and muscle 2 at the joint angle theta, eq. (6)."""
    e1 = (pre_elongation + radius * theta) / rest_length
    e2 = (pre_elongation - radius * theta) / rest_length
    return e1, e2
