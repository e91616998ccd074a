"""Linear algebra for the small matrices of the cycle machinery (m <= 6): a linear solve and
the eigenvalues of a return map's Jacobian, written out so that they compile quickly
(LAPACK's bindings cost numba seconds to compile for matrices this small)."""

import math

import numpy as np

from . import kernel


@kernel
def lin_solve(a, b, m, z):
    """Solve the m x m system a z = b by Gaussian elimination with partial pivoting
    (a and b are overwritten). Returns False when a is singular."""
    for k in range(m):
        piv = k
        big = abs(a[k, k])
        for i in range(k + 1, m):
            if abs(a[i, k]) > big:
                big = abs(a[i, k])
                piv = i
        if big == 0.0 or not math.isfinite(big):
            return False
        if piv != k:
            for j in range(m):
                a[k, j], a[piv, j] = a[piv, j], a[k, j]
            b[k], b[piv] = b[piv], b[k]
        for i in range(k + 1, m):
            f = a[i, k] / a[k, k]
            for j in range(k, m):
                a[i, j] -= f * a[k, j]
            b[i] -= f * b[k]
    for i in range(m - 1, -1, -1):
        s = b[i]
        for j in range(i + 1, m):
            s -= a[i, j] * z[j]
        z[i] = s / a[i, i]
    return True


@kernel
def _char_poly(a, m, c):
    """Coefficients of det(lambda I - a) = sum_k c[k] lambda^(m-k), c[0] = 1
    (Faddeev-LeVerrier)."""
    mk = np.zeros((m, m))
    am = np.zeros((m, m))
    c[0] = 1.0
    for k in range(1, m + 1):
        for i in range(m):  # M_k = A M_{k-1} + c_{k-1} I
            for j in range(m):
                s = 0.0
                for q in range(m):
                    s += a[i, q] * mk[q, j]
                am[i, j] = s
        for i in range(m):
            for j in range(m):
                mk[i, j] = am[i, j]
            mk[i, i] += c[k - 1]
        tr = 0.0
        for i in range(m):
            for q in range(m):
                tr += a[i, q] * mk[q, i]
        c[k] = -tr / k


@kernel
def _poly_eval(c, m, z):
    """p(z) and p'(z) of the monic polynomial with coefficients c (Horner)."""
    p = complex(c[0], 0.0)
    dp = complex(0.0, 0.0)
    for k in range(1, m + 1):
        dp = dp * z + p
        p = p * z + c[k]
    return p, dp


@kernel
def eigenvalues(a, m, re, im):
    """Eigenvalues of the m x m real matrix a into (re, im), largest modulus first."""
    if m == 1:
        re[0] = a[0, 0]
        im[0] = 0.0
        return
    if m == 2:
        tr = a[0, 0] + a[1, 1]
        disc = (a[0, 0] - a[1, 1]) ** 2 + 4.0 * a[0, 1] * a[1, 0]
        if disc >= 0.0:
            sq = math.sqrt(disc)
            l1 = 0.5 * (tr + sq) if tr >= 0.0 else 0.5 * (tr - sq)  # no cancellation
            det = a[0, 0] * a[1, 1] - a[0, 1] * a[1, 0]
            l2 = det / l1 if l1 != 0.0 else 0.5 * (tr - sq)
            if abs(l2) > abs(l1):
                l1, l2 = l2, l1
            re[0], im[0], re[1], im[1] = l1, 0.0, l2, 0.0
        else:
            sq = math.sqrt(-disc)
            re[0], im[0], re[1], im[1] = 0.5 * tr, 0.5 * sq, 0.5 * tr, -0.5 * sq
        return
    c = np.zeros(m + 1)
    _char_poly(a, m, c)
    radius = 0.0  # a bound on the roots (Cauchy) places the start
    for k in range(1, m + 1):
        radius = max(radius, abs(c[k]))
    radius = 1.0 + radius
    for i in range(m):
        ang = 2.0 * math.pi * i / m + 0.4
        re[i] = 0.5 * radius * math.cos(ang)
        im[i] = 0.5 * radius * math.sin(ang)
    for _ in range(200):  # Aberth-Ehrlich iteration
        worst = 0.0
        for i in range(m):
            zi = complex(re[i], im[i])
            p, dp = _poly_eval(c, m, zi)
            if p == 0.0:
                continue
            ratio = p / dp if dp != 0.0 else complex(1e-3, 0.0)
            s = complex(0.0, 0.0)
            for j in range(m):
                if j != i:
                    s += 1.0 / (zi - complex(re[j], im[j]))
            w = ratio / (1.0 - ratio * s)
            zi -= w
            re[i] = zi.real
            im[i] = zi.imag
            worst = max(worst, abs(w) / max(1.0, abs(zi)))
        if worst < 1e-15:
            break
    for i in range(m):  # a real root keeps no rounding residue in its imaginary part
        if abs(im[i]) <= 1e-14 * max(1.0, math.hypot(re[i], im[i])):
            im[i] = 0.0
    for i in range(1, m):  # insertion sort, largest modulus first
        r, q = re[i], im[i]
        mod = math.hypot(r, q)
        j = i - 1
        while j >= 0 and math.hypot(re[j], im[j]) < mod:
            re[j + 1] = re[j]
            im[j + 1] = im[j]
            j -= 1
        re[j + 1] = r
        im[j + 1] = q
