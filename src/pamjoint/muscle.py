"""The McKibben muscle: Chou-Hannaford force (eq. 5), strains (eq. 6) and volume.

Each function is compiled with numba and works on scalars (inside the kernels) and on
numpy arrays (from Python). ``coefficient`` is ``Joint.force_coefficient`` = b^2/(4 pi n^2).
"""

import numpy as np
from numba import njit


@njit(cache=True)
def force(strain, pressure, coefficient):
    """Muscle force F(eps, P) [N], eq. (5) with L_0 = b/sqrt(3); zero when slack (eps <= 0)."""
    s = np.maximum(strain, 0.0)
    return coefficient * pressure * (2.0 * s + s * s)


@njit(cache=True)
def force_dstrain(strain, pressure, coefficient):
    """dF/d(eps) [N]."""
    s = np.maximum(strain, 0.0)
    return coefficient * pressure * (2.0 + 2.0 * s) * (strain > 0.0)


@njit(cache=True)
def force_dpressure(strain, coefficient):
    """dF/dP [m^2]."""
    s = np.maximum(strain, 0.0)
    return coefficient * (2.0 * s + s * s)


@njit(cache=True)
def strains(theta, pre_elongation, radius, rest_length):
    """Strains of muscle 1 and muscle 2 at joint angle theta, eq. (6)."""
    e1 = (pre_elongation + radius * theta) / rest_length
    e2 = (pre_elongation - radius * theta) / rest_length
    return e1, e2


@njit(cache=True)
def volume(length, thread_length, coefficient):
    """Muscle volume V(L) = L (b^2 - L^2)/(4 pi n^2) [m^3] (Chou-Hannaford geometry)."""
    return coefficient * length * (thread_length**2 - length**2) / thread_length**2


@njit(cache=True)
def volume_dlength(length, thread_length, coefficient):
    """dV/dL [m^2]; note F = -P dV/dL for a stretched muscle."""
    return coefficient * (thread_length**2 - 3.0 * length**2) / thread_length**2
