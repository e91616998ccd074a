"""The tabulated law: a stretch test's own force surface, on a cable.

``F = P G(L) + H(L)`` with each curve a Chebyshev series over the stretch test's lengths
(:mod:`pamjoint.model.muscle_table` fits them and reads the file ``muscle_table``), summed
by :func:`curve`; slack where ``F <= 0``. Beyond the measured lengths each curve goes on
as its second-order Taylor polynomial at the end (C^2); the muscle's longest length is
the longest measured one (if the braid's thread is not shorter).
"""

from __future__ import annotations

import numpy as np

from ..._numerics import kernel
from ..._numerics.layout import J_L0, P_LAW, TABLE_TERMS
from ...errors import ParameterError
from ..measurement import MeasurementError
from . import MuscleLaw, nominal_question, register

__all__ = ["Tabulated", "curve"]

# the law's block: the measured range, the series' length, then G's and H's curves
_LO, _HI, _COUNT = P_LAW, P_LAW + 1, P_LAW + 2
_G = P_LAW + 3  # G's coefficients [m^2]
_GD = _G + TABLE_TERMS  # dG/dt's
_GE = _GD + TABLE_TERMS  # (G, G', G'') at the shortest, then at the longest length
_H = _GE + 6  # H's coefficients [N]
_HD = _H + TABLE_TERMS
_HE = _HD + TABLE_TERMS


def curve(x, lo, hi, count, coefficients, derivative, ends):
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


_curve = kernel(curve)
# a curve's slots (series, derivative, ends), typed: literal arguments would compile again
_G_SLOTS = np.array([_G, _GD, _GE], dtype=np.int64)
_H_SLOTS = np.array([_H, _HD, _HE], dtype=np.int64)


@kernel
def _table(length, par, slots):
    """One curve of the law at a muscle length, and its derivative."""
    n = int(par[_COUNT])
    series, derivative, ends = slots[0], slots[1], slots[2]
    return _curve(
        length,
        par[_LO],
        par[_HI],
        n,
        par[series : series + n],
        par[derivative : derivative + n],
        par[ends : ends + 6],
    )


@kernel
def parts(u, par):
    """(G, dG/du, H, dH/du) of a muscle stretched by u (L = L_0 + u)."""
    g, dg = _table(par[J_L0] + u, par, _G_SLOTS)
    h, dh = _table(par[J_L0] + u, par, _H_SLOTS)
    return g, dg, h, dh


class Tabulated(MuscleLaw):
    """The force surface of the stretch-test file ``muscle_table``."""

    name = "tabulated"
    tag = 3
    on_cable = True
    parts = parts

    def pack(self, par, joint) -> None:
        t = joint.table
        par[:, _LO] = t.shortest
        par[:, _HI] = t.longest
        par[:, _COUNT] = t.count
        curves = (_G, t.g), (_GD, t.g_derivative), (_GE, t.g_ends)
        curves += (_H, t.h), (_HD, t.h_derivative), (_HE, t.h_ends)
        for slot, values in curves:
            par[:, slot : slot + len(values)] = values

    def area(self, joint, u):
        return joint.table.area(joint.rest_length + np.asarray(u, float))

    def rubber(self, joint, u):
        return joint.table.rubber(joint.rest_length + np.asarray(u, float))

    def check(self, joint) -> None:
        if not joint.muscle_table:
            raise ParameterError(
                "muscle_table must name a stretch-test CSV for the tabulated law, got ''"
            )
        t = joint.table
        if not t.shortest <= joint.mounted_length <= t.longest:
            raise ParameterError(
                f"the muscle is mounted at {joint.mounted_length:.6g} m (rest_length + "
                f"pre_elongation), outside its stretch test's {t.shortest:.6g} .. "
                f"{t.longest:.6g} m: set pre_elongation or thread_length to mount it"
            )

    def longest_length(self, joint) -> float:
        return min(joint.thread_length, joint.table.longest)

    def measured(self, joint):
        """(shortest, longest) measured length [m]: where the law may be asked."""
        return joint.table.shortest, joint.table.longest

    def check_free(self, free) -> tuple:
        if free is not None:
            raise ParameterError("free names coefficients: the tabulated law has none to name")
        return ()

    def fit(self, joint, rows, free, source, path=None):
        """The file's own surface: the joint reads it; the figures on the rows that pull."""
        if path is None:
            raise ParameterError(
                "data must be a stretch-test file for the tabulated law (the joint keeps its path)"
            )
        L, P, F = rows
        try:
            fitted = joint.replace(muscle_model=self.name, muscle_table=path)
        except MeasurementError:
            raise
        except ParameterError as exc:
            shortest, longest = float(L.min()), float(L.max())
            if shortest <= joint.mounted_length <= longest:
                raise MeasurementError(f"{source}: {exc}") from None
            raise MeasurementError(
                f"{source}: the joint mounts the muscle at {joint.mounted_length:.4g} m, "
                f"outside the stretch test's {shortest:.4g} .. {longest:.4g} m: "
                f"{nominal_question(joint)}"
            ) from None
        table = fitted.table
        pulls = F > 0.0
        model_force = fitted.pull_at(L[pulls] - fitted.rest_length, P[pulls])
        return (
            fitted,
            {},
            {},
            {
                "rows": rows,
                "mean_relative_error": float(np.mean(np.abs(model_force / F[pulls] - 1.0))),
                "rms_force_error_n": table.rms_force_error_n,
                "max_force_n": table.max_force_n,
                "coefficients": 2 * table.count,
            },
        )


register(Tabulated())
