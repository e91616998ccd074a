"""The cycle machinery, the same for every plant: one period of the return map with its
variational equations, Newton on the fixed-point equation (eq. 9) in m dimensions, the
physical swing as a fallback, and the summary of a cycle (multipliers, sensitivities,
the dead-beat gain of eq. 16).
"""

import math

import numpy as np

from .. import kernel
from ..codes import (
    BELOW_RESOLUTION,
    DIES_OUT,
    INVALID,
    NOT_CONVERGED,
    NOT_ON_SECTION,
    OK,
    OUTSIDE,
    OVER_TOP,
    OVERSTRETCHED,
    PULSE_TOO_LONG,
    SINGULAR,
    SLACK,
    STEP_BUDGET,
    UNSTABLE,
)
from ..layout import (
    MMAX,
    NFULL,
    NJCOL,
    NNW,
    NOUT,
    NQUAD,
    NRES,
    NTALLY,
    NW_A,
    NW_B,
    NW_D,
    NW_IM,
    NW_JAC,
    NW_RE,
    NW_YCAND,
    NW_YPREV,
    NW_YS,
    NWS,
    O_JAC,
    O_PERIOD,
    O_QJAC,
    O_QUAD,
    O_REJECTED,
    O_SLACK,
    O_STEPS,
    O_SWITCHES,
    O_TJAC,
    O_VALLEY,
    O_Y,
    P_H0,
    P_HMAX,
    P_NBASE,
    P_ND,
    P_NQS,
    P_NSEC,
    P_PN,
    P_PROJ,
    P_RESET,
    P_RESOLVE,
    P_RTOL,
    P_SCALE,
    P_TMAX,
    P_WIDTH,
    P_YCOLD,
    P_YLIMIT,
    P_YPRES,
    P_YSCALE,
    POINT_MAX_STEPS,
    Q_WORK,
    R_DMAP,
    R_EVALS,
    R_GAIN,
    R_ITER,
    R_JAC,
    R_JAC_Q,
    R_MIM,
    R_MRE,
    R_PERIOD,
    R_QUAD,
    R_SENS_Q,
    R_SENS_T,
    R_SENS_Y,
    R_SLACK,
    R_STABLE,
    R_STATUS,
    R_SWITCHES,
    R_VALLEY,
    R_Y,
    REC_COLS,
    SEG_END,
    SEG_SECTION,
    T_EVALS,
    T_ITERS,
    T_REJECTED,
    T_SLACK,
    T_STEPS,
    T_SWITCHES,
    T_TOTAL,
    T_VALLEY,
    WS_FA,
    WS_FB,
    WS_G0,
    WS_GD0,
    WS_GRAD,
    WS_JAC,
    WS_X,
)
from ..linalg import eigenvalues, lin_solve
from ..variational import columns
from .integrator import segment
from .plants import (
    events,
    initial_mode,
    is_slack,
    leaves_section,
    lift,
    reset,
    rhs,
    section_gradient,
    valve_mode,
)

_NEWTON_MAX_HALVINGS = 5
# typed constants: a literal at a call site would compile the callee once more for it
_I0 = np.int64(0)
_I1 = np.int64(1)
_OK = np.int64(OK)
_INVALID = np.int64(INVALID)
_POLISH_ITER = np.int64(12)  # Newton iterations of a polish during the swing
_NO_STOP = np.zeros(1)
_SWING_FIRST = -2.0  # guess[0]: no Newton first (a neighbour's swing ran into a limit)


@kernel
def _jcol(c, m):
    """Column of O_JAC / O_TJAC that holds variational column c."""
    return c if c < m else MMAX + (c - m)


@kernel(inline="always")  # one call site
def _one_period(x, par, mode, n, ws, tally, rec0, width, nbase, nd, m, ncols):
    """The two segments of a period: the pulse (valve open for ``width``), then on to the
    section. Returns (SEG_SECTION or the status that ended it, t, mode)."""
    jw = ws[WS_JAC]
    nqs = int(par[P_NQS])
    h = min(par[P_HMAX], par[P_H0])
    t = 0.0
    if width > 0.0:
        st, t, h, _, mode = segment(x, 0.0, width, h, par, mode, n, ws, rec0, _I0, tally)
        if st == SEG_SECTION:
            return PULSE_TOO_LONG, t, mode
        if st != SEG_END:
            return st, t, mode
        off = valve_mode(x, par, mode, _I0)
        if ncols > m:  # the pulse's end moves with dt: a jump f_on - f_off in d x/d dt
            rhs(x, par, mode, nbase, ws[WS_FA], jw)
            rhs(x, par, off, nbase, ws[WS_FB], jw)
            c = nbase + m * nd
            for i in range(nd):
                x[c + i] += ws[WS_FA, i] - ws[WS_FB, i]
            c = nbase + ncols * nd + m * nqs  # ... and in the quadratures' d q/d dt
            for i in range(nqs):
                x[c + i] += ws[WS_FA, nd + i] - ws[WS_FB, nd + i]
        mode = off
        h = min(h, par[P_H0])
    st, t, h, _, mode = segment(x, t, par[P_TMAX], h, par, mode, n, ws, rec0, _I0, tally)
    if st == SEG_END:
        return DIES_OUT, t, mode
    return st, t, mode


@kernel(python=True)  # called from Python too
def return_map(y0, par, n, ws, out, tally, rec0):
    """One period from the section at coordinates y0 to the next crossing (eq. 9).

    With variational columns (n > nbase) also d y_1 / d(y_0, width, P_N, dP) and dT/d(...),
    corrected for the moving return time. Returns a status (0: returned).
    """
    nd = int(par[P_ND])
    nbase = int(par[P_NBASE])
    m = int(par[P_NSEC])
    ncols = columns(par, n)
    x = ws[WS_X]
    jw = ws[WS_JAC]
    for i in range(n):
        x[i] = 0.0
    lift(y0, x, nbase, ncols)
    width = par[P_WIDTH]
    mode = valve_mode(x, par, initial_mode(x, par), _I1 if width > 0.0 else _I0)
    rhs(x, par, mode, nbase, ws[0], jw)
    events(x, ws[0], par, mode, ws[WS_G0], ws[WS_GD0])
    if not leaves_section(x, ws[0], ws[WS_GD0, 0]):  # the way a period starts
        return NOT_ON_SECTION
    tally[T_STEPS] = 0.0
    tally[T_REJECTED] = 0.0
    tally[T_VALLEY] = x[0]
    tally[T_SWITCHES] = 0.0
    tally[T_SLACK] = 1.0 if is_slack(mode) else 0.0
    if tally[T_TOTAL] >= POINT_MAX_STEPS:
        return STEP_BUDGET
    st, t, mode = _one_period(x, par, mode, n, ws, tally, rec0, width, nbase, nd, m, ncols)
    tally[T_TOTAL] += tally[T_STEPS]
    if st != SEG_SECTION:
        return st
    if par[P_YLIMIT] > 0.0 and -tally[T_VALLEY] > par[P_YLIMIT]:
        # the valley passed the limit and came back within one step (no sign change of
        # the limit's event at the step's ends): the swing left the model all the same
        return OVERSTRETCHED if par[P_YLIMIT] < math.pi else OVER_TOP
    if ncols > 0:  # dT/dq from g(x(T)) = 0, then d x(T)/dq = S + f dT/dq
        f = ws[WS_FA]
        grad = ws[WS_GRAD]
        rhs(x, par, mode, nbase, f, jw)
        section_gradient(grad, nd)
        gf = 0.0
        for i in range(nd):
            gf += grad[i] * f[i]
        for c in range(ncols):
            off = nbase + c * nd
            gs = 0.0
            for i in range(nd):
                gs += grad[i] * x[off + i]
            dt = -gs / gf
            for i in range(nd):
                x[off + i] += f[i] * dt
            out[O_TJAC + _jcol(c, m)] = dt
            nqs = int(par[P_NQS])
            qoff = nbase + ncols * nd + c * nqs
            for q in range(nqs):  # d q(T)/d(...) = S_q + (d q/dt) dT/d(...)
                out[O_QJAC + q * NJCOL + _jcol(c, m)] = x[qoff + q] + f[nd + q] * dt
    if par[P_RESET] != 0.0:  # the jump at the section: S+ = D Delta (S + f dT/dq)
        reset(x, par, nbase, ncols)
    for i in range(m):
        idx = int(par[P_PROJ + i])
        out[O_Y + i] = x[idx]
        for c in range(ncols):
            out[O_JAC + i * NJCOL + _jcol(c, m)] = x[nbase + c * nd + idx]
    out[O_PERIOD] = t
    for q in range(NQUAD):
        out[O_QUAD + q] = x[nd + q] if nd + q < nbase else 0.0
    out[O_VALLEY] = tally[T_VALLEY]
    out[O_SWITCHES] = tally[T_SWITCHES]
    out[O_SLACK] = tally[T_SLACK]
    out[O_STEPS] = tally[T_STEPS]
    out[O_REJECTED] = tally[T_REJECTED]
    tally[T_EVALS] += 1.0
    return 0


@kernel
def _noise_floor(par, y, i):
    """How well one evaluation of the map pins coordinate i (scaled): a residual below this
    is as small as the map can tell. (Near a fixed point the map is smooth to about 1e-16;
    a change in the sequence of steps moves it by a small fraction of rtol.)"""
    return 1e-3 * par[P_RTOL] * (1.0 + abs(y[i]) / par[P_YSCALE + i])


@kernel
def newton(y, par, n, xtol, maxit, ws, out, tally, rec0, nw):
    """Damped Newton-Raphson on P(y) - y = 0 (eq. 9), y scaled by par[P_YSCALE].

    The step is halved while the map fails or the residual grows; the iteration has
    converged when the step is below xtol or the residual reaches the map's own accuracy.
    On success y holds the fixed point and ``out`` the map evaluated within the tolerance
    of it. Returns (status, iterations).
    """
    m = int(par[P_NSEC])
    a = nw[NW_A : NW_A + MMAX]
    b = nw[NW_B]
    d = nw[NW_D]
    yprev = nw[NW_YPREV]
    lam = 1.0
    fprev = math.inf
    f2 = f3 = math.inf  # the residuals one and two accepted iterations before fprev
    halvings = 0
    for it in range(1, maxit + 1):
        st = return_map(y, par, n, ws, out, tally, rec0)
        fnorm = 0.0
        noisy = st == 0
        if st == 0:
            for i in range(m):
                r = abs(out[O_Y + i] - y[i]) / par[P_YSCALE + i]
                fnorm = max(fnorm, r)
                if r > _noise_floor(par, y, i):
                    noisy = False
        if noisy:  # the residual is as small as the map can tell
            return OK, it
        if st != 0 or (fnorm > fprev and halvings < _NEWTON_MAX_HALVINGS):
            if it == 1 or halvings >= _NEWTON_MAX_HALVINGS:
                return (st if st != 0 else NOT_CONVERGED), it
            halvings += 1
            lam *= 0.5
            for i in range(m):
                y[i] = yprev[i] + lam * d[i] * par[P_YSCALE + i]
            continue
        halvings = 0
        if fnorm > 0.5 * f3:  # three iterations without halving the residual: stagnant
            return NOT_CONVERGED, it
        for i in range(m):
            si = par[P_YSCALE + i]
            b[i] = -(out[O_Y + i] - y[i]) / si
            for j in range(m):
                a[i, j] = out[O_JAC + i * NJCOL + j] * par[P_YSCALE + j] / si
            a[i, i] -= 1.0
        if not lin_solve(a, b, m, d):
            return SINGULAR, it
        step = 0.0
        for i in range(m):
            if not math.isfinite(d[i]):
                return SINGULAR, it
            step = max(step, abs(d[i]))
        lam = 1.0
        d0 = abs(d[0] * par[P_YSCALE])
        if d0 > 0.5 * abs(y[0]):  # keep coordinate 0 (an amplitude) away from zero
            lam = 0.5 * abs(y[0]) / d0
        for i in range(m):
            yprev[i] = y[i]
            y[i] += lam * d[i] * par[P_YSCALE + i]
        if lam == 1.0 and step <= xtol:
            return OK, it
        if not (y[0] > 0.0):
            return NOT_ON_SECTION, it
        f3 = f2
        f2 = fprev
        fprev = fnorm
    return NOT_CONVERGED, maxit


@kernel
def _jacobian(par, out, jac):
    """The m x m Jacobian of the map from its evaluation ``out``."""
    m = int(par[P_NSEC])
    for i in range(m):
        for j in range(m):
            jac[i, j] = out[O_JAC + i * NJCOL + j]


@kernel
def _stable(par, out, nw):
    """True when every eigenvalue of the map's Jacobian lies inside the unit circle."""
    m = int(par[P_NSEC])
    jac = nw[NW_JAC : NW_JAC + MMAX]
    _jacobian(par, out, jac)
    re = nw[NW_RE]
    im = nw[NW_IM]
    eigenvalues(jac, m, re, im)
    return math.hypot(re[0], im[0]) < 1.0


@kernel
def _unresolved(par, y, out):
    """True when the cycle's size (section coordinate 0) or the work of its pulse lies
    within par[P_RESOLVE] times the integrator's absolute error (rtol x the component's
    error scale): its figures would be the integrator's noise (0: no such check)."""
    tol = par[P_RESOLVE] * par[P_RTOL]
    if tol <= 0.0:
        return False
    work = out[O_QUAD + Q_WORK]
    return (
        y[0] < tol * par[P_SCALE + int(par[P_PROJ])]
        or work < tol * par[P_SCALE + int(par[P_ND]) + Q_WORK]
    )


@kernel(python=True)  # called from Python too
def summarize(status, iterations, par, y, out, nw, res, nparam):
    """Fill res (layout R_*) from the map evaluated at a fixed point y: multipliers,
    stability, the one-step and fixed-point sensitivities, the dead-beat gain (16), and the
    final status (unstable > slack-muscle > outside-working-area > ok). Only the first
    ``nparam`` of the sensitivities to (width, P_N, dP) were integrated."""
    evals = res[R_EVALS]
    for i in range(NRES):
        res[i] = np.nan
    res[R_EVALS] = evals
    res[R_STATUS] = status
    res[R_ITER] = iterations
    if status != OK:
        return
    m = int(par[P_NSEC])
    period = out[O_PERIOD]
    res[R_PERIOD] = period
    res[R_VALLEY] = out[O_VALLEY]
    res[R_SWITCHES] = out[O_SWITCHES]
    res[R_SLACK] = out[O_SLACK]
    for q in range(NQUAD):
        res[R_QUAD + q] = out[O_QUAD + q]
    jac = nw[NW_JAC : NW_JAC + MMAX]
    _jacobian(par, out, jac)
    for i in range(m):
        res[R_Y + i] = y[i]
        for j in range(m):
            res[R_JAC + i * MMAX + j] = jac[i, j]
        for q in range(nparam):
            res[R_JAC_Q + i * 3 + q] = out[O_JAC + i * NJCOL + MMAX + q]
    re = res[R_MRE : R_MRE + MMAX]
    im = res[R_MIM : R_MIM + MMAX]
    eigenvalues(jac, m, re, im)
    stable = math.hypot(re[0], im[0]) < 1.0
    res[R_STABLE] = 1.0 if stable else 0.0
    # fixed-point sensitivities: dy_F/dq = (I - J)^-1 dP/dq, dT_F/dq = dT/dy dy_F/dq + dT/dq
    a = nw[NW_A : NW_A + MMAX]
    b = nw[NW_B]
    z = nw[NW_D]
    for q in range(nparam):
        res[R_DMAP + q] = out[O_JAC + MMAX + q]
        for i in range(m):
            b[i] = out[O_JAC + i * NJCOL + MMAX + q]
            for j in range(m):
                a[i, j] = (1.0 if i == j else 0.0) - jac[i, j]
        if lin_solve(a, b, m, z):
            res[R_SENS_Y + q] = z[0]
            s = out[O_TJAC + MMAX + q]
            for j in range(m):
                s += out[O_TJAC + j] * z[j]
            res[R_SENS_T + q] = s
            for k in range(int(par[P_NQS])):  # d q_F/d(...) = dq/dy dy_F/d(...) + dq/d(...)
                row = O_QJAC + k * NJCOL
                s = out[row + MMAX + q]
                for j in range(m):
                    s += out[row + j] * z[j]
                res[R_SENS_Q + 3 * k + q] = s
    res[R_GAIN] = -res[R_MRE] / res[R_DMAP]  # eq. (16)
    if _unresolved(par, y, out):
        res[R_STATUS] = BELOW_RESOLUTION
    elif not stable:
        res[R_STATUS] = UNSTABLE
    elif out[O_SLACK] > 0.0:
        res[R_STATUS] = SLACK
    elif par[P_WIDTH] > 0.5 * period:
        res[R_STATUS] = OUTSIDE


@kernel(inline="always")  # one call site
def _swing(par, ys, y, nbase, nfull, xtol, swing_budget, ws, out, tally, rec0, nw):
    """The physical swing from ys: the map iterated as the pendulum swings. Newton polishes
    the peaks' Aitken extrapolation whenever they contract (into y); a swing projected to
    pass the model's limit is tested once just below it. Returns OK (a stable cycle in y,
    the map at it in out), the status that ended the swing, or NOT_CONVERGED after
    ``swing_budget`` periods. Newton's iterations are added to tally[T_ITERS]."""
    m = int(par[P_NSEC])
    next_polish = 3
    dprev = 0.0  # the last increment of the peak y[0]
    eprev = -1.0  # the swing's extent max(y[0], -valley) one period ago
    einc = 0.0
    ratio_prev = 2.0
    tested = False
    for k in range(1, swing_budget + 1):
        st = return_map(ys, par, nbase, ws, out, tally, rec0)
        if st != OK:
            return st
        dy = 0.0
        inc = out[O_Y] - ys[0]
        for i in range(m):
            dy = max(dy, abs(out[O_Y + i] - ys[i]) / par[P_YSCALE + i])
            ys[i] = out[O_Y + i]
        extent = max(ys[0], -out[O_VALLEY])
        beyond = False  # the swing is projected to pass the model's limit
        if eprev >= 0.0 and par[P_YLIMIT] > 0.0:
            e_inc = extent - eprev
            if e_inc > 0.0 and einc > 0.0:
                ratio = e_inc / einc
                ahead = math.inf if ratio >= 1.0 else extent + e_inc * ratio / (1.0 - ratio)
                beyond = ahead > par[P_YLIMIT]
                if beyond and not tested and (ratio >= 1.0 or abs(ratio - ratio_prev) < 0.05):
                    # test the map just below the limit (steady ratios only)
                    tested = True
                    for i in range(m):
                        y[i] = ys[i]
                    y[0] = 0.97 * par[P_YLIMIT]
                    st = return_map(y, par, nbase, ws, out, tally, rec0)
                    if st != OK:
                        return st
                    if out[O_Y] > y[0]:  # it grows there too: go on from there
                        for i in range(m):
                            ys[i] = out[O_Y + i]
                        dprev = 0.0
                        eprev = -1.0
                        continue
                ratio_prev = ratio
            einc = e_inc
        eprev = extent
        ratio = inc / dprev if dprev != 0.0 else 2.0
        dprev = inc
        if dy == 0.0:
            next_polish = k
        if k >= next_polish and abs(ratio) < 0.98 and not beyond:
            # the peaks contract: polish with Newton from their Aitken extrapolation
            next_polish = 2 * k
            for i in range(m):
                y[i] = ys[i]
            y[0] += inc * ratio / (1.0 - ratio)
            if not (y[0] > 0.0):
                y[0] = ys[0]
            st, it = newton(y, par, nfull, xtol, _POLISH_ITER, ws, out, tally, rec0, nw)
            tally[T_ITERS] += it
            if st == OK and _stable(par, out, nw):
                return OK
    return NOT_CONVERGED


@kernel(inline="always")
def solve_point(par, guess, nparam, xtol, maxit, swing_budget, ws, out, y, res, tally, rec0, nw):
    """The limit cycle at one setting, from a guess of its section coordinates
    (guess[0] <= 0: none; -2: start with the swing).

    1. Newton from the guess (else from the cold start of par[P_YCOLD]).
    2. If that fails or finds an unstable cycle, the physical swing: iterate the map (from
       just inside the unstable cycle, or from the start) and polish with Newton whenever
       the iterates contract, until a stable cycle is found or the swing's fate (dies out,
       runs into a limit of the model) is known, within ``swing_budget`` periods.
    An unstable cycle is reported (status unstable) only when the swing finds nothing else.
    """
    m = int(par[P_NSEC])
    nd = int(par[P_ND])
    nbase = int(par[P_NBASE])
    nfull = nbase + (nd + int(par[P_NQS])) * (m + nparam)
    tally[T_EVALS] = 0.0
    tally[T_TOTAL] = 0.0
    ycand = nw[NW_YCAND]
    ys = nw[NW_YS]
    for i in range(m):
        y[i] = guess[i] if guess[0] > 0.0 else par[P_YCOLD + i]
        ys[i] = y[i]
    tally[T_ITERS] = 0.0
    have_cand = False
    if guess[0] != _SWING_FIRST:
        st, it = newton(y, par, nfull, xtol, maxit, ws, out, tally, rec0, nw)
        tally[T_ITERS] = it
        if st == OK:
            if _stable(par, out, nw):
                res[R_EVALS] = tally[T_EVALS]
                summarize(_OK, it, par, y, out, nw, res, nparam)
                return
            have_cand = True
            for i in range(m):
                ycand[i] = y[i]
                ys[i] = y[i]
            ys[0] = 0.9 * y[0]
    fate = _swing(par, ys, y, nbase, nfull, xtol, swing_budget, ws, out, tally, rec0, nw)
    if fate == OK:
        res[R_EVALS] = tally[T_EVALS]
        summarize(_OK, int(tally[T_ITERS]), par, y, out, nw, res, nparam)
        return
    res[R_EVALS] = tally[T_EVALS]
    if have_cand:
        for i in range(m):
            y[i] = ycand[i]
        return_map(y, par, nfull, ws, out, tally, rec0)
        res[R_EVALS] = tally[T_EVALS]
        summarize(_OK, int(tally[T_ITERS]), par, y, out, nw, res, nparam)
        return
    summarize(fate, int(tally[T_ITERS]), par, y, out, nw, res, nparam)


@kernel
def _ran_away(code):
    return code == OVERSTRETCHED or code == OVER_TOP


def solve_one(par, guess, nparam, xtol, maxit, swing_budget):
    """The cycle at one setting (the path solver with one row: one compiled entry point
    serves both). guess[0] <= 0: start cold."""
    results = np.zeros((1, NRES))
    pars = np.ascontiguousarray(par.reshape(1, -1))
    g = np.zeros(MMAX)
    g[: len(guess)] = guess
    guess = g
    predict = np.zeros(1, dtype=np.int64)
    if guess[0] > 0.0:
        predict[0] = 4  # start from guess
    solve_path(pars, predict, nparam, xtol, maxit, swing_budget, results, guess, _NO_STOP)
    return results[0]


@kernel(python=True)  # called from Python too
def solve_path(pars, predict, nparam, xtol, maxit, swing_budget, results, guess0, stop):
    """Limit cycles along a path of settings (rows of ``pars``), each warm-started from its
    computed neighbours: predict[i] = 0 cold start, 1 from the previous point, 2 and 3 by
    linear and quadratic extrapolation of the previous ones, 4 from ``guess0``, -1 an
    invalid setting to skip.
    Fills results[i] (layout R_*). Returns early (rows left as they were) once stop[0] is
    set: another thread asks it to (Ctrl-C)."""
    ws = np.zeros((NWS, NFULL))
    out = np.zeros(NOUT)
    y = np.zeros(MMAX)
    g = np.zeros(MMAX)
    tally = np.zeros(NTALLY)
    rec0 = np.empty((0, REC_COLS))
    nw = np.zeros((NNW, MMAX))
    for i in range(pars.shape[0]):
        if stop[0] != 0.0:
            return
        par = pars[i]
        m = int(par[P_NSEC])
        if predict[i] < 0:
            results[i, R_EVALS] = 0.0
            summarize(_INVALID, _I0, par, y, out, nw, results[i], nparam)
            continue
        g[0] = -1.0
        if predict[i] >= 1 and _ran_away(results[i - 1, R_STATUS]):
            g[0] = _SWING_FIRST  # the neighbour's swing ran into a limit: Newton is futile
        elif predict[i] == 4:
            for k in range(m):
                g[k] = guess0[k]
        elif predict[i] >= 1 and results[i - 1, R_STABLE] == 1.0:
            for k in range(m):
                g[k] = results[i - 1, R_Y + k]
            y1 = results[i - 1, R_Y]
            if predict[i] >= 2 and results[i - 2, R_STABLE] == 1.0:
                y2 = results[i - 2, R_Y]
                if predict[i] >= 3 and results[i - 3, R_STABLE] == 1.0:
                    g[0] = 3.0 * y1 - 3.0 * y2 + results[i - 3, R_Y]  # quadratic
                else:
                    g[0] = 2.0 * y1 - y2  # linear
                if g[0] <= 0.0:
                    g[0] = y1
            for k in range(m):  # a pressure coordinate moves with P_N
                if par[P_YPRES + k] == 1.0:
                    g[k] += par[P_PN] - pars[i - 1, P_PN]
        solve_point(
            par, g, nparam, xtol, maxit, swing_budget, ws, out, y, results[i], tally, rec0, nw
        )
