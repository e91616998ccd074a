"""The paper's quantitative claims as data, and how the model's numbers are judged against
them.

Each :class:`Claim` states what the paper says (a value, or bounds), where, how the
computed value is compared (``rel``: within a relative tolerance of the paper's value;
``inside``: inside the paper's range; ``at-most``: not above the paper's bound; ``below``
and ``above``: beyond a threshold the claim implies), and whether this model is expected
to bear it out (a claim it does not is reported with a note, never tuned away). The
computed values come from :func:`measure`, one number per claim.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["CLAIMS", "Claim", "judge", "measure", "rows"]


@dataclass(frozen=True)
class Claim:
    key: str
    quantity: str
    paper: object  # a number, (low, high) bounds, or None (a threshold only)
    unit: str
    source: str
    check: str  # "rel", "inside", "at-most", "below", "above"
    tolerance: float  # relative (rel), or the threshold (below, above); unused otherwise
    expected: bool = True
    note: str = ""

    @property
    def tolerance_text(self) -> str:
        if self.check == "rel":
            return f"{100 * self.tolerance:g} %"
        if self.check == "inside":
            return f"inside {self.paper[0]:g}-{self.paper[1]:g}"
        if self.check == "at-most":
            return f"at most {self.paper:g}"
        return f"{self.check} {self.tolerance:g}"


CLAIMS = (
    Claim("tau", "time constant tau = R C_M", 0.043, "s", "Sec. III-A", "rel", 0.02),
    Claim("capacitance", "capacitance C_M, eq. (3)", 1.55e-10, "kg/Pa", "Table I", "rel", 0.01),
    Claim(
        "rest-length", "rest length L_0 = b/sqrt(3)", 0.065, "m", "Sec. II-B, Table I", "rel", 0.01
    ),
    Claim(
        "volume-change",
        "volume change during contraction, at 18 % stretch",
        0.05,
        "1",
        "Sec. II-B",
        "at-most",
        0.0,
        expected=False,
        note="the paper gives 'maximal 5 %'; the ideal braid geometry of eq. (5) gives a little "
        "more, a difference the constant volume of eq. (1) makes irrelevant",
    ),
    Claim(
        "multiplier",
        "dominant multiplier grad P^F at the paper's point",
        0.866,
        "1",
        "Sec. IV",
        "rel",
        0.01,
    ),
    Claim("dmap-dwidth", "dP/d(dt) at the paper's point", 0.256, "rad/s", "Sec. IV", "rel", 0.015),
    Claim("gain", "dead-beat gain G, eq. (16)", -3.38, "s/rad", "Sec. IV", "rel", 0.015),
    Claim(
        "multipliers-range",
        "multipliers over the working area (about 0.9)",
        (0.8, 1.0),
        "1",
        "Fig. 2(c), Sec. IV",
        "inside",
        0.0,
    ),
    Claim(
        "stable-share",
        "share of working-area settings with every multiplier inside the unit circle",
        1.0,
        "1",
        "Sec. III-B",
        "rel",
        0.0,
    ),
    Claim(
        "power-8-14",
        "power for amplitudes of 8-14 deg",
        (5.0, 50.0),
        "mW",
        "Sec. V, Fig. 2(d)",
        "inside",
        0.0,
    ),
    Claim(
        "power-domain",
        "power over the whole map domain",
        (5.0, 50.0),
        "mW",
        "Sec. V, Fig. 2(d)",
        "inside",
        0.0,
        expected=False,
        note="the 5-50 mW of the paper are for the swings it ran; very small and very large "
        "swings of the map use less and more",
    ),
    Claim(
        "amp-straight",
        "Theta_F contours straight: worst distance from a line, share of the map",
        None,
        "1",
        "Sec. III-C, Fig. 2(a)",
        "below",
        0.01,
    ),
    Claim(
        "per-straight",
        "T_F contours straight: worst distance from a line, share of the map",
        None,
        "1",
        "Sec. III-C, Fig. 2(b)",
        "below",
        0.01,
    ),
    Claim(
        "amp-parallel",
        "Theta_F contours parallel: spread of their directions",
        None,
        "deg",
        "Sec. III-C, Fig. 2(a)",
        "below",
        5.0,
        expected=False,
        note="in this model the amplitude contours fan out across the map (axes scaled to the map)",
    ),
    Claim(
        "per-parallel",
        "T_F contours parallel: spread of their directions",
        None,
        "deg",
        "Sec. III-C, Fig. 2(b)",
        "below",
        5.0,
    ),
    Claim(
        "plane-amplitude",
        "linear map (11) at the paper's point: worst amplitude error over "
        "the domain, share of its range",
        None,
        "1",
        "Sec. III-C, eq. (11)",
        "below",
        0.05,
        expected=False,
        note="the amplitude contours fan out and are unevenly spaced, so one tangent plane "
        "holds near its point only",
    ),
    Claim(
        "plane-period",
        "linear map (11) at the paper's point: worst period error over the "
        "domain, share of its range",
        None,
        "1",
        "Sec. III-C, eq. (11)",
        "below",
        0.05,
        expected=False,
    ),
    Claim(
        "decay",
        "decay of a deviation per cycle without feedback",
        0.866,
        "1",
        "Fig. 4(a), Sec. IV",
        "rel",
        0.01,
        note="ratio of successive peak deviations after the push",
    ),
    Claim(
        "one-cycle",
        "Fig. 4(b): deviation one cycle after the push, share of the corrected one",
        None,
        "1",
        "Fig. 4(b), Sec. IV",
        "below",
        0.05,
        note="eq. (16) is dead-beat to first order only",
    ),
    Claim(
        "slope-ratio",
        "dTheta/d(dt) varies with P_N (the gain depends on the setting): max over min over P_N",
        None,
        "1",
        "Fig. 5, Sec. IV",
        "above",
        1.2,
    ),
)


def judge(claim: Claim, computed) -> bool:
    """Does the computed value bear the claim out?"""
    if claim.check == "rel":
        return abs(computed - claim.paper) <= claim.tolerance * abs(claim.paper) + 1e-15
    if claim.check == "inside":
        lo, hi = computed
        return claim.paper[0] <= lo and hi <= claim.paper[1]
    if claim.check == "at-most":
        return computed <= claim.paper
    if claim.check == "above":
        return computed > claim.tolerance
    return computed < claim.tolerance


def measure(joint, cycle, lin, ds, fig4_open, fig4_closed, ds5, contour_geometry):
    """The computed value of every claim, by key (one computation each)."""
    from .atlas.atlas import OK
    from .model.muscle import volume

    ok = ds["status"] == OK
    mult = ds["multiplier"].where(ok)
    amp = ds["amplitude_deg"].where(ok)
    per = ds["period"].where(ok)
    power = ds["power_mW"].where(ok)
    band = ok & (ds["amplitude_deg"] >= 8) & (ds["amplitude_deg"] <= 14)
    pband = ds["power_mW"].where(band)
    err = lin.error(ds)
    b, c, l0 = joint.thread_length, joint.volume_coefficient, joint.rest_length
    d_open, d_closed = fig4_open.deviations_deg, fig4_closed.deviations_deg
    amp_straight, amp_spread = contour_geometry(ds, "amplitude_deg")
    per_straight, per_spread = contour_geometry(ds, "period")
    slope = ds5["dmap_dwidth"].sel(width=cycle.pulse.width, method="nearest")
    return {
        "tau": joint.time_constant,
        "capacitance": joint.capacitance,
        "rest-length": l0,
        "volume-change": float(1.0 - volume(1.18 * l0, b, c) / volume(l0, b, c)),
        "multiplier": cycle.multiplier,
        "dmap-dwidth": cycle.dmap_dwidth,
        "gain": cycle.deadbeat_gain,
        "multipliers-range": [float(mult.min()), float(mult.max())],
        "stable-share": float((np.abs(mult) < 1).sum() / ok.sum()),
        "power-8-14": [float(pband.min()), float(pband.max())],
        "power-domain": [float(power.min()), float(power.max())],
        "amp-straight": amp_straight,
        "per-straight": per_straight,
        "amp-parallel": amp_spread,
        "per-parallel": per_spread,
        "plane-amplitude": float(np.abs(err.amplitude_error_deg).max() / (amp.max() - amp.min())),
        "plane-period": float(np.abs(err.period_error).max() / (per.max() - per.min())),
        "decay": float(np.mean(d_open[1:6] / d_open[:5])),
        "one-cycle": float(abs(d_closed[1] / d_closed[0])),
        "slope-ratio": float(slope.max() / slope.min()),
    }


def rows(computed: dict) -> list[dict]:
    """One row per claim: the paper's value, the computed one, and the verdict."""
    out = []
    for cl in CLAIMS:
        v = computed[cl.key]
        rel = None
        if isinstance(cl.paper, int | float) and isinstance(v, int | float) and cl.paper:
            rel = (v - cl.paper) / abs(cl.paper)
            rel = None if not math.isfinite(rel) else rel
        out.append(
            {
                "key": cl.key,
                "quantity": cl.quantity,
                "paper": list(cl.paper) if isinstance(cl.paper, tuple) else cl.paper,
                "computed": v,
                "unit": cl.unit,
                "rel_difference": rel,
                "agrees": bool(judge(cl, v)),
                "tolerance": cl.tolerance_text,
                "expected_to_agree": cl.expected,
                "source": cl.source,
                "note": cl.note,
            }
        )
    return out
