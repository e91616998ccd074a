"""The Tondu-Lopez law (Tondu & Lopez, IEEE Control Systems 20(2), 2000): a braid law with
an end effect.

With the contraction ratio ``c_r = 1 - L/l_0`` from the reference length ``l_0`` (the
mounted length ``L_0 + U_0``), ``cos alpha_0 = l_0/b``, ``r_0 = b sin alpha_0/(2 pi n)``
and the end-effect factor ``k >= 1``: ``F = P g``, ``g = pi r_0^2 (a (1 - k c_r)^2 - c)``,
``a = 3/tan^2 alpha_0``, ``c = 1/sin^2 alpha_0``; slack where ``g <= 0``. With ``k = 1``
it is the same function of ``L`` as Chou-Hannaford. Fitted: b, n and k.
"""

from __future__ import annotations

import math

import numpy as np

from ..._numerics import kernel
from ..._numerics.layout import J_U0, P_LAW
from . import MuscleLaw, register
from .chou_hannaford import linear_start

__all__ = ["TonduLopez", "area", "area_dcontraction", "constants"]

_AREA, _A, _C, _K, _LREF = P_LAW, P_LAW + 1, P_LAW + 2, P_LAW + 3, P_LAW + 4


def area(contraction, area, a, c, k):
    """g(c_r) = pi r_0^2 (a (1 - k c_r)^2 - c) [m^2] (taut-side formula)."""
    w = 1.0 - k * contraction
    return area * (a * w * w - c)


def area_dcontraction(contraction, area, a, k):
    """dg/d(c_r) [m^2]."""
    return -2.0 * area * a * k * (1.0 - k * contraction)


def constants(thread_length, turns, reference_length):
    """(pi r_0^2, a, c) of the law for a braid of thread length b and n turns at the
    reference length l_0 (cos alpha_0 = l_0/b)."""
    cos_a = reference_length / thread_length
    sin2 = 1.0 - cos_a * cos_a
    r0 = thread_length * math.sqrt(sin2) / (2.0 * math.pi * turns)
    return math.pi * r0 * r0, 3.0 * cos_a * cos_a / sin2, 1.0 / sin2


_area = kernel(area)
_area_dcontraction = kernel(area_dcontraction)


@kernel
def parts(u, par):
    """(g, dg/du, 0, 0) of a muscle stretched by u (L = L_0 + u)."""
    lref = par[_LREF]
    cr = (par[J_U0] - u) / lref  # contraction ratio 1 - L/l_0
    g = _area(cr, par[_AREA], par[_A], par[_C], par[_K])
    return g, -_area_dcontraction(cr, par[_AREA], par[_A], par[_K]) / lref, 0.0, 0.0


class TonduLopez(MuscleLaw):
    """A braid law with the end-effect factor ``end_effect`` (k)."""

    name = "tondu-lopez"
    tag = 1
    fitted = ("thread_length", "turns", "end_effect")
    parts = parts

    def pack(self, par, joint) -> None:
        s_area, a, c = joint.tondu_lopez_constants
        par[:, _AREA] = s_area
        par[:, _A] = a
        par[:, _C] = c
        par[:, _K] = joint.end_effect
        par[:, _LREF] = joint.mounted_length

    def area(self, joint, u):
        s_area, a, c = joint.tondu_lopez_constants
        lref = joint.mounted_length
        cr = (joint.pre_elongation - np.asarray(u, float)) / lref
        k = joint.end_effect
        return area(cr, s_area, a, c, k), -area_dcontraction(cr, s_area, a, k) / lref

    def slack_elongation(self, joint) -> float:
        _, a, c = joint.tondu_lopez_constants
        cr = (1.0 - math.sqrt(c / a)) / joint.end_effect
        return joint.mounted_length * (1.0 - cr) - joint.rest_length

    def start(self, joint, L, P, F) -> dict:
        return linear_start(L, P, F, joint)


register(TonduLopez())
