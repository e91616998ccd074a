"""Compiled kernels: state derivative (eqs. 1, 7, 10), DOP853 stepper, event location,
one-cycle return map with variational equations, and Newton on the return map (eq. 9).

No Python objects in here: the joint and the pulse arrive as a flat float64 vector built by
:func:`pack`; workspaces are allocated once per call of the outermost kernel.

State vector ``x`` (SI units)::

    0 theta, 1 omega, 2 P_AM, 3 int P_AM dV_1 (eq. 10), 4 energy dissipated by damping,
    5 + 3k .. 7 + 3k: d(theta, omega, P_AM)/d q_k for q = (theta_0, P_0, dt, P_N, dP).

The first ``NBASE + 3 nq`` entries are integrated: nq = 0 for a plain run, NQ_MAP = 3 for
Newton and the dead-beat gain, NQ = 5 with the sensitivities to the pressures too.
"""

import math

import numpy as np
from numba import njit
from scipy.integrate._ivp import dop853_coefficients as _dop

from .muscle import force, force_dpressure, force_dstrain, strains, volume_dlength

# --- Butcher tableau of DOP853 (Hairer, Norsett & Wanner), taken from scipy as data ---
_NS = 12
_A = np.ascontiguousarray(_dop.A[:_NS, :_NS])
_B = np.ascontiguousarray(_dop.B)
_E3 = np.ascontiguousarray(_dop.E3)
_E5 = np.ascontiguousarray(_dop.E5)

# --- layout of the parameter vector -------------------------------------------------
K_MGL, K_INERTIA, K_RADIUS, K_COEF, K_L0, K_U0, K_B = 0, 1, 2, 3, 4, 5, 6
K_DAMP, K_DDAMP, K_TAU, K_PN, K_DP, K_WIDTH = 7, 8, 9, 10, 11, 12
K_HMAX, K_RTOL, K_TMAX, K_PSCALE = 13, 14, 15, 16
K_INV_TAU, K_INV_INERTIA = 17, 18
NPAR = 19

# --- layout of the state ----------------------------------------------------------------
X_THETA, X_OMEGA, X_P, X_WORK, X_DISS = 0, 1, 2, 3, 4
NBASE = 5
Q_THETA0, Q_P0, Q_WIDTH, Q_PN, Q_DP = 0, 1, 2, 3, 4
NQ_MAP = 3
NQ = 5
NFULL = NBASE + 3 * NQ
_NWS = _NS + 4  # workspace rows: 13 stage derivatives, x_new, x_tmp, spare

# --- status codes -------------------------------------------------------------------
SEG_END = 0  # reached t_end
SEG_TRIGGER = 1  # stopped at a downward zero crossing of omega (a positive peak)
SEG_FULL = 2  # the recording buffer is full; call again to continue
ERR_STEP = -1  # step size underflow
ERR_NONFINITE = -2  # the state became NaN or infinite
ERR_OVER_TOP = -3  # |theta| > pi: the pendulum went over the top
ERR_NOT_PEAK = -4  # the start of a cycle is not a positive peak
ERR_PULSE_TOO_LONG = -5  # the next peak came before the pulse ended
ERR_NO_RETURN = -6  # no next peak within t_max: the swing died out
ERR_NOT_CONVERGED = -7  # Newton did not converge
ERR_BAD_FIXED_POINT = -8  # Newton left the domain (theta <= 0)
ERR_SINGULAR = -9  # the Newton matrix is singular
ERR_INVALID_SETTING = -10  # a sweep point outside the allowed settings (not computed)

# --- layout of a summarized limit cycle (see `summarize`) ---------------------------------
R_STATUS, R_ITER, R_THETA, R_P, R_PERIOD = 0, 1, 2, 3, 4
R_M1RE, R_M1IM, R_M2RE, R_M2IM = 5, 6, 7, 8  # multipliers, largest modulus first
R_POWER, R_DISS, R_DWIDTH, R_DPN, R_DDP, R_GAIN, R_THMIN, R_THMAX = 9, 10, 11, 12, 13, 14, 15, 16
R_JAC = 17  # 2 x 2 Jacobian of the return map, row major
R_SENS_THETA = 21  # dTheta_F/d(dt, P_N, dP) at the fixed point
R_SENS_PERIOD = 24  # dT_F/d(dt, P_N, dP)
NRES = 27

# --- layout of the return-map output ----------------------------------------------------
O_THETA, O_P, O_PERIOD, O_WORK, O_DISS, O_THMIN, O_THMAX, O_STEPS = 0, 1, 2, 3, 4, 5, 6, 7
O_JAC = 8  # 3 x NQ matrix d(theta_1, P_1, T)/d(theta_0, P_0, P_N, dP, dt), row major
NOUT = O_JAC + 3 * NQ


@njit(cache=True, nogil=True)
def rhs(x, par, on, torque, n, dx):
    """dx/dt: pressure lag (1), pendulum (7) with damping (8), power (10) and sensitivities."""
    theta = x[X_THETA]
    omega = x[X_OMEGA]
    p = x[X_P]
    r = par[K_RADIUS]
    coef = par[K_COEF]
    l0 = par[K_L0]
    inv_i = par[K_INV_INERTIA]
    inv_tau = par[K_INV_TAU]
    pn = par[K_PN]
    damp = par[K_DAMP]
    e1, e2 = strains(theta, par[K_U0], r, l0)  # eq. (6)
    supply = pn + par[K_DP] if on else pn
    dx[X_THETA] = omega
    dx[X_OMEGA] = (  # eq. (7)
        -par[K_MGL] * math.sin(theta) - r * force(e1, p, coef) + r * force(e2, pn, coef) + torque
    ) * inv_i - damp * omega
    dx[X_P] = (supply - p) * inv_tau  # eq. (1)
    length1 = l0 + par[K_U0] + r * theta
    dx[X_WORK] = p * volume_dlength(length1, par[K_B], coef) * r * omega  # eq. (10)
    dx[X_DISS] = par[K_INERTIA] * damp * omega * omega
    if n > NBASE:
        # Jacobian of (theta, omega, P) rows; theta row is (0, 1, 0), P row (0, 0, -1/tau)
        a = (
            -par[K_MGL] * math.cos(theta)
            - r * r / l0 * (force_dstrain(e1, p, coef) + force_dstrain(e2, pn, coef))
        ) * inv_i
        c = -r * force_dpressure(e1, coef) * inv_i
        for j in range(NBASE, n, 3):
            dx[j] = x[j + 1]
            dx[j + 1] = a * x[j] - damp * x[j + 1] + c * x[j + 2]
            dx[j + 2] = -x[j + 2] * inv_tau
        if n > NBASE + 3 * Q_PN:  # forcing of the pressure columns by d f / d q
            j = NBASE + 3 * Q_PN
            dx[j + 1] += r * force_dpressure(e2, coef) * inv_i - par[K_DDAMP] * omega
            dx[j + 2] += inv_tau
            if on:
                dx[NBASE + 3 * Q_DP + 2] += inv_tau


@njit(cache=True, nogil=True)
def _error_scale(x, i, par):
    """Per-component error scale of the step control (absolute part by typical size)."""
    rtol = par[K_RTOL]
    if i == X_P:
        return rtol * (par[K_PSCALE] + abs(x[i]))
    return rtol * (1.0 + abs(x[i]))


@njit(cache=True, nogil=True)
def step(x, h, par, on, torque, n, ws):
    """One DOP853 step of size h from x; ws[0] must hold f(x).

    Leaves x_new in ws[13] and f(x_new) in ws[12]; returns the scaled error norm.
    """
    tmp = ws[14]
    for s in range(1, _NS):
        for i in range(n):
            tmp[i] = 0.0
        for j in range(s):  # the tableau is sparse: skip its zeros, sum contiguously
            a = _A[s, j]
            if a != 0.0:
                for i in range(n):
                    tmp[i] += a * ws[j, i]
        for i in range(n):
            tmp[i] = x[i] + h * tmp[i]
        rhs(tmp, par, on, torque, n, ws[s])
    xnew = ws[13]
    for i in range(n):
        xnew[i] = 0.0
    for j in range(_NS):
        b = _B[j]
        if b != 0.0:
            for i in range(n):
                xnew[i] += b * ws[j, i]
    for i in range(n):
        xnew[i] = x[i] + h * xnew[i]
    rhs(xnew, par, on, torque, n, ws[12])
    # error of the state proper (theta, omega, P, work, dissipation)
    e5 = 0.0
    e3 = 0.0
    for i in range(NBASE):
        a5 = 0.0
        a3 = 0.0
        for j in range(_NS + 1):
            a5 += _E5[j] * ws[j, i]
            a3 += _E3[j] * ws[j, i]
        sc = max(_error_scale(x, i, par), _error_scale(xnew, i, par))
        e5 += (a5 / sc) ** 2
        e3 += (a3 / sc) ** 2
    if e5 == 0.0 and e3 == 0.0:
        return 0.0
    return abs(h) * e5 / math.sqrt((e5 + 0.01 * e3) * NBASE)


@njit(cache=True, nogil=True)
def _hermite(s, h, y0, y1, d0, d1):
    """Cubic Hermite interpolant on a step of size h at fraction s (values y, slopes d)."""
    s2 = s * s
    s3 = s2 * s
    return (
        (2 * s3 - 3 * s2 + 1) * y0
        + (s3 - 2 * s2 + s) * h * d0
        + (-2 * s3 + 3 * s2) * y1
        + (s3 - s2) * h * d1
    )


@njit(cache=True, nogil=True)
def _first_down_crossing(h, w0, w1, d0, d1):
    """Fraction s in (0, 1] where the cubic of omega first falls through zero, or -1."""
    m = 16
    prev = w0
    sprev = 0.0
    for k in range(1, m + 1):
        s = k / m
        cur = w1 if k == m else _hermite(s, h, w0, w1, d0, d1)
        if prev > 0.0 and cur <= 0.0:
            lo = sprev
            hi = s
            for _ in range(60):
                mid = 0.5 * (lo + hi)
                if _hermite(mid, h, w0, w1, d0, d1) > 0.0:
                    lo = mid
                else:
                    hi = mid
            return hi
        prev = cur
        sprev = s
    return -1.0


@njit(cache=True, nogil=True)
def _locate_trigger(x, h_guess, h_max, par, on, torque, n, ws):
    """Newton on the step size: the exact step from x that ends with omega = 0.

    Leaves that step's end state in ws[13] (and its derivative in ws[12]); returns it.
    A last correction below 1e-12 s is not stepped again: it moves theta by omega * dh,
    which is zero to the same order at the peak.
    """
    h = h_guess
    for _ in range(12):
        step(x, h, par, on, torque, n, ws)
        w = ws[13, X_OMEGA]
        dw = ws[12, X_OMEGA]
        if dw == 0.0:
            break
        dh = -w / dw
        if abs(dh) <= 1e-12 * (1.0 + h):
            break
        h = min(max(h + dh, 0.0), h_max)
    return h


@njit(cache=True, nogil=True)
def segment(x, t, t_end, h, par, on, torque, n, detect, guard, ws, rec, nrec, ext):
    """Integrate x from t to t_end with the supply on/off and a constant external torque.

    Lands exactly on t_end. With ``detect`` it stops at the first downward zero crossing of
    omega (located to root precision). With ``guard`` it fails when |theta| > pi. Accepted
    steps are recorded in rec[nrec] = (t, theta, omega, P) while room lasts. ext[0], ext[1]
    track the smallest and largest theta (peaks located by cubic interpolation).

    Returns (status, t, h, nrec, steps).
    """
    hmax = par[K_HMAX]
    rhs(x, par, on, torque, n, ws[0])
    steps = 0
    cap = rec.shape[0]
    while t < t_end:
        if nrec >= cap and cap > 0:
            return SEG_FULL, t, h, nrec, steps
        h = min(h, hmax)
        last = t + h >= t_end
        if last:
            h = t_end - t
        err = step(x, h, par, on, torque, n, ws)
        if not (err <= 1.0):  # rejected (or NaN)
            if not math.isfinite(err):
                h *= 0.2
            else:
                h *= max(0.2, 0.9 * err ** (-1.0 / 8.0))
            if h < 1e-14 * (1.0 + abs(t)):
                return ERR_STEP, t, h, nrec, steps
            continue
        steps += 1
        w0 = x[X_OMEGA]
        w1 = ws[13, X_OMEGA]
        d0 = ws[0, X_OMEGA]
        d1 = ws[12, X_OMEGA]
        if detect:
            s = -1.0
            if (w0 > 0.0 and w1 <= 0.0) or (d0 * d1 < 0.0 and (w0 > 0.0 or w1 <= 0.0)):
                s = _first_down_crossing(h, w0, w1, d0, d1)
            if s > 0.0:
                hs = _locate_trigger(x, s * h, h, par, on, torque, n, ws)
                for i in range(n):
                    x[i] = ws[13, i]
                t = t + hs
                ext[1] = max(ext[1], x[X_THETA])
                if cap > 0:
                    rec[nrec, 0] = t
                    rec[nrec, 1] = x[X_THETA]
                    rec[nrec, 2] = x[X_OMEGA]
                    rec[nrec, 3] = x[X_P]
                    nrec += 1
                return SEG_TRIGGER, t, h, nrec, steps
        # negative peak (upward crossing): smallest theta by cubic interpolation
        if w0 < 0.0 and w1 >= 0.0:
            lo = 0.0
            hi = 1.0
            for _ in range(50):
                mid = 0.5 * (lo + hi)
                if _hermite(mid, h, w0, w1, d0, d1) < 0.0:
                    lo = mid
                else:
                    hi = mid
            th = _hermite(lo, h, x[X_THETA], ws[13, X_THETA], w0, w1)
            ext[0] = min(ext[0], th)
        for i in range(n):
            x[i] = ws[13, i]
            ws[0, i] = ws[12, i]
        t = t_end if last else t + h
        ext[0] = min(ext[0], x[X_THETA])
        ext[1] = max(ext[1], x[X_THETA])
        if not math.isfinite(x[X_THETA] + x[X_OMEGA] + x[X_P]):
            return ERR_NONFINITE, t, h, nrec, steps
        if guard and abs(x[X_THETA]) > math.pi:
            return ERR_OVER_TOP, t, h, nrec, steps
        if cap > 0:
            rec[nrec, 0] = t
            rec[nrec, 1] = x[X_THETA]
            rec[nrec, 2] = x[X_OMEGA]
            rec[nrec, 3] = x[X_P]
            nrec += 1
        if err == 0.0:
            h *= 10.0
        else:
            h *= min(10.0, 0.9 * err ** (-1.0 / 8.0))
    return SEG_END, t, h, nrec, steps


@njit(cache=True, nogil=True)
def return_map(theta0, p0, par, n, ws, out):
    """One cycle from a trigger (theta0, omega = 0, P_AM = p0) to the next (eq. 9).

    With n == NFULL also the derivatives of (theta_1, P_1, T) with respect to
    (theta_0, P_0, P_N, dP, dt), corrected for the moving return time. Returns a status.
    """
    x = ws[15]
    for i in range(n):
        x[i] = 0.0
    x[X_THETA] = theta0
    x[X_P] = p0
    if n > NBASE:
        x[NBASE + 3 * Q_THETA0] = 1.0
        x[NBASE + 3 * Q_P0 + 2] = 1.0
    rhs(x, par, True, 0.0, n, ws[0])
    if not (theta0 > 0.0 and ws[0, X_OMEGA] < 0.0):
        return ERR_NOT_PEAK
    rec = np.empty((0, 4))
    ext = np.empty(2)
    ext[0] = theta0
    ext[1] = theta0
    h = min(par[K_HMAX], 0.25 * par[K_TAU])
    width = par[K_WIDTH]
    st, t, h, _, s1 = segment(x, 0.0, width, h, par, True, 0.0, n, True, True, ws, rec, 0, ext)
    if st == SEG_TRIGGER:
        return ERR_PULSE_TOO_LONG
    if st < 0:
        return st
    if n > NBASE:  # the pulse end moves with dt: jump (f_on - f_off) = dP/tau in P
        x[NBASE + 3 * Q_WIDTH + 2] += par[K_DP] / par[K_TAU]
    h = min(h, 0.25 * par[K_TAU])
    st, t, h, _, s2 = segment(
        x, width, par[K_TMAX], h, par, False, 0.0, n, True, True, ws, rec, 0, ext
    )
    if st == SEG_END:
        return ERR_NO_RETURN
    if st < 0:
        return st
    out[O_THETA] = x[X_THETA]
    out[O_P] = x[X_P]
    out[O_PERIOD] = t
    out[O_WORK] = x[X_WORK]
    out[O_DISS] = x[X_DISS]
    out[O_THMIN] = ext[0]
    out[O_THMAX] = ext[1]
    out[O_STEPS] = s1 + s2
    if n > NBASE:
        rhs(x, par, False, 0.0, n, ws[0])
        wdot = ws[0, X_OMEGA]
        pdot = ws[0, X_P]
        for k in range((n - NBASE) // 3):
            j = NBASE + 3 * k
            dt = -x[j + 1] / wdot  # dT/dq from omega(T) = 0
            out[O_JAC + k] = x[j] + x[X_OMEGA] * dt
            out[O_JAC + NQ + k] = x[j + 2] + pdot * dt
            out[O_JAC + 2 * NQ + k] = dt
    return 0


@njit(cache=True, nogil=True)
def fixed_point(theta_guess, p_guess, par, n, xtol, maxit, ws, out, y):
    """Newton-Raphson on P(y) - y = 0 (eq. 9) with y = (theta, P_AM) on the section.

    On success y holds the fixed point and ``out`` the return map evaluated within xtol
    of it. Returns (status, iterations).
    """
    y[0] = theta_guess
    y[1] = p_guess
    pscale = par[K_PSCALE]
    for it in range(1, maxit + 1):
        st = return_map(y[0], y[1], par, n, ws, out)
        if st < 0:
            return st, it
        f0 = out[O_THETA] - y[0]
        f1 = (out[O_P] - y[1]) / pscale
        # Newton matrix in scaled variables (theta, P/pscale)
        j00 = out[O_JAC + Q_THETA0] - 1.0
        j01 = out[O_JAC + Q_P0] * pscale
        j10 = out[O_JAC + NQ + Q_THETA0] / pscale
        j11 = out[O_JAC + NQ + Q_P0] - 1.0
        det = j00 * j11 - j01 * j10
        if det == 0.0 or not math.isfinite(det):
            return ERR_SINGULAR, it
        d0 = -(j11 * f0 - j01 * f1) / det
        d1 = -(-j10 * f0 + j00 * f1) / det
        if not (math.isfinite(d0) and math.isfinite(d1)):
            return ERR_SINGULAR, it
        lam = 1.0
        if abs(d0) > 0.5 * y[0]:  # keep theta positive while far from the solution
            lam = 0.5 * y[0] / abs(d0)
        y[0] += lam * d0
        y[1] += lam * d1 * pscale
        if lam == 1.0 and abs(d0) <= xtol and abs(d1) <= xtol:
            return 0, it
        if not (y[0] > 0.0):
            return ERR_BAD_FIXED_POINT, it
    return ERR_NOT_CONVERGED, maxit


@njit(cache=True, nogil=True)
def summarize(status, iterations, y, out, n, res):
    """Fill ``res`` (layout R_*) from a Newton result: multipliers (eigenvalues of the 2 x 2
    Jacobian), power (10), dead-beat gain (16) and the fixed-point sensitivities."""
    for i in range(NRES):
        res[i] = np.nan
    res[R_STATUS] = status
    res[R_ITER] = iterations
    if status < 0:
        return
    nq = (n - NBASE) // 3
    period = out[O_PERIOD]
    res[R_THETA] = y[0]
    res[R_P] = y[1]
    res[R_PERIOD] = period
    res[R_POWER] = out[O_WORK] / period
    res[R_DISS] = out[O_DISS] / period
    res[R_THMIN] = out[O_THMIN]
    res[R_THMAX] = out[O_THMAX]
    m00 = out[O_JAC + Q_THETA0]
    m01 = out[O_JAC + Q_P0]
    m10 = out[O_JAC + NQ + Q_THETA0]
    m11 = out[O_JAC + NQ + Q_P0]
    res[R_JAC], res[R_JAC + 1], res[R_JAC + 2], res[R_JAC + 3] = m00, m01, m10, m11
    tr = m00 + m11
    disc = (m00 - m11) ** 2 + 4.0 * m01 * m10
    if disc >= 0.0:
        sq = math.sqrt(disc)
        l1 = 0.5 * (tr + sq)
        l2 = 0.5 * (tr - sq)
        if abs(l2) > abs(l1):
            l1, l2 = l2, l1
        res[R_M1RE], res[R_M1IM], res[R_M2RE], res[R_M2IM] = l1, 0.0, l2, 0.0
    else:
        sq = math.sqrt(-disc)
        res[R_M1RE], res[R_M1IM], res[R_M2RE], res[R_M2IM] = 0.5 * tr, 0.5 * sq, 0.5 * tr, -0.5 * sq
    # fixed-point sensitivities: dy_F/dq = (I - M)^-1 dP/dq, dT_F/dq = dT/dy dy_F/dq + dT/dq
    a00 = 1.0 - m00
    a01 = -m01
    a10 = -m10
    a11 = 1.0 - m11
    det = a00 * a11 - a01 * a10
    for k in range(Q_WIDTH, nq):
        b0 = out[O_JAC + k]
        b1 = out[O_JAC + NQ + k]
        dth = (a11 * b0 - a01 * b1) / det
        dp = (-a10 * b0 + a00 * b1) / det
        res[R_SENS_THETA + k - Q_WIDTH] = dth
        res[R_SENS_PERIOD + k - Q_WIDTH] = (
            out[O_JAC + 2 * NQ + Q_THETA0] * dth
            + out[O_JAC + 2 * NQ + Q_P0] * dp
            + out[O_JAC + 2 * NQ + k]
        )
        if k == Q_WIDTH:
            res[R_DWIDTH] = b0
        elif k == Q_PN:
            res[R_DPN] = b0
        else:
            res[R_DDP] = b0
    res[R_GAIN] = -res[R_M1RE] / res[R_DWIDTH]  # eq. (16)


# starting peak angles [rad] tried in turn when there is no neighbour to start from
COLD_GUESSES = np.array([0.175, 0.06, 0.35, 0.02, 0.5])


@njit(cache=True, nogil=True)
def solve_point(par, theta_guess, p_guess, n, xtol, maxit, ws, out, y, res):
    """Newton from (theta_guess, p_guess) if theta_guess > 0, then from the cold guesses
    until one converges. Fills res (layout R_*); a failure keeps the first status."""
    first = 0
    it = 0
    if theta_guess > 0.0:
        first, it = fixed_point(theta_guess, p_guess, par, n, xtol, maxit, ws, out, y)
    st = first
    if theta_guess <= 0.0 or st < 0:
        for g in COLD_GUESSES:
            st, it2 = fixed_point(g, par[K_PN], par, n, xtol, maxit, ws, out, y)
            it += it2
            if first == 0:
                first = st
            if st == 0:
                break
    summarize(st if st == 0 else first, it, y, out, n, res)


@njit(cache=True, nogil=True)
def solve_path(pars, predict, n, xtol, maxit, results):
    """Limit cycles along a path of settings (rows of ``pars``), each Newton warm-started
    from its computed neighbours: predict[i] = 0 cold start, 1 from the previous point,
    2 by linear extrapolation of the two previous ones, -1 an invalid setting to skip.
    Fills results[i] (layout R_*)."""
    ws = np.zeros((_NWS, NFULL))
    out = np.zeros(NOUT)
    y = np.zeros(2)
    for i in range(pars.shape[0]):
        if predict[i] < 0:
            summarize(ERR_INVALID_SETTING, 0, y, out, n, results[i])
            continue
        th = -1.0
        pg = pars[i, K_PN]
        if predict[i] >= 1 and results[i - 1, R_STATUS] == 0:
            th = results[i - 1, R_THETA]
            if predict[i] == 2 and results[i - 2, R_STATUS] == 0:
                th = 2.0 * th - results[i - 2, R_THETA]
            pg += results[i - 1, R_P] - pars[i - 1, K_PN]
        solve_point(pars[i], th, pg, n, xtol, maxit, ws, out, y, results[i])


@njit(cache=True, nogil=True)
def sample_run(x, times, par, on, out):
    """Integrate from times[0] (state x, NBASE entries) through each later time without
    triggers, landing exactly on each: out[k] = (theta, omega, P_AM) at times[k]."""
    ws = np.zeros((_NWS, NFULL))
    rec = np.empty((0, 4))
    ext = np.zeros(2)
    t = times[0]
    h = min(par[K_HMAX], 0.25 * par[K_TAU])
    for i in range(3):
        out[0, i] = x[i]
    for k in range(1, times.shape[0]):
        st, t, h, _, _ = segment(
            x, t, times[k], h, par, on, 0.0, NBASE, False, False, ws, rec, 0, ext
        )
        if st < 0:
            return st
        for i in range(3):
            out[k, i] = x[i]
    return 0


def new_workspace():
    """Workspace for the kernels: stage derivatives, x_new, x_tmp and x."""
    return np.zeros((_NWS, NFULL))


def pack(joint, pulse, *, rtol=1e-10, max_step=None, t_max=None):
    """The flat parameter vector of the kernels for a joint and a pulse."""
    return pack_many(
        joint,
        pulse.p_nominal,
        pulse.delta_p,
        pulse.width,
        rtol=rtol,
        max_step=max_step,
        t_max=t_max,
    )[0]


def pack_many(joint, p_nominal, delta_p, width, *, rtol=1e-10, max_step=None, t_max=None):
    """Parameter vectors, one row per setting, for arrays of (P_N, dP, dt) (broadcast)."""
    pn, dp, w = np.broadcast_arrays(
        *(np.atleast_1d(np.asarray(v, float)) for v in (p_nominal, delta_p, width))
    )
    omega_b = joint.natural_frequencies(pn)
    period_b = 2.0 * math.pi / omega_b
    par = np.empty((pn.size, NPAR))
    par[:, K_MGL] = joint.mass * joint.gravity * joint.com_distance
    par[:, K_INERTIA] = joint.inertia
    par[:, K_RADIUS] = joint.radius
    par[:, K_COEF] = joint.force_coefficient
    par[:, K_L0] = joint.rest_length
    par[:, K_U0] = joint.pre_elongation
    par[:, K_B] = joint.thread_length
    par[:, K_DAMP] = 2.0 * joint.beta * omega_b  # eq. (8): 2 k r^2 / I_P
    par[:, K_DDAMP] = joint.beta * joint._stiffness_slope() / omega_b  # 2 beta d omega_B/dP_N
    par[:, K_TAU] = joint.time_constant
    par[:, K_PN] = pn.ravel()
    par[:, K_DP] = dp.ravel()
    par[:, K_WIDTH] = w.ravel()
    # a step of period/10 holds at most one crossing of omega in a normal swing; the
    # in-step check of omega' in `segment` catches the others
    par[:, K_HMAX] = (period_b / 10.0).ravel() if max_step is None else max_step
    par[:, K_RTOL] = rtol
    par[:, K_TMAX] = (6.0 * period_b).ravel() if t_max is None else t_max
    par[:, K_PSCALE] = joint.p_max
    par[:, K_INV_TAU] = 1.0 / joint.time_constant
    par[:, K_INV_INERTIA] = 1.0 / joint.inertia
    return par
