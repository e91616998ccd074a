"""Plots (matplotlib is imported inside each function so ``import pamjoint`` stays light)."""

from __future__ import annotations

import numpy as np


def _pyplot():
    import matplotlib

    if matplotlib.get_backend().lower() not in ("agg", "pdf", "svg") and not _has_display():
        matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _has_display() -> bool:
    import os

    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def _shade_pulses(ax, traj):
    for t0, w in zip(traj.trigger_times, traj.pulse_widths, strict=True):
        ax.axvspan(t0, t0 + w, color="tab:orange", alpha=0.18, lw=0)


def plot_trajectory(traj, ax=None):
    """theta [deg], omega [rad/s] and P_AM [kPa] against time, pulses shaded.

    With ``ax`` (one Axes) only theta is drawn there; otherwise a new figure with three
    stacked panels. Returns the axes (an array for the three-panel figure).
    """
    plt = _pyplot()
    if ax is not None:
        ax.plot(traj.t, np.degrees(traj.theta), lw=1.2)
        ax.plot(traj.trigger_times, np.degrees(traj.peaks), "v", ms=4, color="tab:red")
        _shade_pulses(ax, traj)
        ax.set_xlabel("time [s]")
        ax.set_ylabel("theta [deg]")
        return ax
    fig, axes = plt.subplots(3, 1, sharex=True, figsize=(8, 6.5), constrained_layout=True)
    axes[0].plot(traj.t, np.degrees(traj.theta), lw=1.2)
    axes[0].plot(
        traj.trigger_times,
        np.degrees(traj.peaks),
        "v",
        ms=4,
        color="tab:red",
        label="trigger (peak)",
    )
    axes[0].set_ylabel("theta [deg]")
    axes[0].legend(loc="upper right", fontsize=8)
    axes[1].plot(traj.t, traj.omega, lw=1.2, color="tab:green")
    axes[1].set_ylabel("omega [rad/s]")
    axes[2].plot(traj.t, traj.p_activation / 1e3, lw=1.2, color="tab:purple", label="P_AM")
    axes[2].step(
        traj.t, traj.p_supply / 1e3, where="post", lw=0.8, color="0.4", label="P_S (supply)"
    )
    axes[2].set_ylabel("pressure [kPa]")
    axes[2].set_xlabel("time [s]")
    axes[2].legend(loc="upper right", fontsize=8)
    for a in axes:
        _shade_pulses(a, traj)
        a.grid(alpha=0.3)
    p = traj.pulse
    axes[0].set_title(
        f"P_N = {p.p_nominal / 1e3:g} kPa, dP = {p.delta_p / 1e3:g} kPa, dt = {p.width:g} s"
    )
    return axes
