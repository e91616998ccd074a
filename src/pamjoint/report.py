"""``pamjoint reproduce``: the paper's figures and numbers from Table I, side by side with
the published values, as files and one self-contained HTML page."""

from __future__ import annotations

import base64
import csv
import datetime
import html
import json
import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import claims
from .analysis.control import PulseWidthController, push_response
from .analysis.envelope import envelope
from .analysis.inverse import linearize
from .analysis.pneumatics import model_study
from .analysis.robustness import largest_push, robustness_map
from .atlas.atlas import OK, atlas
from .model.joint import FIELDS, TABLE_I, Joint, Pulse
from .outputs import check_folder, check_output, writing

__all__ = [
    "PaperResults",
    "comparison",
    "contour_geometry",
    "paper_results",
    "reproduce",
]

PAPER_PULSE = Pulse(1.5e5, 0.4e5, 0.1)
PUSH = 0.28  # rad/s at t = 2 s: moves the next peak by about 0.5 deg
PUSH_TIME = 2.0
FIG5_P_NOMINAL = (1.0e5, 1.5e5, 2.0e5, 2.5e5, 3.0e5)
_STEPS = 9
ENVELOPE_DOMAIN = {"p_nominal": (1e4, 3.4e5), "delta_p": (1e4, 3e5)}  # Pa
PUSH_MAP_POINTS = 6  # per axis of the largest-push map over the Fig. 2 window


def contour_geometry(ds, name, levels=10):
    """How straight and how parallel the contour lines of ``ds[name]`` over (dP, P_N) are,
    in axes scaled to the map ([0, 1] each): the worst distance of a contour from its own
    best straight line, and the spread of the contours' directions [deg]."""
    import contourpy

    z = ds[name].where(ds["status"] == OK).transpose("p_nominal", "delta_p").values
    x = ds["delta_p"].values
    y = ds["p_nominal"].values
    gen = contourpy.contour_generator((x - x.min()) / np.ptp(x), (y - y.min()) / np.ptp(y), z)
    worst, angles = 0.0, []
    for level in np.linspace(np.nanmin(z), np.nanmax(z), levels + 2)[1:-1]:
        for seg in gen.lines(level):
            if len(seg) < 5:
                continue
            c = seg - seg.mean(axis=0)
            _, _, vt = np.linalg.svd(c, full_matrices=False)
            worst = max(worst, float(np.abs(c @ vt[1]).max()))
            angles.append(math.degrees(math.atan2(vt[0, 1], vt[0, 0])))
    rel = (np.array(angles) - angles[0] + 90.0) % 180.0 - 90.0  # directions modulo 180
    return worst, float(rel.max() - rel.min())


def comparison(joint, cycle, lin, ds, fig4_open, fig4_closed, ds5):
    """One row per published quantitative claim of the paper (:mod:`pamjoint.claims`)."""
    return claims.rows(
        claims.measure(joint, cycle, lin, ds, fig4_open, fig4_closed, ds5, contour_geometry)
    )


@dataclass(frozen=True)
class PaperResults:
    """Everything ``pamjoint reproduce`` computes from a joint (before writing files)."""

    lin: object  # LinearMap at the paper's point
    ds: object  # Fig. 2 atlas
    fig4_open: object
    fig4_closed: object
    ds5: object  # Fig. 5 atlas
    rows: list  # the comparison, one row per claim
    study: list  # real pneumatics at the paper's point (pamjoint.analysis.pneumatics.model_study)
    envelope: object = None  # boundary curves over ENVELOPE_DOMAIN
    push: object = None  # the largest push at the paper's point
    push_map: object = None  # the largest push over the Fig. 2 window

    @property
    def cycle(self):
        return self.lin.cycle


def paper_results(joint: Joint | None = None, step=None) -> PaperResults:
    """Compute the paper's results for ``joint`` (Table I by default); ``step(k, text)`` is
    told as each of the steps 2..6 starts."""
    joint = Joint.paper() if joint is None else joint
    step = step or (lambda k, text: None)
    step(2, "limit cycle and linear map at the paper's point")
    lin = linearize(PAPER_PULSE, joint=joint)
    step(3, "atlas over P_N 1-3e5 Pa, dP 0.2-1e5 Pa at dt = 0.1 s -> atlas.nc, fig2.png")
    ds = atlas(np.linspace(1e5, 3e5, 81), np.linspace(2e4, 1e5, 81), PAPER_PULSE.width, joint=joint)
    step(4, f"push of {PUSH} rad/s at t = {PUSH_TIME} s without and with feedback -> fig4.png")
    fig4_open = push_response(PAPER_PULSE, PUSH, PUSH_TIME, None, joint=joint)
    fig4_closed = push_response(
        PAPER_PULSE, PUSH, PUSH_TIME, PulseWidthController.for_cycle(lin.cycle), joint=joint
    )
    step(5, "Theta_F against dt for five P_N -> fig5.png")
    ds5 = atlas(list(FIG5_P_NOMINAL), PAPER_PULSE.delta_p, np.linspace(0.02, 0.3, 29), joint=joint)
    step(6, "comparison with the published values -> comparison.csv, comparison.json")
    rows = comparison(joint, lin.cycle, lin, ds, fig4_open, fig4_closed, ds5)
    step(7, "beyond the paper: real pneumatics at its point -> pneumatics.png")
    study = model_study(PAPER_PULSE, joint=joint) if joint.valve == "rc" else []
    step(8, "beyond the paper: operating envelope and the largest push -> envelope.png")
    env = envelope(PAPER_PULSE.width, joint=joint, **ENVELOPE_DOMAIN)
    push = largest_push(lin.cycle)
    n = PUSH_MAP_POINTS
    push_map = robustness_map(
        np.linspace(1e5, 3e5, n), np.linspace(2e4, 1e5, n), PAPER_PULSE.width, joint=joint
    )
    return PaperResults(lin, ds, fig4_open, fig4_closed, ds5, rows, study, env, push, push_map)


# what reproduce writes into its folder (each checked before any work, each written whole)
REPORT_FILES = (
    "table1.csv", "atlas.nc", "fig2.png", "fig4.png", "fig5.png", "comparison.json",
    "comparison.csv", "pneumatics.png", "envelope.png", "report.html",
)  # fmt: skip


def _write_comparison(rows, put):
    with put("comparison.json") as tmp:
        tmp.write_text(json.dumps(rows, indent=2))
    with put("comparison.csv") as tmp, open(tmp, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        for r in rows:
            w.writerow(
                {
                    k: ("–".join(f"{x:.6g}" for x in v) if isinstance(v, list) else v)
                    for k, v in r.items()
                }
            )


def _derived(joint: Joint) -> list[tuple]:
    """The derived values of Table I: (name, symbol, value, unit, how)."""
    return [
        ("rest_length", "L_0", joint.rest_length, "m", "b/sqrt(3)"),
        ("capacitance", "C_M", joint.capacitance, "kg/Pa", "V_M/(R_gas T_gas), eq. (3)"),
        ("time_constant", "tau", joint.time_constant, "s", "R C_M, eq. (1)"),
        (
            "natural_frequency",
            "omega_B",
            joint.natural_frequency(PAPER_PULSE.p_nominal),
            "rad/s",
            f"at P_N = {PAPER_PULSE.p_nominal:g} Pa",
        ),
        ("slack_angle", "U_0/r", joint.slack_angle, "rad", "a muscle is slack beyond"),
    ]


def _write_table1(joint: Joint, put):
    with put("table1.csv") as tmp, open(tmp, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["name", "symbol", "value", "unit", "derived", "description"])
        for k in TABLE_I:
            f = FIELDS[k]
            w.writerow([k, f.symbol, repr(getattr(joint, k)), f.unit, False, f.description])
        derived = _derived(joint)
        for name, sym, v, unit, desc in derived:
            w.writerow([name, sym, repr(v), unit, True, desc])


def reproduce(
    out_dir="pamjoint-reproduction",
    *,
    joint: Joint | None = None,
    echo=print,
    command="pamjoint reproduce",
    overwrite: bool = False,
):
    """Rebuild the paper's results into ``out_dir``; returns the comparison rows.

    The folder is created if need be; a file of the report's (``REPORT_FILES``) that is
    there and that pamjoint did not write, or that was changed since, is refused before
    any work unless ``overwrite`` (the folder's other files are left alone)."""
    from . import __version__
    from .plotting import (
        load_pyplot,
        plot_amplitude_vs_width,
        plot_atlas,
        plot_envelope_and_push,
        plot_pneumatics,
        plot_response,
    )

    joint = Joint.paper() if joint is None else joint
    out = check_folder(out_dir, option="output folder")
    if out.is_dir():
        for name in REPORT_FILES:
            check_output(out / name, "data", overwrite=overwrite, option="output folder's file")
    out.mkdir(exist_ok=True)

    def put(name):
        return writing(out / name, "data", overwrite=overwrite, option="output folder's file")

    def save(fig, name):
        with put(name) as tmp:
            fig.savefig(tmp, dpi=110)
        plt.close(fig)

    t_start = time.perf_counter()
    plt = load_pyplot()
    echo(f"reproducing the paper into {out}/ in {_STEPS} steps, each said with its duration")
    running = []  # (k, text, start) of the step under way

    def step(k=None, text=""):
        """Close the step under way (its line with its own duration), open step k."""
        now = time.perf_counter()
        if running:
            k0, text0, t0 = running.pop()
            echo(f"[{k0}/{_STEPS}] {text0} ({now - t0:.1f} s)")
        if k is not None:
            running.append((k, text, now))

    step(1, "Table I -> table1.csv")
    _write_table1(joint, put)
    res = paper_results(joint, step)
    with put("atlas.nc") as tmp:
        res.ds.to_netcdf(tmp, engine="h5netcdf")
    save(plot_atlas(res.ds, envelope=res.envelope).ravel()[0].figure, "fig2.png")
    axs = plot_response(
        res.fig4_open.trajectory, res.fig4_closed.trajectory, res.cycle.amplitude_rad, PUSH_TIME
    )
    save(axs[0].figure, "fig4.png")
    save(plot_amplitude_vs_width(res.ds5).figure, "fig5.png")
    rows = res.rows
    _write_comparison(rows, put)
    if res.study:
        save(plot_pneumatics(res.study, res.ds)[0].figure, "pneumatics.png")
    save(plot_envelope_and_push(res.envelope, res.push_map)[0].figure, "envelope.png")
    step(_STEPS, "report.html")
    html = _html(joint, res, out, __version__, command)
    with put("report.html") as tmp:
        tmp.write_text(html)
    step()
    n_ok = sum(r["agrees"] for r in rows if r["expected_to_agree"])
    n_exp = sum(r["expected_to_agree"] for r in rows)
    echo(
        f"done in {time.perf_counter() - t_start:.1f} s: {n_ok} of {n_exp} claims the model "
        f"should reproduce agree; files in {out}/"
    )
    return rows


def _fmt(v):
    if v is None:
        return "–"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, list):
        return " – ".join(_fmt(x) for x in v)
    if isinstance(v, float):
        return f"{v:.4g}"
    return html.escape(str(v))


def _img(path: Path) -> str:
    data = base64.b64encode(path.read_bytes()).decode()
    return f'<img src="data:image/png;base64,{data}" alt="{path.stem}">'


def _table1_html(joint: Joint) -> str:
    rows = "".join(
        f"<tr><td>{FIELDS[k].symbol}</td><td>{html.escape(FIELDS[k].description)}</td>"
        f"<td>{getattr(joint, k):.6g}</td><td>{FIELDS[k].unit}</td></tr>"
        for k in TABLE_I
    )
    rows += "".join(
        f"<tr class='derived'><td>{html.escape(sym)}</td><td>{html.escape(how)} (derived)</td>"
        f"<td>{v:.6g}</td><td>{unit}</td></tr>"
        for _, sym, v, unit, how in _derived(joint)
    )
    return (
        f"<table><tr><th>symbol</th><th>meaning</th><th>value</th><th>unit</th></tr>{rows}</table>"
    )


def _comparison_html(rows) -> str:
    body = ""
    for r in rows:
        cls = "agree" if r["agrees"] else ("differ" if r["expected_to_agree"] else "known")
        rel = "–" if r["rel_difference"] is None else f"{100 * r['rel_difference']:+.2f} %"
        body += (
            f"<tr class='{cls}'><td>{html.escape(r['quantity'])}</td><td>{_fmt(r['paper'])}"
            f"</td><td>{_fmt(r['computed'])}</td><td>{r['unit']}</td><td>{rel}</td>"
            f"<td>{_fmt(r['agrees'])} ({html.escape(r['tolerance'])})</td>"
            f"<td>{html.escape(r['source'])}</td><td>{html.escape(r['note'])}</td></tr>"
        )
    return (
        "<table><tr><th>quantity</th><th>paper</th><th>computed</th><th>unit</th>"
        "<th>difference</th><th>agrees (tolerance)</th><th>source</th><th>note</th></tr>"
        f"{body}</table>"
    )


_STYLE = """
body { font-family: system-ui, sans-serif; max-width: 70em; margin: 2em auto; padding: 0 1em;
       line-height: 1.45; color: #222; }
h1 { font-size: 1.6em; } h2 { margin-top: 2em; border-bottom: 1px solid #ccc; }
table { border-collapse: collapse; margin: 1em 0; font-size: 0.92em; }
td, th { border: 1px solid #ccc; padding: 0.25em 0.6em; vertical-align: top; }
th { background: #f0f0f0; }
tr.derived td { color: #555; font-style: italic; }
tr.agree td { background: #e7f6e7; } tr.differ td { background: #fbe3e3; }
tr.known td { background: #fff6dc; }
img { max-width: 100%; border: 1px solid #ddd; }
code { background: #f4f4f4; padding: 0.1em 0.3em; }
.summary { font-size: 1.1em; background: #f4f8ff; padding: 0.8em; border-radius: 4px; }
"""

# tells the browser test how many of the embedded figures decoded
_IMAGE_CHECK = """<script>
window.addEventListener("load", function () {
  var imgs = Array.prototype.slice.call(document.images);
  var ok = imgs.filter(function (i) { return i.complete && i.naturalWidth > 0; });
  document.body.setAttribute("data-images-total", imgs.length);
  document.body.setAttribute("data-images-loaded", ok.length);
});
</script>"""


def _pneumatics_html(res, out: Path) -> str:
    """The section on real pneumatics: the study at the paper's point and what the
    working area's swings cost in air."""
    if not res.study:
        return ""
    rows = "".join(
        f"<tr><td>{html.escape(r['model'])}</td><td>{1e3 * r['rise_time_s']:.1f}</td>"
        f"<td>{r['amplitude_deg']:.4f} ({100 * r['change']['amplitude_deg']:+.1f} %)</td>"
        f"<td>{r['period_s']:.4f} ({100 * r['change']['period_s']:+.2f} %)</td>"
        f"<td>{r['multiplier']:.4f}</td>"
        f"<td>{r['air_mg_per_cycle']:.3f} ({100 * r['change']['air_mg_per_cycle']:+.1f} %)</td>"
        f"<td>{r['free_air_nl_min']:.3f}</td><td>{r['pneumatic_power_mW']:.0f}</td>"
        f"<td>{100 * r['efficiency']:.1f} %</td></tr>"
        for r in res.study
    )
    ok = res.ds["status"] == OK
    air = res.ds["free_air_nl_min"].where(ok)
    pneu = res.ds["pneumatic_power_mW"].where(ok)
    eff = res.ds["efficiency"].where(ok)
    q = res.ds["power_mW"].where(ok)
    return f"""
<h2>Beyond the paper: real pneumatics</h2>
{_img(out / "pneumatics.png")}
<p>The paper's pressure model is a linear lag into a fixed volume, and its only cost is
the mechanical power Q. At the paper's point, one model change at a time: an ISO 6358
valve whose 10-90 % rise time equals the hose's, the muscle's real volume V(L) that
changes with the swing, and air that heats as it is compressed (κ = 1.4). The swing
itself changes by a few percent; the air it costs is what a designer needs:</p>
<table><tr><th>model</th><th>10-90 % rise [ms]</th><th>Θ_F [deg]</th><th>T_F [s]</th>
<th>multiplier</th><th>air per cycle [mg]</th><th>free air [NL/min]</th>
<th>pneumatic power [mW]</th><th>efficiency Q/pneumatic</th></tr>{rows}</table>
<p>Over the working area of Fig. 2 the swings dissipate {float(q.min()):.1f} to
{float(q.max()):.0f} mW and draw {float(air.min()):.2f} to {float(air.max()):.2f} NL/min
of free air, a pneumatic power of {float(pneu.min()):.0f} to {float(pneu.max()):.0f} mW
(the isothermal exergy of the air moved from the high line to the low one): the joint
turns {100 * float(eff.min()):.1f} to {100 * float(eff.max()):.1f} % of it into
swing.</p>
"""


def _envelope_html(res, out: Path) -> str:
    """The section on the operating envelope and the largest push."""
    if res.envelope is None:
        return ""
    env, push = res.envelope, res.push
    at = {k: env.delta_p_at(k, 1e5) for k in ("grazing", "run-away")}
    pm = res.push_map["largest_push"]
    return f"""
<h2>Beyond the paper: where it stops working, and how hard a push it survives</h2>
{_img(out / "envelope.png")}
<p>Left: the boundaries of the cycles at Δt = {env.width:g} s over a wider domain than
Fig. 2, traced as curves by two-parameter continuation (not read off a grid). Below the
orange line both muscles stay taut all through the swing; above it one goes slack for
part of each swing (the model still holds: a slack muscle pulls nothing); at the red line
the swing reaches the braid's limit, the length at which a muscle's fibres lie straight,
and beyond it no cycle exists: the swing grows until a muscle is overstretched. At
P_N = 100 kPa these lie at ΔP = {at["grazing"] / 1e3:.4f} kPa and
{at["run-away"] / 1e3:.4f} kPa. Right: the largest push the swing survives, over the
window of Fig. 2 — a sudden change of the rate in the direction of motion as the
pendulum passes the vertical, after which the swing comes back to its cycle. At the
paper's point it is {push.delta_omega:.3f} rad/s (the rate there is
{push.stopping_push:.3f} rad/s), and the swing needs {push.cycles_to_recover} cycles to
come back within 1e-6 rad; a larger push ends {push.fate_beyond}. Over the window it
ranges from {float(pm.min()):.2f} to {float(pm.max()):.2f} rad/s.</p>
"""


def _html(joint, res, out, version, command) -> str:
    """The report page: one template of prose around the tables and figures (its length
    is the page's text)."""
    cycle, rows, fig4, ds = res.cycle, res.rows, res.fig4_closed, res.ds
    n_ok = sum(r["agrees"] for r in rows if r["expected_to_agree"])
    n_exp = sum(r["expected_to_agree"] for r in rows)
    when = datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d %H:%M UTC")
    dev = fig4.deviations_deg
    grid = " × ".join(str(n) for n in ds.sizes.values())
    mult_range = next(r["computed"] for r in rows if r["key"] == "multipliers-range")
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8">
<title>pamjoint: reproduction of van der Linde (1999)</title>
<style>{_STYLE}</style></head>
<body>
<h1>Reproduction of “Design, Analysis, and Control of a Low Power Joint for Walking Robots,
by Phasic Activation of McKibben Muscles” (R. Q. van der Linde, IEEE T-RA, 1999)</h1>
<p class="summary">Computed by pamjoint {version} from Table I alone.
Of the {n_exp} published claims the model is expected to reproduce, <b>{n_ok}</b> agree
within their stated tolerance. At the paper's operating point (P_N = 150 kPa,
ΔP = 40 kPa, Δt = 0.1 s) the cycle has a peak of {cycle.amplitude_deg:.3f}°, a period of
{cycle.period:.4f} s, a dominant multiplier of {cycle.multiplier:.4f} and uses
{cycle.power_mW:.2f} mW.</p>

<h2>The system</h2>
<p>A pendulum, standing in for a swinging leg, hangs from a joint. Two pneumatic McKibben
muscles pull on a small cylinder on the joint from opposite sides. One of them is kept at
a fixed nominal pressure P_N. The other is fed through a hose from a three-way valve: each
time the pendulum reaches its highest point on one side (the angular rate passes through
zero going down), the valve raises its supply by ΔP for a time Δt. The pressure in the
muscle follows the supply with a lag τ set by the hose's resistance and the muscle's
capacitance. Because this muscle is stiffer while the leg swings back than it was while the
leg swung out, each pulse feeds a little energy in; damping takes it out again, and the
two balance on a stable limit cycle. The model couples the Chou–Hannaford muscle force, the
first-order pressure lag and the pendulum's equation of motion; the cycle is found as the
fixed point of the map from one peak to the next.</p>

<h2>Table I: parameters</h2>
{_table1_html(joint)}

<h2>Fig. 2: the cycle over the pressure settings</h2>
{_img(out / "fig2.png")}
<p>The paper maps four properties of the cycle over ΔP (horizontal) and P_N (vertical) at
Δt = 0.1 s: the peak angle, the period, the stability multiplier and the power. Here each
of the {grid} settings is solved by Newton's method on the return map. As in the paper,
the peak angle grows mainly with ΔP and the period falls mainly with P_N, so the two
families of contour lines cross almost at right angles, and the lines of each family are
straight. The period contours are also parallel; the amplitude contours fan out somewhat
towards large ΔP. The multiplier stays between
{_fmt(mult_range)}: every cycle is stable, but only slightly, so a disturbance
dies out slowly. Power grows with the swing. Settings above the dashed black line would need
more than P_max in the pulsed muscle and are not computed. One difference from the text
of the paper: the amplitude contours are straight but neither quite parallel nor evenly
spaced, so the plane of eq. (11) through one operating point is accurate near it but not
over the whole map (see the comparison table); <code>pamjoint.settings_for</code> solves the
true model instead.</p>

<h2>Fig. 4: a push, without and with feedback</h2>
{_img(out / "fig4.png")}
<p>The paper's experiment pushes the pendulum during a steady swing. Here the swing starts
on the limit cycle and the rate is changed by {PUSH} rad/s at t = {PUSH_TIME} s, which
moves the next peak by {dev[0]:.3f}°. Without feedback (a) the deviation shrinks by the
multiplier, by {100 * (1 - cycle.multiplier):.0f} % per cycle. With the dead-beat feedback of
eq. (16) on the pulse width (b), the width of the pulse that starts at the disturbed peak is
changed in proportion to the measured error, and the next peak is back within {abs(dev[1]):.4f}°
({100 * abs(dev[1] / dev[0]):.1f} % of the error): back on the orbit after one cycle,
as in the paper. The rule is exact only to first order, so larger pushes leave a larger
share; pamjoint's <code>ExactPulseWidthController</code> solves the one-step map for the
width instead and removes that residue.</p>

<h2>Fig. 5: peak angle against pulse width</h2>
{_img(out / "fig5.png")}
<p>The peak angle rises with the pulse width, and the slope of that rise depends on P_N.
Since the dead-beat gain is the multiplier divided by this slope, the best gain differs
from one operating point to another; pamjoint's
<code>ScheduledPulseWidthController</code> looks it up in an atlas when the settings
change.</p>

{_envelope_html(res, out)}

<h2>Comparison with the published values</h2>
<p>Green: agrees within the tolerance. Red: expected to agree but does not. Yellow: a
statement of the paper this model does not bear out, explained in the note.</p>
{_comparison_html(rows)}
<p>The paper's model was fitted to a rig, and its numbers were computed from it; this
reproduction follows its equations exactly, so differences below about 1 % are expected.
Every number above is also checked in pamjoint's test suite against an independent scipy
implementation of the model.</p>

{_pneumatics_html(res, out)}
<h2>How this page was made</h2>
<p><code>{html.escape(command)}</code> with pamjoint {version}, {when}. The same folder
holds <code>table1.csv</code>, <code>atlas.nc</code>, <code>comparison.csv</code> and
<code>comparison.json</code>.</p>
{_IMAGE_CHECK}
</body></html>
"""
