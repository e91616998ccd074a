"""The integrator: DOP853 steps with step control, events located to root precision, and
segments that end on a time, the section, or a limit of the model.

It knows states, modes and events, not physics: the plant is reached through
:mod:`.plants`. Workspaces are allocated by the caller (see the WS_* rows of the layout).
"""

import math

import numpy as np

from .. import kernel
from ..codes import INTEGRATION, STEP_BUDGET
from ..layout import (
    ACT_JUMP,
    ACT_LIMIT,
    ACT_SECTION,
    ACT_TOGGLE,
    ACT_VALLEY,
    P_HMAX,
    P_MAXSTEPS,
    P_NBASE,
    P_ND,
    P_NEV,
    P_RTOL,
    P_SCALE,
    SEG_END,
    SEG_FULL,
    SEG_SECTION,
    T_EVENT,
    T_REJECTED,
    T_SLACK,
    T_STEPS,
    T_SWITCHES,
    T_VALLEY,
    WS_DENSE,
    WS_F1,
    WS_G0,
    WS_G1,
    WS_GD0,
    WS_GD1,
    WS_GDS,
    WS_GS,
    WS_JAC,
    WS_K14,
    WS_SEV,
    WS_TMP,
    WS_XNEW,
    WS_XS,
)
from ..tableau import A_DENSE as _AD
from ..tableau import E3 as _E3
from ..tableau import E5 as _E5
from ..tableau import N_STAGES as _NS
from ..tableau import A as _A
from ..tableau import B as _B
from ..tableau import D as _D
from .plants import (
    action,
    events,
    initial_mode,
    is_slack,
    jump,
    relaxation_rate,
    rhs,
)

_A = np.ascontiguousarray(_A)
# h times the plant's fastest relaxation rate stays below this: DOP853 is stable on the
# negative real axis up to h lambda = -6.39, and its error estimate starts rejecting steps
# near -6 (a step controller left to itself would oscillate about that edge)
STABLE_H_RATE = 5.0
_I0 = np.int64(0)  # a typed zero: a literal at a call site would compile the callee again
_AD = np.ascontiguousarray(_AD)
_D = np.ascontiguousarray(_D)


@kernel
def step(x, h, par, mode, n, ws):
    """One DOP853 step of size h from x; ws[0] must hold f(x).

    Leaves x_new in ws[WS_XNEW] and f(x_new) in ws[WS_F1]; returns the scaled error norm
    of the base state (the larger of the dynamic state's and the quadratures').
    """
    tmp = ws[WS_TMP]
    jw = ws[WS_JAC]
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
        rhs(tmp, par, mode, n, ws[s], jw)
    xnew = ws[WS_XNEW]
    for i in range(n):
        xnew[i] = 0.0
    for j in range(_NS):
        b = _B[j]
        if b != 0.0:
            for i in range(n):
                xnew[i] += b * ws[j, i]
    for i in range(n):
        xnew[i] = x[i] + h * xnew[i]
    rhs(xnew, par, mode, n, ws[WS_F1], jw)
    nd = int(par[P_ND])
    nbase = int(par[P_NBASE])
    rtol = par[P_RTOL]
    # the dynamic state and the quadratures are controlled as two groups (the worse one
    # counts), so that the quadratures' small errors do not dilute the state's
    e = 0.0
    for lo, hi in ((0, nd), (nd, nbase)):
        e5 = 0.0
        e3 = 0.0
        for i in range(lo, hi):
            a5 = 0.0
            a3 = 0.0
            for j in range(_NS + 1):
                a5 += _E5[j] * ws[j, i]
                a3 += _E3[j] * ws[j, i]
            sc = rtol * (par[P_SCALE + i] + max(abs(x[i]), abs(xnew[i])))
            if sc > 0.0:  # every component has a scale; a zero one stays out
                e5 += (a5 / sc) ** 2
                e3 += (a3 / sc) ** 2
        if e5 != 0.0 or e3 != 0.0:
            e = max(e, abs(h) * e5 / math.sqrt((e5 + 0.01 * e3) * (hi - lo)))
    return e


@kernel
def hermite(s, h, y0, y1, d0, d1):
    """Cubic Hermite interpolant on a step of size h at fraction s (values y, slopes d)."""
    s2 = s * s
    s3 = s2 * s
    return (
        (2 * s3 - 3 * s2 + 1) * y0
        + (s3 - 2 * s2 + s) * h * d0
        + (-2 * s3 + 3 * s2) * y1
        + (s3 - s2) * h * d1
    )


@kernel
def first_down_crossing(h, g0, g1, d0, d1):
    """Fraction s in (0, 1] where the cubic of g first falls through zero, or -1.

    Sixteen samples catch a double crossing inside the step that the end values miss."""
    m = 16
    prev = g0
    sprev = 0.0
    for k in range(1, m + 1):
        s = k / m
        cur = g1 if k == m else hermite(s, h, g0, g1, d0, d1)
        if prev > 0.0 and cur <= 0.0:
            lo = sprev
            hi = s
            for _ in range(60):
                mid = 0.5 * (lo + hi)
                if hermite(mid, h, g0, g1, d0, d1) > 0.0:
                    lo = mid
                else:
                    hi = mid
            return hi
        prev = cur
        sprev = s
    return -1.0


@kernel
def _krow(j):
    """Workspace row of stage derivative k_{j+1} of the extended tableau."""
    return j if j <= WS_F1 else WS_K14 + (j - 13)


@kernel
def dense_prepare(x, h, par, mode, n, ws):
    """The continuous extension of the accepted step from x (stages in ws, x_new in
    ws[WS_XNEW], f(x_new) = k13 in ws[WS_F1]): three more stages, then the seven
    coefficient rows of the interpolant of order 7."""
    tmp = ws[WS_TMP]
    jw = ws[WS_JAC]
    for r in range(3):
        s = 13 + r
        for i in range(n):
            tmp[i] = 0.0
        for j in range(s):
            a = _AD[r, j]
            if a != 0.0:
                row = _krow(j)
                for i in range(n):
                    tmp[i] += a * ws[row, i]
        for i in range(n):
            tmp[i] = x[i] + h * tmp[i]
        rhs(tmp, par, mode, n, ws[WS_K14 + r], jw)
    f = WS_DENSE
    xnew = ws[WS_XNEW]
    for i in range(n):
        dy = xnew[i] - x[i]
        ws[f, i] = dy
        ws[f + 1, i] = h * ws[0, i] - dy
        ws[f + 2, i] = 2.0 * dy - h * (ws[WS_F1, i] + ws[0, i])
    for r in range(4):
        row = f + 3 + r
        for i in range(n):
            ws[row, i] = 0.0
        for j in range(16):
            d = _D[r, j]
            if d != 0.0:
                kr = _krow(j)
                for i in range(n):
                    ws[row, i] += d * ws[kr, i]
        for i in range(n):
            ws[row, i] *= h


@kernel
def dense_state(s, x, ws, n, out):
    """The interpolated state at fraction s of the step (first n entries)."""
    f = WS_DENSE
    for i in range(n):
        y = 0.0
        for r in range(6, -1, -1):
            y += ws[f + r, i]
            y *= s if (6 - r) % 2 == 0 else (1.0 - s)
        out[i] = y + x[i]


@kernel
def _dense_g(k, s, x, par, mode, nd, ws):
    xs = ws[WS_XS]
    dense_state(s, x, ws, nd, xs)
    events(xs, ws[WS_TMP], par, mode, ws[WS_GS], ws[WS_GDS])
    return ws[WS_GS, k]


@kernel
def dense_root(k, x, par, mode, nd, ws, g0):
    """Fraction s in (0, 1] where event k's value on the dense output first falls through
    zero (located to machine precision), or 2.0 when it does not."""
    lo = 0.0
    glo = g0  # > 0, or 0 on a surface the state leaves
    hi = -1.0
    ghi = 0.0
    for j in range(1, 17):  # the first sign change on a grid of sixteen
        s = j / 16.0
        g = _dense_g(k, s, x, par, mode, nd, ws)
        if g <= 0.0:
            hi = s
            ghi = g
            break
        lo = s
        glo = g
    if hi < 0.0:
        return 2.0
    side = 0
    for _ in range(80):  # Illinois regula falsi
        if hi - lo <= 1e-15:
            break
        s = hi - ghi * (hi - lo) / (ghi - glo)
        if not (lo < s < hi):
            s = 0.5 * (lo + hi)
        g = _dense_g(k, s, x, par, mode, nd, ws)
        if g <= 0.0:
            hi = s
            ghi = g
            if side == -1:
                glo *= 0.5
            side = -1
        else:
            lo = s
            glo = g
            if side == 1:
                ghi *= 0.5
            side = 1
    return hi


@kernel
def locate(x, h_guess, h_max, k, par, mode, n, ws):
    """Newton on the step size: the step from x that ends on event k's surface, from a
    guess (the dense output's root). Leaves that end state in ws[WS_XNEW]; returns the
    step. Once the correction dh is below 1e-7 of the step, the state is moved along f by
    dh instead of stepping again (its error, f' dh^2/2, is far below the step's own).

    Newton must land on the same root as the guess, crossing the way the event fires: two
    roots a hair apart (a shallow excursion through a surface and back inside one step)
    would otherwise swap the order of the switches. If it does not, the step ends at the
    guess itself. Returns -1.0 when it could not land at all."""
    h = h_guess
    g1 = ws[WS_G1]
    gd1 = ws[WS_GD1]
    xnew = ws[WS_XNEW]
    f1 = ws[WS_F1]
    tol = 1e-7 * h_max
    for _ in range(8):
        step(x, h, par, mode, n, ws)
        events(xnew, f1, par, mode, g1, gd1)
        dw = gd1[k]
        if dw >= 0.0 or abs(h - h_guess) > 1e3 * tol:
            break  # wrong way, or another root: keep the guess
        dh = -g1[k] / dw
        if abs(dh) <= tol:
            for i in range(n):
                xnew[i] += f1[i] * dh
            return h + dh
        h = min(max(h + dh, 0.0), h_max)
    step(x, h_guess, par, mode, n, ws)
    return h_guess


@kernel
def _on_surfaces(g, gd, nev, tiny):
    """An event less than ``tiny`` seconds ahead is where the state already is (a located
    root): it must not fire again on the next step."""
    for k in range(nev):
        if g[k] > 0.0 and g[k] <= -gd[k] * tiny:
            g[k] = 0.0


@kernel
def _record(rec, nrec, t, x, nd):
    if nrec < rec.shape[0]:
        rec[nrec, 0] = t
        for i in range(nd):
            rec[nrec, 1 + i] = x[i]
        return nrec + 1
    return nrec


@kernel(inline="always")  # one call site
def _where_events(x, h, par, mode, n, nd, nev, ws, tally):
    """For the candidate events of an accepted step (marked -1 in ws[WS_SEV]): where each
    falls on the dense output (the fraction of the step, 2 when it does not); valleys on
    the way are recorded. Returns the earliest fraction of an event that changes the flow."""
    sev = ws[WS_SEV]
    g0 = ws[WS_G0]
    srestart = 2.0
    dense_prepare(x, h, par, mode, n, ws)
    for k in range(nev):
        if sev[k] == -1.0:
            sev[k] = dense_root(k, x, par, mode, nd, ws, g0[k])
            act, arg = action(k)
            if act != ACT_VALLEY and sev[k] < srestart:
                srestart = sev[k]
    for k in range(nev):  # extrema on the way are recorded without a restart
        if sev[k] <= srestart and action(k)[0] == ACT_VALLEY:
            dense_state(sev[k], x, ws, nd, ws[WS_XS])
            tally[T_VALLEY] = min(tally[T_VALLEY], ws[WS_XS, 0])
    return srestart


@kernel(inline="always")  # one call site
def _act_on_events(srestart, x, par, mode, n, nev, sev, ws, tally):
    """Act on every event at the point the step was landed on (to the dense output's
    precision): toggle modes or jump (marking those events -3: on their surface), or end
    the segment. Returns (the terminal action or -1, its status code, the new mode)."""
    terminal = -1
    code = 0
    for k in range(nev):
        if not (sev[k] <= srestart + 1e-12):
            continue
        act, arg = action(k)
        if act == ACT_TOGGLE or act == ACT_JUMP:
            sev[k] = -3.0
            mode = jump(k, x, par, mode, n, ws) if act == ACT_JUMP else mode ^ arg
            tally[T_SWITCHES] += 1
            if is_slack(mode):
                tally[T_SLACK] = 1.0
        elif act == ACT_SECTION or act == ACT_LIMIT:
            if terminal < 0 or (act == ACT_LIMIT and terminal == ACT_SECTION):
                terminal = act
                tally[T_EVENT] = k
                code = arg
    return terminal, code, mode


@kernel(python=True)  # called from Python too
def segment(x, t, t_end, h, par, mode, n, ws, rec, nrec, tally):
    """Integrate x from t to t_end in the given mode.

    Mode switches (slack muscles) are located and applied on the way; valleys are
    recorded in the tally. Stops exactly on t_end, on the section, or on a limit of the
    model. Accepted steps and located events are recorded in rec while room lasts.

    Returns (status, t, h, nrec, mode): status SEG_END, SEG_SECTION, SEG_FULL, or the
    status code of the limit or failure.

    One loop over steps, longer than most functions here: its workspace rows are bound
    once above the loop, and the event handling it calls is inlined, so the hot loop has
    no calls and no allocations.
    """
    nd = int(par[P_ND])
    nbase = int(par[P_NBASE])
    nev = int(par[P_NEV])
    hmax = par[P_HMAX]
    budget = par[P_MAXSTEPS]
    g0 = ws[WS_G0]
    g1 = ws[WS_G1]
    gd0 = ws[WS_GD0]
    gd1 = ws[WS_GD1]
    xnew = ws[WS_XNEW]
    sev = ws[WS_SEV]
    tiny = 1e-12 * (1.0 + hmax)
    rhs(x, par, mode, n, ws[0], ws[WS_JAC])
    events(x, ws[0], par, mode, g0, gd0)
    _on_surfaces(g0, gd0, nev, tiny)
    cap = rec.shape[0]
    rejected = False  # the last step tried was rejected
    while t < t_end:
        if cap > 0 and nrec >= cap:
            return SEG_FULL, t, h, nrec, mode
        if tally[T_STEPS] >= budget:
            return STEP_BUDGET, t, h, nrec, mode
        h = min(h, hmax)
        last = t + h >= t_end
        if last:
            h = t_end - t
        err = step(x, h, par, mode, n, ws)
        if not (err <= 1.0):  # rejected (or NaN)
            tally[T_REJECTED] += 1
            if not math.isfinite(err):
                h *= 0.2
            else:
                h *= max(0.2, 0.9 * err ** (-1.0 / 8.0))
            if h < 1e-14 * (1.0 + abs(t)):
                return INTEGRATION, t, h, nrec, mode
            rejected = True
            continue
        grow = 1.0 if rejected else 10.0  # no step larger right after a rejected one
        rejected = False
        tally[T_STEPS] += 1
        for i in range(nbase):
            if not math.isfinite(xnew[i]):
                return INTEGRATION, t, h, nrec, mode
        events(xnew, ws[WS_F1], par, mode, g1, gd1)
        candidates = False
        for k in range(nev):
            sev[k] = 2.0
            # above the surface: g > 0, or on it and leaving it (right after a switch)
            above = g0[k] > 0.0 or (g0[k] == 0.0 and gd0[k] > 0.0)
            if above and (g1[k] <= 0.0 or gd0[k] * gd1[k] < 0.0):
                if g1[k] <= 0.0 or first_down_crossing(h, g0[k], g1[k], gd0[k], gd1[k]) > 0.0:
                    candidates = True
                    sev[k] = -1.0
        srestart = _where_events(x, h, par, mode, n, nd, nev, ws, tally) if candidates else 2.0
        if srestart > 1.0:  # no event that changes the flow: accept the step whole
            for i in range(n):
                x[i] = xnew[i]
                ws[0, i] = ws[WS_F1, i]
            for k in range(nev):
                g0[k] = g1[k]
                gd0[k] = gd1[k]
            t = t_end if last else t + h
            nrec = _record(rec, nrec, t, x, nd)
            if err > 0.0:
                grow = min(grow, 0.9 * err ** (-1.0 / 8.0))
            rate_h = relaxation_rate(x, par, mode) * h
            if rate_h * grow > STABLE_H_RATE:  # nor one the method cannot keep stable
                grow = max(STABLE_H_RATE / rate_h, 0.2)  # (at most a fivefold cut)
            h *= grow
            continue
        kfirst = 0
        for k in range(nev):
            if sev[k] == srestart and action(k)[0] != ACT_VALLEY:
                kfirst = k
                break
        hs = locate(x, srestart * h, h, kfirst, par, mode, n, ws)  # land on it exactly
        for i in range(n):
            x[i] = xnew[i]
        t = t + hs
        nrec = _record(rec, nrec, t, x, nd)
        terminal, code, mode = _act_on_events(srestart, x, par, mode, n, nev, sev, ws, tally)
        if terminal == ACT_SECTION:
            return SEG_SECTION, t, h, nrec, mode
        if terminal == ACT_LIMIT:
            return code, t, h, nrec, mode
        rhs(x, par, mode, n, ws[0], ws[WS_JAC])
        events(x, ws[0], par, mode, g0, gd0)
        _on_surfaces(g0, gd0, nev, tiny)
        for k in range(nev):
            if sev[k] == -3.0:
                g0[k] = 0.0  # exactly on the surface it just switched at
    return SEG_END, t, h, nrec, mode


@kernel(python=True)  # called from Python too
def free_run(x, times, par, ws, out, tally, rec0):
    """Integrate from times[0] with the valve closed through each later time, landing on
    each: out[k] = dynamic state at times[k]. Section crossings pass through (no pulses).
    Returns 0 or the status that stopped the run."""
    nd = int(par[P_ND])
    n = int(par[P_NBASE])
    mode = initial_mode(x, par)
    t = times[0]
    h = par[P_HMAX]
    for i in range(nd):
        out[0, i] = x[i]
    for k in range(1, times.shape[0]):
        while t < times[k]:
            tally[T_STEPS] = 0.0
            st, t, h, _, mode = segment(x, t, times[k], h, par, mode, n, ws, rec0, _I0, tally)
            if st != SEG_END and st != SEG_SECTION:
                return st
        for i in range(nd):
            out[k, i] = x[i]
    return 0
