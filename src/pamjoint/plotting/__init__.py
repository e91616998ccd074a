"""Plots (matplotlib is imported inside each function so ``import pamjoint`` stays light):
a joint's figures (:mod:`.figures`), walks and swings animated (:mod:`.animation`), branches,
envelopes and basins (:mod:`.maps`)."""

from .animation import (  # noqa: F401
    MAX_FRAMES,
    animate_joint,
    animate_walk,
    joint_pose,
    plot_gait_map,
    plot_walk,
    walker_pose,
)
from .figures import (  # noqa: F401
    BAND_BINS,
    DRAWN_POINTS,
    decimate,
    load_pyplot,
    plot_amplitude_vs_width,
    plot_atlas,
    plot_comparison,
    plot_muscle_fit,
    plot_pareto,
    plot_pneumatics,
    plot_response,
    plot_trajectory,
    save_figure,
)
from .maps import (  # noqa: F401
    draw_envelope,
    plot_basin,
    plot_branch,
    plot_envelope,
    plot_envelope_and_push,
)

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
