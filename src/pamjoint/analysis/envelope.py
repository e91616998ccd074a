"""The operating envelope: the boundary curves of the limit cycles in the (dP, P_N) plane.

Each boundary is a curve tau(P_N, dP) = 0 of one of the joint's test functions
(:meth:`pamjoint.Joint.margins`): where a muscle starts to go slack
(``grazing``), where the pulse lasts half the period (``working-area-edge``) and where the
cycle reaches the braid's limit (``run-away``: no cycle beyond). It is traced by
two-parameter continuation: the unknowns are the cycle's section coordinates and both
pressures, the equations the fixed point and tau = 0, followed by pseudo-arclength. The
seeds are the special points of one-parameter branches along dP. See
``docs/continuation.md``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .. import status as S
from .._numerics import pack as _pack
from .._numerics.pack import base_size, integrated_size, new_workspaces, pack_one
from ..errors import NoLimitCycle, ParameterError
from ..model.joint import Joint, Pulse
from ..validate import check_count, check_instance, check_number
from .continuation import (
    MAX_TURN,
    Evaluation,
    continuation,
    correct,
    tangent_at,
)
from .limit_cycle import find_limit_cycle

__all__ = ["Envelope", "envelope", "BOUNDARIES"]

BOUNDARIES = {
    "grazing": "slack onset: a muscle starts to go slack during the cycle",
    "working-area-edge": "the pulse lasts half the period (width = T_F/2)",
    "run-away": "the cycle reaches the braid's limit: no cycle beyond",
}
# rad inside the limit the run-away curve is drawn (the map ends there, and Newton's
# iterates must stay inside: ~30 Pa of dP), and where delta_p_at solves for it
_INSIDE_DRAWN = {"run-away": 1e-4}
_INSIDE_SOLVED = {"run-away": 1e-9}
_PSCALE = 1e5  # Pa, the pressures' scale in the continuation
_FD = 1e-7  # relative step of the test function's finite-difference gradient


class _BoundaryProblem:
    """Unknowns w = (y / yscale, P_N / 1e5, dP / 1e5); equations G(y; P_N, dP) = 0 and
    tau(y; P_N, dP) = 0."""

    def __init__(self, joint, width, kind, rtol, inside=_INSIDE_DRAWN):
        self.joint, self.width, self.kind, self.rtol = joint, width, kind, rtol
        self.m = 2
        self.yscale = np.array([1.0, joint.p_max])
        self.work = new_workspaces()
        self.inside = inside.get(kind, 0.0)
        self.backtrack = kind == "run-away"
        self._grad = None

    def unscale(self, w):
        return w[:2] * self.yscale, w[2:] * _PSCALE

    def w(self, y, q):
        return np.concatenate([np.asarray(y) / self.yscale, np.asarray(q) / _PSCALE])

    def _par(self, q):
        pulse = Pulse(q[0], q[1], self.width)
        return pack_one(self.joint, pulse, rtol=self.rtol, mass_flows=True)  # as the cycles

    def _tau(self, q, y, n_par=None):
        """tau at (y, q) from one map evaluation (None where the map fails)."""
        par = self._par(q) if n_par is None else n_par
        st, _, _, _, _, out = _pack.one_period(self.work, 2, par, y, base_size(par))
        if st != 0:
            return None
        pulse = Pulse(q[0], q[1], self.width)
        return self.joint.margins(pulse, y, out)[self.kind] + self.inside

    def _tau_moved(self, q, y, par, i, step):
        """tau with unknown i moved by ``step`` (scaled)."""
        if i < 2:
            dy = np.zeros(2)
            dy[i] = step * self.yscale[i]
            return self._tau(q, y + dy, par)
        dq = np.zeros(2)
        dq[i - 2] = step * _PSCALE
        try:
            return self._tau(q + dq, y)
        except ParameterError:
            return None

    def evaluate(self, y, q):
        try:
            par = self._par(q)
        except ParameterError:
            return Evaluation(S.INVALID, y, None, None, math.nan, None)
        n = integrated_size(par, 2 + 3)  # the section's two and the three settings
        st, y1, jac, cols, period, out = _pack.one_period(self.work, 2, par, y, n)
        if st != 0:
            return Evaluation(st, y1, None, None, period, out)
        pulse = Pulse(q[0], q[1], self.width)
        ev = Evaluation(0, y1, jac, cols[:, 1:3], period, out)
        ev.tau = self.joint.margins(pulse, y, out)[self.kind] + self.inside
        ev.at, ev.par = self.w(y, q), par
        return ev

    def _gradient(self, ev):
        """d tau / d w by one-sided differences, kept while the iterates stay close (the
        corrector's last row is then a chord: it converges all the same)."""
        if self._grad is not None and np.abs(self._grad[0] - ev.at).max() < 1e-3:
            return self._grad[1]
        y, q = self.unscale(ev.at)
        grad = np.zeros(4)
        for i in range(4):
            for step in (_FD, -_FD):  # backwards where a step forwards leaves the model
                t = self._tau_moved(q, y, ev.par, i, step)
                if t is not None:
                    grad[i] = (t - ev.tau) / step
                    break
        self._grad = (ev.at, grad)
        return grad

    def residual(self, y, ev):
        return np.append((ev.y - y) / self.yscale, ev.tau)

    def scaled_jacobian(self, ev):
        ys = self.yscale
        a = (ev.jac - np.eye(2)) * ys[None, :] / ys[:, None]
        b = ev.dlam * _PSCALE / ys[:, None]
        return np.vstack([np.hstack([a, b]), self._gradient(ev)])


@dataclass
class Envelope:
    """The boundary curves of the limit cycles at one pulse width: what :func:`envelope`
    returns.

    Parameters
    ----------
    width : float
        The pulse width [s].
    joint : Joint
        The joint.
    p_nominal, delta_p : (float, float)
        The domain traced: (low, high) of P_N and of dP [Pa].
    curves : dict
        For each kind of :data:`BOUNDARIES`, a list of pieces, each an array of rows
        (P_N, dP) [Pa] along the curve (a kind with no piece does not cross the domain).
    states : dict
        The cycles' section coordinates along each piece.

    Examples
    --------
    >>> import pamjoint as pj
    >>> env = pj.envelope(0.1)
    >>> env.curves["grazing"][0].shape[1]
    2
    >>> env.p_max_line.tolist()
    [[10000.0, 340000.0], [340000.0, 10000.0]]
    """

    width: float
    joint: Joint = field(repr=False)
    p_nominal: tuple
    delta_p: tuple
    curves: dict
    states: dict = field(repr=False)

    @property
    def p_max_line(self) -> np.ndarray:
        pn = np.linspace(*self.p_nominal, 2)
        return np.column_stack([pn, self.joint.p_max - pn])

    def delta_p_at(self, kind: str, p_nominal: float) -> float:
        """dP where boundary ``kind`` crosses P_N = p_nominal, solved on the curve (not
        interpolated): NaN where it does not."""
        if kind not in BOUNDARIES:
            raise ParameterError(f"kind must be one of {', '.join(BOUNDARIES)}, got {kind!r}")
        p_nominal = check_number("p_nominal", p_nominal, "Pa", high=self.joint.p_max)
        problem = _BoundaryProblem(self.joint, self.width, kind, 1e-10, _INSIDE_SOLVED)
        for piece, ys in zip(self.curves[kind], self.states[kind], strict=True):
            s = piece[:, 0] - p_nominal
            for i in np.nonzero(s[:-1] * s[1:] <= 0.0)[0]:
                f = s[i] / (s[i] - s[i + 1]) if s[i] != s[i + 1] else 0.0
                q = piece[i] + f * (piece[i + 1] - piece[i])
                y = ys[i] + f * (ys[i + 1] - ys[i])
                normal = np.zeros(4)
                normal[2] = 1.0
                p, _ = correct(problem, problem.w(y, q), normal, p_nominal / _PSCALE)
                if p is not None:
                    return float(problem.unscale(p.w)[1][1])
        return math.nan

    def to_dict(self) -> dict:
        return {
            "width": self.width,
            "p_nominal": list(self.p_nominal),
            "delta_p": list(self.delta_p),
            "p_max": self.joint.p_max,
            "curves": {k: [c.tolist() for c in v] for k, v in self.curves.items()},
        }

    def plot(self, ax=None, save=None, overwrite=False):
        """The curves over (dP, P_N) [kPa], as :func:`pamjoint.plotting.plot_envelope`."""
        from ..plotting import plot_envelope

        return plot_envelope(self, ax=ax, save=save, overwrite=overwrite)

    def __repr__(self) -> str:
        n = {k: sum(len(c) for c in v) for k, v in self.curves.items()}
        return f"Envelope(width={self.width:g} s, points per boundary {n})"


def envelope(
    width: float = 0.1,
    *,
    joint: Joint | None = None,
    p_nominal=(1e4, 3.4e5),
    delta_p=(1e4, 3e5),
    seeds: int = 2,
    max_points: int = 400,
    rtol: float = 1e-10,
) -> Envelope:
    """The boundary curves of the limit cycles over a (P_N, dP) domain at one pulse width.

    Seeds are the special points of ``seeds`` branches along dP at P_N spread over the
    domain; each curve is traced from its seed both ways to the domain's edge.

    Parameters
    ----------
    width : float
        The pulse width [s].
    joint : Joint, optional
        The joint; the paper's Table I when omitted.
    p_nominal, delta_p : (float, float)
        The domain: (low, high) of P_N and of dP [Pa].
    seeds : int
        Branches that seed the curves (1 .. 50).
    max_points : int
        Most points of a curve's piece (2 .. 100000).
    rtol : float
        Relative tolerance of the integrator (1e-14 .. 1e-3).

    Returns
    -------
    Envelope
        The curves by kind (slack onset ``grazing``, ``working-area-edge``, ``run-away``).

    Examples
    --------
    >>> import pamjoint as pj
    >>> env = pj.envelope(0.1)
    >>> sorted(k for k, pieces in env.curves.items() if pieces)
    ['grazing', 'run-away']
    >>> round(env.delta_p_at("grazing", 1e5) / 1e3, 1)
    104.4
    """
    joint = Joint.paper() if joint is None else check_instance("joint", joint, Joint)
    width = check_number("width", width, "s", high=10.0)
    seeds = check_count("seeds", seeds, 1, 50)
    max_points = check_count("max_points", max_points, 2, 100000)
    pn_lo, pn_hi = _range("p_nominal", p_nominal)
    dp_lo, dp_hi = _range("delta_p", delta_p)
    found = {k: [] for k in BOUNDARIES}
    for pn in np.linspace(pn_lo, pn_hi, seeds + 2)[1:-1]:
        try:
            start = find_limit_cycle(Pulse(pn, dp_lo, width), joint=joint, rtol=rtol)
            branch = continuation(start, "delta_p", dp_hi, rtol=rtol)
        except (NoLimitCycle, ParameterError):
            continue
        for sp in branch.special_points:
            if sp.kind in found:
                found[sp.kind].append((np.array([pn, sp.value]), sp.state))
    box = (pn_lo, pn_hi, dp_lo, dp_hi)
    curves, states = {}, {}
    for kind, seeds_ in found.items():
        problem = _BoundaryProblem(joint, width, kind, rtol)
        curves[kind], states[kind] = [], []
        for q, y in seeds_:
            if any(_near(piece, q) for piece in curves[kind]):
                continue
            piece, ys = _trace_both_ways(problem, q, y, box, max_points)
            if piece is not None:
                curves[kind].append(piece)
                states[kind].append(ys)
    return Envelope(width, joint, (pn_lo, pn_hi), (dp_lo, dp_hi), curves, states)


def _range(name, pair):
    try:
        lo, hi = (float(v) for v in pair)
    except (TypeError, ValueError):
        raise ParameterError(f"{name} must be a (low, high) pair in Pa, got {pair!r}") from None
    if not (0.0 < lo < hi):
        raise ParameterError(f"{name} must be a (low, high) pair with 0 < low < high, got {pair!r}")
    return lo, hi


def _near(piece, q, tol=1e-3):
    """q lies on the polyline ``piece`` (within tol, scaled)."""
    a, b = piece[:-1] / _PSCALE, piece[1:] / _PSCALE
    p = np.asarray(q) / _PSCALE
    d = b - a
    f = np.clip(
        np.einsum("ij,ij->i", p - a, d) / np.maximum(np.einsum("ij,ij->i", d, d), 1e-300), 0, 1
    )
    return bool((np.linalg.norm(a + f[:, None] * d - p, axis=1) < tol).any())


def _trace_both_ways(problem, q, y, box, max_points):
    """The piece of the curve through the seed (q, y), to the domain's edge both ways."""
    normal = np.zeros(4)
    normal[3] = 1.0  # the seed's dP is pinned while y and P_N settle on the curve
    start, _ = correct(problem, problem.w(y, q), normal, q[1] / _PSCALE)
    if start is None:
        return None, None
    halves = []
    for sign in (1.0, -1.0):
        direction = np.zeros(4)
        direction[2] = sign  # along P_N first
        start.tangent = tangent_at(problem, start.ev, direction)
        halves.append(_trace_curve(problem, start, box, max_points))
    back, forth = halves[1][::-1], halves[0][1:]
    pts = back + forth
    ws = np.array([p.w for p in pts])
    ys, qs = ws[:, :2] * problem.yscale, ws[:, 2:] * _PSCALE
    return qs, ys


def _trace_curve(problem, start, box, max_points, h=0.02, hmax=0.1):
    pn_lo, pn_hi, dp_lo, dp_hi = box
    points = [start]
    while len(points) < max_points:
        a = points[-1]
        pred = a.w + h * a.tangent
        if problem.inside:  # start the corrector inside: past the limit the map ends
            grad = problem._gradient(a.ev)
            g = grad - (grad @ a.tangent) * a.tangent
            pred = pred - 1e-3 * g / (g @ g)
        b, _ = correct(problem, pred, a.tangent, a.tangent @ a.w + h)
        if b is not None:
            b.tangent = tangent_at(problem, b.ev, a.tangent)
            if math.acos(min(1.0, abs(float(b.tangent @ a.tangent)))) > MAX_TURN:
                b = None
        if b is None:
            h *= 0.5
            if h < 1e-6:
                break
            continue
        points.append(b)
        pn, dp = problem.unscale(b.w)[1]
        if not (pn_lo <= pn <= pn_hi and dp_lo <= dp <= dp_hi):
            break  # the first point outside: the drawing clips it at the edge
        if len(points) > 3 and np.linalg.norm(b.w[2:] - start.w[2:]) < 0.5 * h:
            break  # a closed curve
        h = min(hmax, h * (1.5 if b.iterations <= 4 else 1.0 if b.iterations <= 6 else 0.5))
    return points
