"""pamjoint: joints that oscillate by phasic activation of McKibben muscles.

A pendulum driven by two antagonistic pneumatic muscles; a pressure pulse triggered at
each peak of the swing keeps up a limit cycle (van der Linde, IEEE T-RA 1999).
"""

from ._startup import quiet_interrupts_at_startup

quiet_interrupts_at_startup()  # first: Ctrl-C during the imports below is one line
# ruff: noqa: E402 (the imports below come after that line on purpose)

from . import errors, identify, plotting, pneumatics, presets, status, synthetic, valve
from .adjust import LinearMap, linearize, settings_for
from .boundaries import Envelope, envelope
from .branch import Branch, SpecialPoint, continuation
from .control import (
    ExactPulseWidthController,
    LoopStabilityWarning,
    PulseWidthController,
    ScheduledPulseWidthController,
)
from .identify import Measurement, compare, fit_damping, fit_muscle
from .joint import Joint, Pulse
from .limit_cycle import LimitCycle, find_limit_cycle
from .optimize import Design, design
from .robustness import (
    Push,
    basin,
    gait_sensitivity_norm,
    largest_push,
    mean_first_passage,
    robustness_map,
)
from .simulate import Impulse, PeakNoise, SimulationStopped, TorquePulse, Trajectory, simulate
from .sweep import atlas

__version__ = "0.1.0"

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
    "LimitCycle",
    "Pulse",
    "TorquePulse",
    "atlas",
    "compare",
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
