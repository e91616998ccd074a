"""Plots (matplotlib is imported inside each function so ``import pamjoint`` stays light)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

__all__ = [
    "animate_joint",
    "animate_walk",
    "plot_amplitude_vs_width",
    "plot_atlas",
    "plot_comparison",
    "plot_muscle_fit",
    "plot_gait_map",
    "plot_pareto",
    "plot_pneumatics",
    "plot_response",
    "plot_trajectory",
    "plot_walk",
    "save_figure",
]


def load_pyplot():
    import matplotlib

    if matplotlib.get_backend().lower() not in ("agg", "pdf", "svg") and not _has_display():
        matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save_figure(axes, path, dpi=120, *, overwrite: bool = False) -> Path:
    """Save the figure that holds ``axes`` (one Axes or an array of them) to an image file
    (whole, and recorded as pamjoint's so that a later run may replace it while nobody
    changed it: :mod:`pamjoint.outputs`) and close it."""
    from .outputs import check_figure_path, writing

    path = check_figure_path(path, overwrite=overwrite)
    fig = np.ravel(axes)[0].figure
    key = {"png": "Software", "pdf": "Creator", "svg": "Creator"}.get(path.suffix.lower()[1:])
    try:
        with writing(path, "figure", overwrite=overwrite, option="plot file") as tmp:
            fig.savefig(tmp, dpi=dpi, metadata={key: "pamjoint"} if key else None)
    finally:
        load_pyplot().close(fig)
    return path


def _has_display() -> bool:
    import os

    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


DRAWN_POINTS = 8000  # most points of a drawn line: past it, each bin's extremes


def decimate(t, y, max_points: int = DRAWN_POINTS):
    """(t, y) for drawing: the samples themselves when there are at most ``max_points``,
    else each of max_points/2 bins by its lowest and highest sample (in time order), so
    the line's envelope is what the eye sees of every sample. Memory: O(max_points)."""
    t, y = np.asarray(t), np.asarray(y)
    n = t.size
    if n <= max_points:
        return t, y
    bins = max_points // 2
    edges = np.linspace(0, n, bins + 1).astype(np.int64)
    ilo = np.empty(bins, np.int64)
    ihi = np.empty(bins, np.int64)
    for k in range(bins):  # where in each bin its extremes lie
        seg = y[edges[k] : edges[k + 1]]
        ilo[k] = edges[k] + int(np.argmin(seg))
        ihi[k] = edges[k] + int(np.argmax(seg))
    idx = np.sort(np.concatenate([ilo, ihi]))
    return t[idx], y[idx]


BAND_BINS = 2000  # a series too long to draw as a line is drawn as its band over these


def _draw_series(ax, t, y, *, color, label=None, lw=1.2):
    """A sampled quantity against time: a line while it has at most DRAWN_POINTS samples,
    else the band between its lowest and highest sample in each of BAND_BINS bins (what a
    line of that many samples shows, rendered in constant memory: Agg's rasteriser took
    ~50 MB for a dense line of 8000 points)."""
    t, y = np.asarray(t), np.asarray(y)
    if t.size <= DRAWN_POINTS:
        return ax.plot(t, y, lw=lw, color=color, label=label)
    edges = np.linspace(0, t.size, BAND_BINS + 1).astype(np.int64)[:-1]
    lo, hi = np.minimum.reduceat(y, edges), np.maximum.reduceat(y, edges)
    return ax.fill_between(t[edges], lo, hi, color=color, lw=0, label=label)


def _merged_spans(starts, widths, resolution):
    """(start, width) bands, those closer than ``resolution`` merged into one: a long run's
    tens of thousands of pulses become the few bands a figure can show."""
    out = []
    for a, w in zip(starts, widths, strict=True):
        if out and a - (out[-1][0] + out[-1][1]) < resolution:
            out[-1][1] = max(out[-1][1], a + w - out[-1][0])
        else:
            out.append([a, w])
    return np.array(out).reshape(-1, 2)


def _shade_pulses(ax, traj):
    """The pulses as bands, one collection (pulses closer than a 2000th of the run merged)."""
    if traj.trigger_times.size:
        resolution = (traj.t[-1] - traj.t[0]) / 2000.0
        spans = _merged_spans(traj.trigger_times, traj.pulse_widths, resolution)
        ax.broken_barh(spans, (0, 1), transform=ax.get_xaxis_transform(),
                       color="tab:orange", alpha=0.18, lw=0)  # fmt: skip


def _theta_panel(ax, traj):
    """theta [deg] against time with the triggers (peaks) marked and the pulses shaded."""
    _draw_series(ax, traj.t, np.degrees(traj.theta), color="tab:blue")
    ax.plot(
        *decimate(traj.trigger_times, np.degrees(traj.peaks)),
        "v",
        ms=4,
        color="tab:red",
        label="trigger (peak)",
    )
    _shade_pulses(ax, traj)
    ax.set_ylabel("theta [deg]")


def plot_trajectory(traj, ax=None):
    """theta [deg], omega [rad/s] and P_AM [kPa] against time, pulses shaded.

    With ``ax`` (one Axes) only theta is drawn there; otherwise a new figure with three
    stacked panels. Returns the axes (an array for the three-panel figure).
    """
    if ax is not None:
        _theta_panel(ax, traj)
        ax.set_xlabel("time [s]")
        return ax
    plt = load_pyplot()
    fig, axes = plt.subplots(3, 1, sharex=True, figsize=(8, 6.5), constrained_layout=True)
    _theta_panel(axes[0], traj)
    axes[0].legend(loc="upper right", fontsize=8)
    _draw_series(axes[1], traj.t, traj.omega, color="tab:green")
    axes[1].set_ylabel("omega [rad/s]")
    _draw_series(axes[2], traj.t, traj.p_activation / 1e3, color="tab:purple", label="P_AM")
    if traj.t.size <= DRAWN_POINTS:
        axes[2].step(traj.t, traj.p_supply / 1e3, where="post", lw=0.8, color="0.4",
                     label="P_S (supply)")  # fmt: skip
    else:
        _draw_series(axes[2], traj.t, traj.p_supply / 1e3, color="0.4", label="P_S (supply)")
    axes[2].set_ylabel("pressure [kPa]")
    axes[2].set_xlabel("time [s]")
    axes[2].legend(loc="upper right", fontsize=8)
    for a in axes[1:]:
        _shade_pulses(a, traj)
    for a in axes:
        a.grid(alpha=0.3)
    p = traj.pulse
    axes[0].set_title(
        f"P_N = {p.p_nominal / 1e3:g} kPa, dP = {p.delta_p / 1e3:g} kPa, dt = {p.width:g} s"
    )
    return axes


_PANELS = (
    ("amplitude_deg", "(a) amplitude $\\Theta_F$ [deg]"),
    ("period", "(b) period $T_F$ [s]"),
    ("multiplier", "(c) multiplier (eigenvalue of $\\nabla P^F$)"),
    ("power_mW", "(d) power $Q$ [mW]"),
)


_SETTING_LABELS = {  # scalar coordinate -> (label, scale, unit) in titles
    "p_nominal": ("$P_N$", 1e3, "kPa"),
    "delta_p": ("$\\Delta P$", 1e3, "kPa"),
    "width": ("$\\Delta t$", 1.0, "s"),
}


def _settings_text(ds) -> str:
    """The scalar coordinates of a dataset with their units: "Δt = 0.1 s, beta = 0.02"."""
    parts = []
    for k in ds.coords:
        if ds[k].ndim != 0:
            continue
        v = ds[k].item()
        if isinstance(v, str):
            parts.append(f"{k} = {v}")
            continue
        label, scale, unit = _SETTING_LABELS.get(k, (k, 1.0, ds[k].attrs.get("units", "")))
        unit = "" if unit in ("1", "-") else unit
        parts.append(f"{label} = {v / scale:g} {unit}".rstrip())
    return ", ".join(parts)


def plot_atlas(ds, axes=None, levels=10, envelope=None):
    """The four panels of the paper's Fig. 2 from an atlas: contour maps over dP
    (horizontal) and P_N (vertical), points without a cycle in the working area masked,
    the grid's edge of the working area in red, the bound P_N + dP = P_max dashed, and
    the boundary curves of an :class:`pamjoint.Envelope` where one is given.

    Extra dimensions are reduced to their first value (select with ``ds.sel`` first to
    choose another); the title names the slice drawn. Returns the 2 x 2 array of axes.
    """
    from .errors import ParameterError
    from .status import OK

    if "p_nominal" not in ds.dims or "delta_p" not in ds.dims:
        raise ParameterError("plot_atlas needs p_nominal and delta_p as dimensions of the atlas")
    extra = {d: 0 for d in ds.dims if d not in ("p_nominal", "delta_p")}
    sub = ds.isel(extra).transpose("p_nominal", "delta_p")
    plt = load_pyplot()
    if axes is None:
        fig, axes = plt.subplots(2, 2, figsize=(10, 8.5), constrained_layout=True)
    x = sub["delta_p"].values / 1e3
    y = sub["p_nominal"].values / 1e3
    ok = sub["status"].values == OK
    p_max = float(ds.attrs.get("joint_p_max", np.nan))
    for k, (ax, (name, title)) in enumerate(zip(np.ravel(axes), _PANELS, strict=True)):
        z = np.ma.masked_where(~ok | ~np.isfinite(sub[name].values), sub[name].values)
        ax.set_facecolor("0.93")
        if z.count() >= 4 and z.min() < z.max():
            ax.contourf(x, y, z, levels=levels, cmap="viridis", alpha=0.35)
            cs = ax.contour(x, y, z, levels=levels, colors="k", linewidths=0.8)
            ax.clabel(cs, fontsize=7, fmt="%.3g")
        if ok.any() and not ok.all():
            ax.contour(x, y, ok.astype(float), levels=[0.5], colors="tab:red", linewidths=1.0)
            ax.plot([], [], color="tab:red", lw=1.0, label="working-area edge (grid)")
        if np.isfinite(p_max):
            xx = np.linspace(x.min(), x.max(), 50)
            ax.plot(
                xx,
                p_max / 1e3 - xx,
                "--",
                color="k",
                lw=1.4,
                zorder=5,
                label="$P_N + \\Delta P = P_{max}$",
            )
            ax.set_ylim(y.min(), y.max())
        if envelope is not None:
            draw_envelope(ax, envelope, window=(x.min(), x.max(), y.min(), y.max()))
            ax.set_xlim(x.min(), x.max())
            ax.set_ylim(y.min(), y.max())
        ax.set_title(title, fontsize=10)
        ax.set_xlabel("$\\Delta P$ [kPa]")
        ax.set_ylabel("$P_N$ [kPa]")
        if k == 0 and ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7, loc="lower left")
    fixed = _settings_text(sub)
    np.ravel(axes)[0].figure.suptitle(
        "Limit cycles of the phasic joint" + (f" ({fixed})" if fixed else "")
    )
    return axes


def plot_comparison(comparison, ax=None):
    """theta of a :class:`pamjoint.analysis.identify.Comparison`'s model and measurement against
    time, the peaks marked. Returns the axes."""
    plt = load_pyplot()
    if ax is None:
        _, ax = plt.subplots(figsize=(9, 4), constrained_layout=True)
    m = comparison.measurement
    t0 = m["time_s"][0]
    if "theta_rad" in m:
        ax.plot(
            m["time_s"] - t0,
            np.degrees(m["theta_rad"]),
            ".",
            ms=2,
            color="0.4",
            label="measured",
        )
    ax.plot(comparison.trajectory.t, np.degrees(comparison.trajectory.theta), lw=1.2, label="model")
    for times, peaks, marker, colour, label in (
        (comparison.measured_peak_times, comparison.measured_peaks, "v", "0.2", "measured"),
        (comparison.model_peak_times, comparison.model_peaks, "^", "tab:red", "model"),
    ):
        ax.plot(times, np.degrees(peaks), marker, ms=5, color=colour, label=f"{label} peaks")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("theta [deg]")
    ax.set_title(
        f"model against measurement: RMS {math.degrees(comparison.rms_theta):.3f} deg", fontsize=10
    )
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return ax


def plot_muscle_fit(fit, ax=None):
    """A :class:`pamjoint.analysis.identify.MuscleFit` against its stretch test: the measured forces
    and each law's (the kept one solid, the others dashed) against length, a colour per
    pressure. Returns the axes."""
    plt = load_pyplot()
    if ax is None:
        _, ax = plt.subplots(figsize=(7.5, 4.8), constrained_layout=True)
    curves = fit.curves()
    length, pressure, force = fit.rows
    colours = plt.get_cmap("viridis")(np.linspace(0.0, 0.9, len(curves["pressures"])))
    for k, (p, colour) in enumerate(zip(curves["pressures"], colours, strict=True)):
        near = np.isclose(pressure, p, rtol=1e-6)
        ax.plot(1e3 * length[near], force[near], "o", ms=3.5, color=colour,
                label=f"{p / 1e3:g} kPa")  # fmt: skip
        for j, (law, f) in enumerate(curves["force_n"].items()):
            ax.plot(1e3 * curves["length_m"], f[k], "-" if j == 0 else "--", lw=1.2,
                    color=colour, label=law if k == 0 else None)  # fmt: skip
    ax.set_xlabel("muscle length [mm]")
    ax.set_ylabel("force [N]")
    ax.set_title(
        f"{fit.model} kept: RMS force error {fit.rms_force_error_n:.3g} N "
        f"({100 * fit.rms_share:.2f} % of {fit.max_force_n:.4g} N)",
        fontsize=10,
    )
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, ncol=2)
    return ax


def plot_pareto(design, ax=None):
    """A :class:`pamjoint.analysis.design.Design`'s Pareto front: the best objective against each
    bound on the traced figure (log axes where the figure spans decades), the design itself
    marked. Returns the axes."""
    plt = load_pyplot()
    if ax is None:
        _, ax = plt.subplots(figsize=(6.4, 4.4), constrained_layout=True)
    rows = design.front or []
    name = next(
        (
            k
            for k in (rows[0] if rows else {})
            if k not in (design.objective, "p_nominal", "delta_p", "width")
        ),
        None,
    )
    if name is None:
        raise ValueError("this design has no Pareto front (design(..., pareto=NAME))")
    x = np.array([r[name] for r in rows])
    y = np.array([r[design.objective] for r in rows])
    ax.plot(x, y, "o-", lw=1.4, ms=4, label="best design at each bound")
    ax.plot([design.figures[name]], [design.value], "*", ms=12, color="C3", label="the design")
    if x.min() > 0 and x.max() / x.min() > 100:
        ax.set_xscale("log")
    if y.min() > 0 and y.max() / y.min() > 100:
        ax.set_yscale("log")
    ax.set_xlabel(name)
    ax.set_ylabel(design.objective)
    ax.set_title(f"{design.objective} against {name}", fontsize=10)
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    return ax


def plot_response(
    open_loop,
    closed_loop,
    target_peak=None,
    push_time=None,
    axes=None,
    labels=("(a) without feedback", "(b) with dead-beat feedback on dt"),
):
    """The paper's Fig. 4: theta against time without (a) and with (b) feedback, peaks
    marked, pulses shaded, the push as a vertical line; (c) each peak's deviation from
    Theta_F for both runs. Returns the three axes."""
    plt = load_pyplot()
    if axes is None:
        fig, axes = plt.subplots(
            3,
            1,
            sharex=True,
            figsize=(9, 8),
            constrained_layout=True,
            gridspec_kw={"height_ratios": [1, 1, 0.8]},
        )
    for ax, traj, label in zip(axes[:2], (open_loop, closed_loop), labels, strict=True):
        plot_trajectory(traj, ax=ax)
        if target_peak is not None:
            ax.axhline(np.degrees(target_peak), ls="--", color="0.4", lw=0.8, label="$\\Theta_F$")
        ax.set_title(label, fontsize=10, loc="left")
        ax.set_xlabel("")
    if target_peak is not None:
        for traj, label, m in zip((open_loop, closed_loop), labels, ("o", "s"), strict=True):
            axes[2].plot(
                traj.trigger_times,
                np.degrees(traj.peaks - target_peak),
                m + "-",
                ms=4,
                lw=0.8,
                label=label,
            )
        axes[2].axhline(0.0, color="0.4", lw=0.8)
        axes[2].set_ylabel("peak $-\\ \\Theta_F$ [deg]")
        axes[2].set_title(
            "(c) deviation of each peak from the fixed point", fontsize=10, loc="left"
        )
    axes[2].set_xlabel("time [s]")
    for ax in axes:
        if push_time is not None:
            ax.axvline(push_time, color="tab:red", lw=1.2, label="push")
        ax.grid(alpha=0.3)
    for ax in axes[:2]:  # above the swing, right of the title: over no curve
        ax.legend(loc="lower right", bbox_to_anchor=(1.0, 1.0), ncol=3, fontsize=8, frameon=False)
    axes[2].legend(loc="upper right", fontsize=8)  # the decay has fallen by then
    return axes


def plot_amplitude_vs_width(ds, ax=None):
    """The paper's Fig. 5: Theta_F against dt, one line per P_N, from an atlas over
    ``width`` and ``p_nominal`` (at one dP). Invalid points are left out."""
    from .errors import ParameterError
    from .status import OK

    if "width" not in ds.dims or "p_nominal" not in ds.dims:
        raise ParameterError("plot_amplitude_vs_width needs width and p_nominal as dimensions")
    extra = {d: 0 for d in ds.dims if d not in ("width", "p_nominal")}
    sub = ds.isel(extra)
    plt = load_pyplot()
    if ax is None:
        _, ax = plt.subplots(figsize=(7, 5), constrained_layout=True)
    for pn in sub["p_nominal"].values:
        line = sub.sel(p_nominal=pn)
        ok = line["status"].values == OK
        ax.plot(
            line["width"].values[ok],
            line["amplitude_deg"].values[ok],
            "-o",
            ms=3,
            label=f"$P_N$ = {pn / 1e3:g} kPa",
        )
    fixed = _settings_text(sub)
    ax.set_xlabel("pulse width $\\Delta t$ [s]")
    ax.set_ylabel("$\\Theta_F$ [deg]")
    ax.set_title("Peak angle against pulse width" + (f" ({fixed})" if fixed else ""), fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return ax


def plot_pneumatics(study, ds=None, axes=None):
    """Real pneumatics at a glance: (a) the pulsed muscle's pressure over one cycle for
    each model of :func:`pamjoint.analysis.pneumatics.model_study` (its rows' ``one_cycle``), and
    (b), from an atlas ``ds``, the pneumatic power each working-area cycle draws against
    the mechanical power Q it dissipates, with lines of constant efficiency. Returns the
    axes."""
    from .status import OK

    plt = load_pyplot()
    if axes is None:
        ncols = 2 if ds is not None else 1
        _, axes = plt.subplots(1, ncols, figsize=(6 * ncols, 4.2), constrained_layout=True)
    axes = np.atleast_1d(axes)
    ax = axes[0]
    for row in study:
        run = row["one_cycle"]
        ax.plot(run.t, run.p_activation / 1e3, lw=1.3, label=row["model"])
    ax.set_xlabel("time after the peak [s]")
    ax.set_ylabel("$P_{AM}$ [kPa]")
    p = study[0]["pulse"]
    ax.set_title(f"(a) $P_{{AM}}$ over one cycle ({_pulse_text(p)})", fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    if ds is not None:
        ax = axes[1]
        ok = (ds["status"] == OK).values
        q = ds["power_mW"].values[ok]
        w = ds["pneumatic_power_mW"].values[ok]
        sc = ax.scatter(q, w, c=ds["amplitude_deg"].values[ok], s=4, cmap="viridis")
        plt.colorbar(sc, ax=ax, label="$\\Theta_F$ [deg]")
        top = 1.1 * float(np.nanmax(w))
        for eff in (0.02, 0.05, 0.1, 0.2):  # Q = eff * pneumatic power
            y = min(top, float(np.nanmax(q)) / eff)
            ax.plot([0.0, eff * y], [0.0, y], ":", color="0.4", lw=0.8)
            ax.annotate(
                f"{100 * eff:g} %", (eff * y, 0.97 * y), fontsize=7, color="0.3", ha="right"
            )
        ax.set_ylim(0.0, top)
        ax.set_xlabel("mechanical power $Q$ [mW]")
        ax.set_ylabel("pneumatic power [mW]")
        ax.set_title("(b) what the swing costs in compressed air (working area)", fontsize=10)
        ax.grid(alpha=0.3)
    return axes


def _pulse_text(p) -> str:
    return (
        f"$P_N$ = {p.p_nominal / 1e3:g} kPa, $\\Delta P$ = {p.delta_p / 1e3:g} kPa, "
        f"$\\Delta t$ = {p.width:g} s"
    )


def walker_pose(traj, t):
    """(stance foot x, hip (x, y), swing foot (x, y)) at times t, interpolated (slope
    frame: x along the ground, y normal to it)."""
    ell = traj.walker.leg_length
    cols = [np.interp(t, traj.t, traj.state[:, i]) for i in (0, 1)]
    th, ph = cols
    foot = np.zeros(np.size(t))
    if traj.strike_times.size:
        k = np.searchsorted(traj.strike_times, t, side="right")
        lengths = 2.0 * ell * np.sin(np.abs(traj.strike_states[:, 0]))
        foot = np.concatenate([[0.0], np.cumsum(lengths)])[k]
    hip = np.column_stack([foot - ell * np.sin(th), ell * np.cos(th)])
    al = th - ph
    swing = hip + ell * np.column_stack([np.sin(al), -np.cos(al)])
    return foot, hip, swing


def plot_walk(traj, ax=None, every=None):
    """A stick figure of a walk: the legs at each heel strike (dark) and in between
    (faint), the hip's path, the ground. Returns the axes."""
    plt = load_pyplot()
    if ax is None:
        _, ax = plt.subplots(figsize=(10, 3.2), constrained_layout=True)
    t_end = float(traj.t[-1])
    n = max(int(every or 0), 0) or 40
    times = np.linspace(0.0, t_end, n)
    foot, hip, swing = walker_pose(traj, times)
    for i in range(times.size):
        ax.plot(
            [foot[i], hip[i, 0], swing[i, 0]],
            [0.0, hip[i, 1], swing[i, 1]],
            color="0.75",
            lw=0.8,
            zorder=1,
        )
    if traj.strike_times.size:
        sf, sh, ss = walker_pose(traj, traj.strike_times - 1e-9)
        for i in range(sf.size):
            ax.plot(
                [sf[i], sh[i, 0], ss[i, 0]], [0.0, sh[i, 1], ss[i, 1]], color="k", lw=1.6, zorder=2
            )
            ax.plot(sh[i, 0], sh[i, 1], "o", color="tab:red", ms=5, zorder=3)
    path = traj.hip
    ax.plot(path[:, 0], path[:, 1], color="tab:blue", lw=1.0, label="hip")
    lo, hi = float(min(0.0, swing[:, 0].min())), float(max(path[:, 0].max(), swing[:, 0].max()))
    ax.axhline(0.0, color="0.3", lw=1.0)
    ax.set_xlim(lo - 0.1, hi + 0.1)
    ax.set_aspect("equal")
    unit = "leg lengths" if traj.walker.kind == "simplest" else "m"
    ax.set_xlabel(f"along the ground [{unit}]")
    ax.set_ylabel(f"height [{unit}]")
    ax.set_title(
        f"{traj.walker.kind} walker on slope {traj.walker.slope:g} rad: {traj.steps} steps"
        + (f", {traj.status}" if traj.fell else ""),
        fontsize=10,
    )
    return ax


MAX_FRAMES = 1500  # an animation's frames (a minute at 25 fps); a longer walk plays faster


def _animate(path, fps, overwrite, duration, figure, strip, blit=False, progress=None):
    """Write the frames of ``figure(times)`` (a figure and its ``draw(i)``) over
    ``duration`` seconds: GIF (Pillow) or MP4 (ffmpeg, if installed); where no MP4 writer
    is available, the figure ``strip()`` draws, as a PNG next to ``path``. Returns the path
    written. Real time at ``fps`` while that takes at most ``MAX_FRAMES`` frames; a longer
    run plays faster (the title shows its time)."""
    import warnings

    from .outputs import check_animation_path, writing
    from .progress import Progress
    from .validate import check_number

    path = check_animation_path(path, overwrite=overwrite)
    ext = path.suffix.lower()
    fps = check_number("fps", fps, "1/s", high=1000.0)
    times = np.arange(0.0, duration, 1.0 / fps)  # real time, if it fits
    if times.size > MAX_FRAMES:
        times = np.linspace(0.0, duration, MAX_FRAMES)
    fig, draw = figure(times)
    report = Progress(f"writing {path.name}", len(times), "frames", progress)
    try:
        if ext == ".gif":
            with writing(path, "animation", overwrite=overwrite, option="animation") as tmp:
                _write_gif(fig, draw, len(times), fps, tmp, blit=blit, report=report)
            return path
        import matplotlib.animation as animation

        if animation.FFMpegWriter.isAvailable():
            writer = animation.FFMpegWriter(fps=fps, metadata={"comment": "pamjoint"})
            with writing(path, "animation", overwrite=overwrite, option="animation") as tmp:
                animation.FuncAnimation(fig, draw, frames=len(times), blit=False).save(
                    tmp, writer=writer, progress_callback=lambda i, n: report(i + 1)
                )
            return path
    finally:
        report.close()
        load_pyplot().close(fig)
    png = path.with_suffix(".png")
    warnings.warn(f"no MP4 writer (ffmpeg) installed: wrote {png} instead", stacklevel=4)
    save_figure(strip(), png, overwrite=overwrite)
    return png


def animate_walk(traj, path, fps=25, overwrite=False, progress=None):
    """Write an animation of a walk (see :func:`_animate`; the fallback for MP4 is a strip
    of frames; ``progress`` as :class:`pamjoint.progress.Progress` takes it, in frames).
    Returns the path written."""
    return _animate(
        path,
        fps,
        overwrite,
        float(traj.t[-1]),
        lambda times: _walk_figure(traj, times),
        lambda: plot_walk(traj, every=12),
        progress=progress,
    )


def animate_joint(traj, path, joint=None, fps=25, overwrite=False, progress=None):
    """Write an animation of a simulated run of the joint: the pendulum, the cylinder and
    the two muscles (their length and diameter from the braid's geometry, their colour
    their pressure, a slack muscle's cable dashed) beside theta and P_AM against time (see
    :func:`_animate`; the fallback for MP4 is the time plot; ``progress`` as
    :class:`pamjoint.progress.Progress` takes it, in frames). Returns the path written."""
    from .model.joint import Joint

    joint = traj.joint if joint is None else joint
    joint = Joint.paper() if joint is None else joint
    t0 = float(traj.t[0])
    return _animate(
        path,
        fps,
        overwrite,
        float(traj.t[-1]) - t0,
        lambda times: _joint_figure(traj, joint, t0 + times),
        lambda: plot_trajectory(traj)[0],
        blit=True,
        progress=progress,
    )


def joint_pose(traj, joint, times):
    """At each of ``times``: theta, P_AM, whether the valve feeds the high line, and each
    muscle's drawn length and outer diameter [m] and whether it is slack (a slack muscle
    keeps the length where it went slack; D from its volume, V = pi D^2 L/4)."""
    from .model.muscle import volume

    theta = np.interp(times, traj.t, traj.theta)
    p = np.interp(times, traj.t, traj.p_activation)
    on = traj.supply_at(times) > traj.pulse.p_nominal
    stretch = joint.radius * theta
    shortest = joint.rest_length + joint.slack_elongation
    lengths = np.stack([joint.mounted_length + stretch, joint.mounted_length - stretch])
    slack = lengths < shortest
    lengths = np.clip(lengths, shortest, joint.thread_length)
    v = volume(lengths, joint.thread_length, joint.volume_coefficient)
    diameters = np.sqrt(4.0 * v / (np.pi * lengths))
    return theta, p, on, lengths, diameters, slack


def _joint_figure(traj, joint, times):
    """The joint's mechanism and its time traces, and ``draw(i)``, which poses them at
    ``times[i]``; laid out once."""
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import Normalize
    from matplotlib.patches import Circle, Rectangle

    plt = load_pyplot()
    theta, p, on, lengths, diam, slack = joint_pose(traj, joint, times)
    r, ell = joint.radius, joint.com_distance
    top = r + 1.5 * joint.mounted_length  # the frame the muscles hang from
    fig = plt.figure(figsize=(8.4, 4.2), constrained_layout=True)
    grid = fig.add_gridspec(2, 2, width_ratios=[1.0, 1.5])
    ax = fig.add_subplot(grid[:, 0])
    at, ap = fig.add_subplot(grid[0, 1]), fig.add_subplot(grid[1, 1])
    ax.set_aspect("equal")
    reach = ell * math.sin(min(float(np.max(np.abs(theta))), 0.5 * math.pi))
    half = 1.15 * max(reach, 5.0 * r)
    ax.set_xlim(-half, half)
    ax.set_ylim(-1.1 * ell, top + 0.02 * ell)
    ax.set_axis_off()
    ax.plot([-4 * r, 4 * r], [top, top], color="0.3", lw=3)
    ax.add_patch(Circle((0.0, 0.0), r, fc="0.85", ec="0.3"))
    low = min(float(p.min()), traj.pulse.p_nominal)
    norm = Normalize(low / 1e3, max(float(p.max()), low + 1.0) / 1e3)  # the run's range
    colours = ScalarMappable(norm=norm, cmap="plasma")
    label = "muscle pressure [kPa]"
    fig.colorbar(colours, ax=ax, orientation="horizontal", shrink=0.8, label=label)
    for k, side in enumerate((-1.0, 1.0)):
        ax.text(side * r, top + 0.01 * ell, str(k + 1), ha="center", va="bottom", fontsize=8)
    muscles = [ax.add_patch(Rectangle((0.0, 0.0), 0.0, 0.0, ec="k")) for _ in range(2)]
    cables = [ax.plot([], [], "k-", lw=1)[0] for _ in range(2)]
    (rod,) = ax.plot([], [], "-", color="0.2", lw=2.5)
    (spoke,) = ax.plot([], [], "-", color="0.3", lw=1)
    (bob,) = ax.plot([], [], "o", color="tab:blue", ms=14)
    _theta_panel(at, traj)
    ap.plot(traj.t, traj.p_activation / 1e3, lw=1.2, color="tab:purple")
    ap.set_ylabel("P_AM [kPa]")
    ap.set_xlabel("time [s]")
    _shade_pulses(ap, traj)
    cursors = [a.axvline(times[0], color="k", lw=0.8) for a in (at, ap)]
    title = fig.suptitle("", fontsize=10)
    pressures = np.stack([p, np.full_like(p, traj.pulse.p_nominal)])

    def draw(i):
        th = theta[i]
        rod.set_data([0.0, ell * math.sin(th)], [0.0, -ell * math.cos(th)])
        bob.set_data([ell * math.sin(th)], [-ell * math.cos(th)])
        spoke.set_data([0.0, -r * math.cos(th)], [0.0, -r * math.sin(th)])
        for k, side in enumerate((-1.0, 1.0)):  # muscle 1 left (stretched by theta > 0)
            x = side * r
            d, length = diam[k, i], lengths[k, i]
            muscles[k].set_bounds(x - 0.5 * d, top - length, d, length)
            muscles[k].set_facecolor(colours.to_rgba(pressures[k, i] / 1e3))
            cables[k].set_data([x, x], [top - length, 0.0])
            cables[k].set_linestyle("--" if slack[k, i] else "-")
        for c in cursors:
            c.set_xdata([times[i], times[i]])
        valve = "pulse on" if on[i] else "no pulse"
        title.set_text(
            f"t = {times[i]:.2f} s, theta = {math.degrees(th):+.1f} deg, "
            f"P_AM = {p[i] / 1e3:.0f} kPa ({valve})"
        )
        return (*muscles, *cables, rod, spoke, bob, *cursors, title)

    draw(0)
    fig.canvas.draw()
    fig.set_layout_engine("none")
    return fig, draw


def _walk_figure(traj, times):
    """The stick figure's axes and ``draw(i)``, which poses it at ``times[i]``; laid out
    once (a layout engine run on every frame would cost most of the time)."""
    plt = load_pyplot()
    foot, hip, swing = walker_pose(traj, times)
    fig, ax = plt.subplots(figsize=(6, 3), constrained_layout=True)
    ell = traj.walker.leg_length
    ax.axhline(0.0, color="0.3")
    ax.set_aspect("equal")
    ax.set_ylim(-0.05 * ell, 1.2 * ell)
    (line,) = ax.plot([], [], "k-", lw=2)
    (head,) = ax.plot([], [], "o", color="tab:red", ms=8)
    title = ax.set_title("", fontsize=9)

    def draw(i):
        x = hip[i, 0]
        ax.set_xlim(x - 1.5 * ell, x + 1.5 * ell)
        line.set_data([foot[i], hip[i, 0], swing[i, 0]], [0.0, hip[i, 1], swing[i, 1]])
        head.set_data([hip[i, 0]], [hip[i, 1]])
        title.set_text(f"{traj.walker.kind} walker, t = {times[i]:.2f}")
        return line, head, title

    draw(0)
    fig.canvas.draw()
    fig.set_layout_engine("none")
    return fig, draw


def _write_gif(fig, draw, n, fps, path, blit=False, report=None):
    """The n frames as a GIF, each mapped onto the first frame's palette (the figure's
    colours do not change), marked as pamjoint's. With ``blit`` only the artists ``draw``
    returns are drawn again over the rest, drawn once (for a figure whose axes stay put)."""
    from PIL import Image

    canvas = fig.canvas
    background = None
    if blit:
        moving = draw(0)
        for a in moving:
            a.set_animated(True)
        canvas.draw()
        background = canvas.copy_from_bbox(fig.bbox)
    frames, palette = [], None
    for i in range(n):
        if blit:
            canvas.restore_region(background)
            for a in draw(i):
                (a.axes or fig).draw_artist(a)
        else:
            draw(i)
            canvas.draw()
        image = Image.fromarray(np.asarray(canvas.buffer_rgba())[..., :3])
        if palette is None:
            palette = image.quantize(colors=128, method=Image.Quantize.MEDIANCUT)
        frames.append(image.quantize(palette=palette, dither=Image.Dither.NONE))
        if report is not None:
            report(i + 1)
    frames[0].save(
        path,
        save_all=True,
        append_images=frames[1:],
        duration=round(1000 / fps),
        loop=0,
        comment=b"pamjoint",
    )


def plot_gait_map(ds, ax=None):
    """A gait atlas over (delta_p, width): speed as colour, contours of the largest
    multiplier, unstable and failed settings marked. Returns the axes."""
    from .errors import ParameterError

    if set(ds["speed"].dims) != {"delta_p", "width"}:
        raise ParameterError("plot_gait_map needs a gait atlas over delta_p and width")
    plt = load_pyplot()
    if ax is None:
        _, ax = plt.subplots(figsize=(6.5, 4.6), constrained_layout=True)
    sub = ds.transpose("width", "delta_p")
    x = sub["delta_p"].values / 1e3
    y = sub["width"].values
    speed = np.ma.masked_invalid(sub["speed"].values)
    pcm = ax.pcolormesh(x, y, speed, shading="nearest", cmap="viridis")
    plt.colorbar(pcm, ax=ax, label="speed [m/s]")
    mult = sub["multiplier_modulus"].values
    if np.isfinite(mult).sum() >= 4:
        cs = ax.contour(
            x,
            y,
            np.ma.masked_invalid(mult),
            levels=[0.6, 0.7, 0.8, 0.9, 1.0],
            colors="w",
            linewidths=0.8,
        )
        ax.clabel(cs, fontsize=7, fmt="|λ| %.1f")
    bad = sub["status"].values != 0
    yy, xx = np.meshgrid(y, x, indexing="ij")
    ax.plot(xx[bad], yy[bad], "x", color="tab:red", ms=4, label="no stable gait")
    ax.set_xlabel("$\\Delta P$ [kPa]")
    ax.set_ylabel("pulse width $\\Delta t$ [s]")
    slope = float(ds.attrs.get("walker_slope", 0.0))
    pn = float(ds["p_nominal"]) if "p_nominal" in ds.coords and ds["p_nominal"].ndim == 0 else None
    extra = f", $P_N$ = {pn / 1e3:g} kPa" if pn else ""
    ax.set_title(f"gaits of the pneumatic walker, slope {slope:g} rad{extra}", fontsize=10)
    if bad.any():
        ax.legend(fontsize=7, loc="upper right")
    return ax


# --- branches, envelopes, basins ----------------------------------------------------------
_SPECIAL_MARKERS = {
    "fold": ("o", "tab:red"),
    "period-doubling": ("s", "tab:purple"),
    "neimark-sacker": ("D", "tab:brown"),
    "grazing": ("^", "tab:orange"),
    "working-area-edge": ("v", "tab:green"),
    "p-max": ("P", "k"),
    "run-away": ("X", "tab:red"),
}
_BOUNDARY_STYLE = {  # kind: (colour, line style, label)
    "grazing": ("tab:orange", "-", "slack onset"),
    "working-area-edge": ("tab:green", "-", "working-area edge ($\\Delta t = T_F/2$)"),
    "run-away": ("tab:red", "-", "run-away (braid's limit)"),
}


def plot_branch(branch, y="amplitude_deg", ax=None, save=None, overwrite=False):
    """A branch: ``y`` (a variable of ``branch.ds``, or a section coordinate index) against
    the parameter; stable solid, unstable dashed, special points marked. Returns the axes."""
    from .errors import ParameterError

    plt = load_pyplot()
    if ax is None:
        _, ax = plt.subplots(figsize=(6.4, 4.2), constrained_layout=True)
    ds = branch.ds
    name = branch.parameter
    if isinstance(y, int):
        values, label = ds["y"].values[:, y], f"y[{y}]"
    elif y in ds:
        values, label = ds[y].values, y
    else:
        raise ParameterError(f"y must be one of {', '.join(ds.data_vars)}, got {y!r}")
    lam = ds[name].values
    stable = ds["stable"].values
    for flag, style in ((True, "-"), (False, "--")):
        v = np.where(stable == flag, values, np.nan)
        ax.plot(lam, v, style, color="k", lw=1.3, label="stable" if flag else "unstable")
    for p in branch.special_points:
        marker, colour = _SPECIAL_MARKERS[p.kind]
        yv = np.degrees(p.state[0]) if y == "amplitude_deg" else values[p.index]
        ax.plot([p.value], [yv], marker, color=colour, ms=7, label=f"{p.kind} {p.value:.6g}")
    ax.set_xlabel(name)
    ax.set_ylabel(label)
    ax.legend(fontsize=7)
    ax.set_title(f"Branch along {name} (ends: {branch.end})", fontsize=10)
    if save is not None:
        save_figure(ax, save, overwrite=overwrite)
    return ax


def draw_envelope(ax, env, kpa=True, window=None):
    """Draw an Envelope's curves on axes over (dP, P_N); with ``window`` (x0, x1, y0, y1)
    in the plotted units, only the pieces that cross it (and in the legend only those)."""
    scale = 1e3 if kpa else 1.0
    for kind, pieces in env.curves.items():
        colour, style, label = _BOUNDARY_STYLE[kind]
        drawn = 0
        for c in pieces:
            x, y = c[:, 1] / scale, c[:, 0] / scale
            if window is not None:
                x0, x1, y0, y1 = window
                if not ((x >= x0) & (x <= x1) & (y >= y0) & (y <= y1)).any():
                    continue
            ax.plot(x, y, style, color=colour, lw=2.0, label=None if drawn else label, zorder=6)
            drawn += 1


def plot_envelope(env, ax=None, save=None, overwrite=False):
    """The boundary curves of an Envelope over (dP, P_N) [kPa], with P_N + dP = P_max."""
    plt = load_pyplot()
    if ax is None:
        _, ax = plt.subplots(figsize=(6.4, 5.0), constrained_layout=True)
    draw_envelope(ax, env)
    line = env.p_max_line
    ax.plot(
        line[:, 1] / 1e3,
        line[:, 0] / 1e3,
        "--",
        color="k",
        lw=1.2,
        label="$P_N + \\Delta P = P_{max}$",
    )
    ax.set_xlim(env.delta_p[0] / 1e3, env.delta_p[1] / 1e3)
    ax.set_ylim(env.p_nominal[0] / 1e3, env.p_nominal[1] / 1e3)
    ax.set_xlabel("$\\Delta P$ [kPa]")
    ax.set_ylabel("$P_N$ [kPa]")
    ax.set_title(f"Operating envelope at $\\Delta t$ = {env.width:g} s", fontsize=10)
    ax.legend(fontsize=7, loc="lower right")
    if save is not None:
        save_figure(ax, save, overwrite=overwrite)
    return ax


def plot_basin(ds, ax=None, save=None, overwrite=False):
    """A basin of attraction (from :func:`pamjoint.basin`): each cell coloured by its fate,
    the cycle marked. Returns the axes."""
    from matplotlib.colors import ListedColormap

    plt = load_pyplot()
    if ax is None:
        _, ax = plt.subplots(figsize=(6.4, 4.8), constrained_layout=True)
    fates = ds.attrs["fates"].split(",")
    dims = ds["fate"].dims
    x, yv = ds[dims[0]].values, ds[dims[1]].values
    colours = [
        "tab:green",
        "tab:gray",
        "tab:blue",
        "tab:red",
        "tab:purple",
        "tab:brown",
        "tab:olive",
        "tab:cyan",
        "k",
        "tab:pink",
    ]
    code = ds["fate"].values
    present = sorted(set(np.unique(code)))
    cmap = ListedColormap([colours[i % len(colours)] for i in range(len(fates))])
    xs = np.degrees(x) if dims[0] == "theta" else x
    ys = yv / 1e3 if dims[1] == "p_activation" else yv
    ax.pcolormesh(xs, ys, code.T, cmap=cmap, vmin=-0.5, vmax=len(fates) - 0.5, shading="nearest")
    for i in present:
        ax.plot([], [], "s", color=colours[i % len(colours)], label=fates[i])
    c = ds.attrs["cycle_state"]
    ax.plot(
        np.degrees(c[0]) if dims[0] == "theta" else c[0],
        c[1] / 1e3 if dims[1] == "p_activation" else c[1],
        "*",
        color="w",
        ms=12,
        mec="k",
        label="the cycle",
    )
    ax.set_xlabel("peak angle [deg]" if dims[0] == "theta" else dims[0])
    ax.set_ylabel("$P_{AM}$ at the peak [kPa]" if dims[1] == "p_activation" else dims[1])
    ax.set_title(
        f"Basin of attraction ({100 * ds.attrs['area_fraction']:.1f} % of the grid)", fontsize=10
    )
    ax.legend(fontsize=7, loc="upper right")
    if save is not None:
        save_figure(ax, save, overwrite=overwrite)
    return ax


def plot_envelope_and_push(env, push_map):
    """Two panels: the envelope's curves, and the largest push over a robustness map."""
    plt = load_pyplot()
    fig, axs = plt.subplots(1, 2, figsize=(12, 4.8), constrained_layout=True)
    plot_envelope(env, ax=axs[0])
    sub = push_map.transpose("p_nominal", "delta_p")
    x, y = sub["delta_p"].values / 1e3, sub["p_nominal"].values / 1e3
    z = np.ma.masked_invalid(sub["largest_push"].values)
    mesh = axs[1].pcolormesh(x, y, z, shading="nearest", cmap="viridis")
    fig.colorbar(mesh, ax=axs[1], label="largest push survived [rad/s]")
    for i, pn in enumerate(y):
        for k, dp in enumerate(x):
            if not np.ma.is_masked(z[i, k]):
                axs[1].text(
                    dp, pn, f"{z[i, k]:.1f}", ha="center", va="center", fontsize=7, color="w"
                )
    axs[1].set_xlabel("$\\Delta P$ [kPa]")
    axs[1].set_ylabel("$P_N$ [kPa]")
    axs[1].set_title(
        f"Largest push survived ($\\Delta t$ = {float(sub['width']):g} s)", fontsize=10
    )
    return axs
