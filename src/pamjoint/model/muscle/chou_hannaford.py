"""The Chou-Hannaford law, the paper's eq. (5): a braid law, the default.

With the strain ``eps = u/L_0`` beyond the rest length ``L_0 = b/sqrt(3)``:
``F = P g``, ``g = b^2/(4 pi n^2) (3 L_0^2 (1+eps)^2/b^2 - 1) = b^2/(4 pi n^2) (2 eps +
eps^2)``; slack where ``eps <= 0``. It is ``F = -P dV/dL`` of the braid's volume.
Fitted: the thread length b and the turns n.
"""

from __future__ import annotations

import math

import numpy as np

from ..._numerics import kernel
from ..._numerics.layout import J_L0, P_LAW
from . import MuscleLaw, register

__all__ = ["ChouHannaford", "area", "area_dstrain", "force", "force_dpressure", "force_dstrain"]

_AREA = P_LAW  # b^2/(4 pi n^2) [m^2]


def area(strain, coefficient):
    """g(eps) = b^2/(4 pi n^2) (2 eps + eps^2) [m^2], eq. (5); ``coefficient`` = b^2/(4 pi n^2).

    Taut-side formula (no slack cut-off): negative for eps < 0."""
    return coefficient * (2.0 * strain + strain * strain)


def area_dstrain(strain, coefficient):
    """dg/d(eps) [m^2]."""
    return coefficient * (2.0 + 2.0 * strain)


_area = kernel(area)
_area_dstrain = kernel(area_dstrain)


@kernel
def parts(u, par):
    """(g, dg/du, 0, 0) of a muscle stretched by u."""
    l0 = par[J_L0]
    e = u / l0
    return _area(e, par[_AREA]), _area_dstrain(e, par[_AREA]) / l0, 0.0, 0.0


def linear_start(L, P, F, joint) -> dict:
    """b and n from the closed-form linear fit of eq. (5) on relative errors:
    F/P = 3 L^2/(4 pi n^2) - b^2/(4 pi n^2)."""
    A = np.column_stack([L**2, -np.ones_like(L)]) * (P / F)[:, None]
    (a, c), *_ = np.linalg.lstsq(A, np.ones_like(F), rcond=None)
    return {
        "turns": math.sqrt(3 / (4 * math.pi * a)) if a > 0 else joint.turns,
        "thread_length": math.sqrt(3 * c / a) if a > 0 and c > 0 else joint.thread_length,
        "end_effect": 1.0,  # the Tondu-Lopez law with k = 1 is eq. (5)
    }


class ChouHannaford(MuscleLaw):
    """Eq. (5): a braid law of the thread length and the turns."""

    name = "chou-hannaford"
    tag = 0
    fitted = ("thread_length", "turns")
    parts = parts

    def pack(self, par, joint) -> None:
        par[:, _AREA] = joint.force_coefficient

    def area(self, joint, u):
        e = np.asarray(u, float) / joint.rest_length
        c = joint.force_coefficient
        return area(e, c), area_dstrain(e, c) / joint.rest_length

    def slack_elongation(self, joint) -> float:
        return 0.0

    def start(self, joint, L, P, F) -> dict:
        return linear_start(L, P, F, joint)


register(ChouHannaford())


# --- numpy conveniences (slack applied) --------------------------------------------------
def force(strain, pressure, coefficient):
    """Chou-Hannaford force F(eps, P) [N], eq. (5); zero where the muscle is slack (eps <= 0)."""
    s = np.maximum(strain, 0.0)
    return pressure * area(s, coefficient)


def force_dstrain(strain, pressure, coefficient):
    """dF/d(eps) [N] (zero where slack)."""
    taut = np.asarray(strain) > 0.0
    return pressure * area_dstrain(np.maximum(strain, 0.0), coefficient) * taut


def force_dpressure(strain, coefficient):
    """dF/dP [m^2] (zero where slack)."""
    return area(np.maximum(strain, 0.0), coefficient)
