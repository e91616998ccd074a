"""A tabulated muscle law: the force surface of a measured stretch test.

``F(L, P) = P G(L) + H(L)``, with ``G`` and ``H`` Chebyshev series over the measured
lengths, fitted to every row with a force by linear least squares, the number of terms (4 ..
TABLE_TERMS) the one with the lowest Schwarz criterion. The surface is smooth in the
length (no knots: the integrator's error control sees no kinks) with exact derivatives,
which the kernels evaluate from the same series; affine and so monotone in the pressure
where ``G > 0`` (checked over the measured range: a stretch test whose force does not grow
with the pressure is refused). ``H`` is the force at zero gauge pressure, the rubber's. The
law hangs on a cable: slack where ``F <= 0``. Beyond the measured
lengths each curve goes on as its second-order Taylor polynomial at the end (C^2);
:meth:`pamjoint.Joint.muscle_force` refuses to be asked there, and a swing that stretches
a muscle past the longest measured length stops as ``overstretched``.
"""

from __future__ import annotations

import functools
import math
import os
from dataclasses import dataclass

import numpy as np
from numpy.polynomial import chebyshev as C

from .._numerics.pack import TABLE_TERMS
from .measurement import MeasurementError, load
from .muscle.tabulated import curve as tabulated_curve

__all__ = ["MuscleTable", "fit_table", "load_table"]

MIN_TERMS = 4


@dataclass(frozen=True)
class MuscleTable:
    """The curves of a tabulated law and where they come from (SI units): each a Chebyshev
    series in t = (2L - lo - hi)/(hi - lo), its t-derivative's series, and (value, slope,
    curvature) at the shortest and the longest measured length."""

    shortest: float  # [m]
    longest: float  # [m]
    g: tuple  # G's coefficients [m^2]
    g_derivative: tuple
    g_ends: tuple
    h: tuple  # H's coefficients [N]
    h_derivative: tuple
    h_ends: tuple
    source: str
    rms_force_error_n: float
    max_force_n: float

    @property
    def count(self) -> int:
        """The series' number of terms."""
        return len(self.g)

    def _curve(self, length, series, derivative, ends):
        args = (self.shortest, self.longest, self.count, series, derivative, ends)
        pairs = [tabulated_curve(float(x), *args) for x in np.ravel(length)]
        shape = np.shape(length)
        return (
            np.array([p[0] for p in pairs]).reshape(shape),
            np.array([p[1] for p in pairs]).reshape(shape),
        )

    def area(self, length):
        """(G, dG/dL) at absolute lengths L [m^2, m]."""
        return self._curve(length, self.g, self.g_derivative, self.g_ends)

    def rubber(self, length):
        """(H, dH/dL) at absolute lengths L [N, N/m]."""
        return self._curve(length, self.h, self.h_derivative, self.h_ends)


def _rms_of_pulls(model, F):
    """The RMS force error [N] over the rows that pull (as every law's is reported)."""
    pulls = F > 0.0
    return float(np.sqrt(np.mean((model[pulls] - F[pulls]) ** 2)))


def _curve_parts(coef, lo, hi):
    """A series' t-derivative and its (value, slope, curvature) in L at both ends."""
    scale = 2.0 / (hi - lo)
    d1, d2 = C.chebder(coef), C.chebder(coef, 2)
    ends = []
    for t in (-1.0, 1.0):
        ends += [C.chebval(t, coef), C.chebval(t, d1) * scale, C.chebval(t, d2) * scale**2]
    return tuple(map(float, d1)), tuple(map(float, ends))


def fit_table(length, pressure, force, source="<memory>") -> MuscleTable:
    """The curves fitted to a stretch test's rows with a force (a data sheet's curves below
    zero too: they are the law's continuation; zero rows may be slack)."""
    use = force != 0.0
    L, P, F = length[use], pressure[use], force[use]
    distinct = np.unique(np.round(L, 12)).size
    most = min(TABLE_TERMS, distinct - 1, L.size // 2)
    if most < MIN_TERMS or np.unique(P).size < 2:
        raise MeasurementError(
            f"{source}: a tabulated law needs rows with a force at {MIN_TERMS + 1} lengths or "
            f"more and two pressures or more (got {distinct} lengths, {np.unique(P).size} "
            f"pressures)"
        )
    lo, hi = float(L.min()), float(L.max())
    t = (2.0 * L - lo - hi) / (hi - lo)
    best = None
    for terms in range(MIN_TERMS, most + 1):
        basis = C.chebvander(t, terms - 1)
        design = np.hstack([P[:, None] * basis, basis])
        coef = np.linalg.lstsq(design, F, rcond=None)[0]
        ssr = float(np.sum((design @ coef - F) ** 2))
        score = F.size * math.log(max(ssr, 1e-300) / F.size) + 2 * terms * math.log(F.size)
        if best is None or score < best[0]:
            best = (score, terms, coef, design @ coef)
    _, terms, coef, model = best
    g, h = coef[:terms], coef[terms:]
    g_derivative, g_ends = _curve_parts(g, lo, hi)
    h_derivative, h_ends = _curve_parts(h, lo, hi)
    table = MuscleTable(
        shortest=lo,
        longest=hi,
        g=tuple(map(float, g)),
        g_derivative=g_derivative,
        g_ends=g_ends,
        h=tuple(map(float, h)),
        h_derivative=h_derivative,
        h_ends=h_ends,
        source=source,
        rms_force_error_n=_rms_of_pulls(model, F),
        max_force_n=float(F.max()),
    )
    grid = np.linspace(lo, hi, 20 * terms)
    weakest = table.area(grid)[0]
    if np.min(weakest) <= 0.0:
        raise MeasurementError(
            f"{source}: the force of this stretch test does not grow with the pressure at "
            f"length {float(grid[np.argmin(weakest)]):.4g} m (dF/dP = "
            f"{float(np.min(weakest)):.3g} m^2): not a muscle's"
        )
    return table


@functools.lru_cache(maxsize=16)
def _cached(path: str, stamp: tuple, nominal_length: float) -> MuscleTable:
    m = load(path, "stretch_test")
    if "length_m" in m.columns:
        length = m["length_m"]
    else:  # a data sheet's contraction (l_N - L)/l_N
        length = nominal_length * (1.0 - m["contraction"])
    return fit_table(length, m["pressure_pa"], m["force_n"], source=path)


def load_table(path, nominal_length: float) -> MuscleTable:
    """The tabulated law of a stretch-test CSV (``docs/files.md``; a ``contraction`` column
    is turned into lengths with ``nominal_length``), read again when the file changes."""
    path = os.fspath(path)
    try:
        st = os.stat(path)
        stamp = (st.st_mtime_ns, st.st_size)
    except OSError:
        stamp = ()
    return _cached(path, stamp, float(nominal_length))
