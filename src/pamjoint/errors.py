"""Exceptions raised by pamjoint.

Where a user asks for one thing (one limit cycle, one simulation) failures are
exceptions from this module; where a user sweeps a grid they are status codes.
"""


class PamjointError(Exception):
    """Base class of every error pamjoint raises on purpose."""


class ParameterError(PamjointError, ValueError):
    """A parameter or setting is outside its allowed range.

    The message names the parameter, the allowed range and the value received.
    """


class NoLimitCycle(PamjointError):
    """The setting has no limit cycle (the swing dies out, goes over the top, ...)."""


class ConvergenceError(PamjointError):
    """The Newton iteration on the return map did not converge."""


class IntegrationError(PamjointError):
    """The ODE integrator failed (step size underflow or a non-finite state)."""


class Unreachable(ParameterError):
    """A wanted amplitude and period lie outside the working area.

    ``nearest`` holds the closest reachable (amplitude_deg, period) found and
    ``settings`` the (p_nominal, delta_p) that reach it.
    """

    def __init__(self, message, nearest=None, settings=None):
        super().__init__(message)
        self.nearest = nearest
        self.settings = settings
