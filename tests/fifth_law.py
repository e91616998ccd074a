"""A fifth muscle law, defined here only: eq. (5) in its original form,
F = b^2 P/(4 pi n^2) (3 L^2/b^2 - 1), a braid law slack below L_0 = b/sqrt(3). It is the
Chou-Hannaford law written another way, so a joint with it must swing as the paper's
does; ``tests/test_law_registry.py`` registers it in a fresh process and checks that."""

import numpy as np

from pamjoint._numerics import kernel
from pamjoint._numerics.layout import J_B, J_L0, P_LAW
from pamjoint.model import muscle

_COEF = P_LAW  # b^2/(4 pi n^2) [m^2]


@kernel
def parts(u, par):
    """(g, dg/du, 0, 0) at L = L_0 + u."""
    length, b = par[J_L0] + u, par[J_B]
    return (
        par[_COEF] * (3.0 * length * length / (b * b) - 1.0),
        par[_COEF] * 6.0 * length / (b * b),
        0.0,
        0.0,
    )


class OriginalEq5(muscle.MuscleLaw):
    name = "original-eq5"
    tag = 17
    fitted = ("thread_length", "turns")
    parts = parts

    def pack(self, par, joint):
        par[:, _COEF] = joint.force_coefficient

    def area(self, joint, u):
        length, b = joint.rest_length + np.asarray(u, float), joint.thread_length
        c = joint.force_coefficient
        return c * (3.0 * length**2 / b**2 - 1.0), c * 6.0 * length / b**2


LAW = muscle.register(OriginalEq5())
