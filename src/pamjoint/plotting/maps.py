"""Branches, envelopes and basins: continuation's special points, the operating envelope's
boundaries, the basin of attraction and the largest push over a map."""

from __future__ import annotations

import numpy as np

from .figures import load_pyplot, save_figure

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
    from ..errors import ParameterError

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
