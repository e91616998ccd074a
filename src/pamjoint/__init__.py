"""pamjoint: joints that oscillate by phasic activation of McKibben muscles.

A pendulum driven by two antagonistic pneumatic muscles; a pressure pulse triggered at
each peak of the swing keeps up a limit cycle (van der Linde, IEEE T-RA 1999).
"""

from ._startup import quiet_interrupts_at_startup

quiet_interrupts_at_startup()  # first: Ctrl-C during the imports below is one line
# ruff: noqa: E402 (the imports below come after that line on purpose)

from . import _moved, errors, plotting, status
from .analysis import identify, pneumatics, synthetic
from .analysis.compare import compare
from .analysis.continuation import Branch, SpecialPoint, continuation
from .analysis.control import (
    ExactPulseWidthController,
    LoopStabilityWarning,
    PulseWidthController,
    ScheduledPulseWidthController,
)
from .analysis.design import Design, design
from .analysis.envelope import Envelope, envelope
from .analysis.gait import find_gait, simulate_walk
from .analysis.identify import Measurement, fit_damping, fit_muscle
from .analysis.inverse import LinearMap, linearize, settings_for
from .analysis.limit_cycle import LimitCycle, find_limit_cycle
from .analysis.robustness import (
    Push,
    basin,
    gait_sensitivity_norm,
    largest_push,
    mean_first_passage,
    robustness_map,
)
from .analysis.simulate import (
    Impulse,
    PeakNoise,
    SimulationStopped,
    TorquePulse,
    Trajectory,
    simulate,
)
from .atlas.atlas import atlas
from .atlas.atlas import summary as atlas_summary
from .kernels import compile_kernels
from .model import presets, valve
from .model.joint import Joint, Pulse
from .model.walkers import KneedWalker, PneumaticWalker, SimplestWalker

__version__ = "0.1.0"

_moved.install()  # the old module paths (pamjoint.sweep, pamjoint.joint, ...) for 0.1


def __getattr__(name):
    """``pamjoint.<old module>`` (moved in 0.1) as an attribute, with its warning."""
    if _moved.new_home(f"pamjoint.{name}") is None:
        raise AttributeError(f"module 'pamjoint' has no attribute {name!r}")
    return _moved.moved_module(f"pamjoint.{name}")


__all__ = [
    "Branch",
    "SpecialPoint",
    "continuation",
    "Envelope",
    "Push",
    "basin",
    "gait_sensitivity_norm",
    "largest_push",
    "mean_first_passage",
    "robustness_map",
    "envelope",
    "ExactPulseWidthController",
    "Impulse",
    "LinearMap",
    "Measurement",
    "LoopStabilityWarning",
    "PeakNoise",
    "PulseWidthController",
    "SimulationStopped",
    "ScheduledPulseWidthController",
    "Design",
    "design",
    "Joint",
    "KneedWalker",
    "PneumaticWalker",
    "SimplestWalker",
    "find_gait",
    "simulate_walk",
    "LimitCycle",
    "Pulse",
    "TorquePulse",
    "atlas",
    "atlas_summary",
    "compare",
    "compile_kernels",
    "fit_damping",
    "fit_muscle",
    "Trajectory",
    "__version__",
    "errors",
    "identify",
    "status",
    "plotting",
    "pneumatics",
    "presets",
    "valve",
    "find_limit_cycle",
    "linearize",
    "settings_for",
    "simulate",
    "synthetic",
]
