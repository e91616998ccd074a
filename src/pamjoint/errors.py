"""Exceptions raised by pamjoint.

Where a user asks for one thing (one limit cycle, one simulation) failures are
exceptions from this module; where a user sweeps a grid they are status codes (the table
of :mod:`pamjoint.status`). Two families:

- :class:`ParameterError`: the input is outside what the model accepts (the CLI exits 2);
- :class:`OutcomeError`: the input is fine, but the model's answer is not what was asked
  for: no cycle, no convergence, an unreachable target (the CLI exits 1). Each carries the
  ``status`` name of the outcome.
"""

from __future__ import annotations

__all__ = [
    "ConvergenceError",
    "IntegrationError",
    "NoGait",
    "NoLimitCycle",
    "OutcomeError",
    "PamjointError",
    "ParameterError",
    "Unreachable",
    "error_for_status",
]


class PamjointError(Exception):
    """Base class of every error pamjoint raises on purpose."""


class ParameterError(PamjointError, ValueError):
    """A parameter or setting is outside its allowed range.

    The message names the parameter, the allowed range and the value received.
    """


class OutcomeError(PamjointError):
    """The model has no answer of the kind asked for; ``status`` names the outcome."""

    def __init__(self, message, status: str = "not-converged"):
        super().__init__(message)
        self.status = status


class NoLimitCycle(OutcomeError):
    """The setting has no limit cycle; ``status`` says why (dies-out, over-top,
    overstretched, pulse-too-long, ...)."""


class NoGait(NoLimitCycle):
    """The walker has no periodic gait at this setting (it falls, ...)."""


class ConvergenceError(OutcomeError):
    """Newton did not converge and the swing did not settle within the budget."""


class IntegrationError(OutcomeError):
    """The integrator failed (step size underflow, a non-finite state, the step budget)."""


class Unreachable(OutcomeError):
    """A wanted amplitude and period lie outside the working area.

    ``nearest`` holds the closest reachable (amplitude_deg, period) found and
    ``settings`` the (p_nominal, delta_p) that reach it.
    """

    def __init__(self, message, nearest=None, settings=None):
        super().__init__(message, status="unreachable")
        self.nearest = nearest
        self.settings = settings


def error_for_status(
    code: int, where: str, no_cycle=NoLimitCycle, what: str = "limit cycle"
) -> OutcomeError:
    """The exception for a status of the table that is not a cycle; ``where`` says at
    which setting (``"at p_nominal=... Pa, ..."``), ``what`` was looked for."""
    from .status import by_code

    s = by_code(code)
    msg = f"no {what} {where}: {s.sentence} (status {s.name})"
    if s.kind == "no-cycle":
        return no_cycle(msg, s.name)
    if s.kind == "integration":
        return IntegrationError(msg, s.name)
    return ConvergenceError(msg, s.name)
