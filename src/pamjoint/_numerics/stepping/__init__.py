"""One stepping driver for the Python side: a plant's state, workspaces, mode, time and
step between calls of the compiled integrator (simulate and the rig simulator drive a
joint through it). Python only, and outside the kernels' stamp (a package of its own, not
one of ``_numerics/*.py``): an edit here compiles nothing again."""

from __future__ import annotations

import numpy as np

from .. import layout as L
from ..engine import kernels_for

# how a segment ended (beside the statuses of pamjoint.status)
SECTION = L.SEG_SECTION  # on the section: a peak (the joint), a heel strike (a walker)
FULL = L.SEG_FULL  # the record is full: call again
END = L.SEG_END  # at the end time
RECORD_COLUMNS = L.REC_COLS  # t and the state's first entries, a row per accepted step


def state_on_section(par, y) -> np.ndarray:
    """The full state at section coordinates y (the plant's lift)."""
    y0 = np.zeros(L.MMAX)
    y0[: len(y)] = y
    x = np.zeros(L.NFULL)
    kernels_for(par).plants.lift(y0, x, int(par[L.P_NBASE]), 0)
    return x


class Stepper:
    """A plant integrated from Python, a segment at a time.

    ``par`` is the plant's parameter vector (from :mod:`.pack`); ``record_rows`` the rows
    of the record a segment fills (0: none). ``x`` is the full state (set its first
    entries before :meth:`start`), ``t`` the time, ``h`` the step the next segment tries.
    """

    def __init__(self, par, h: float, record_rows: int = 0):
        self.par = par
        self.x = np.zeros(L.NFULL)
        self.ws = np.zeros((L.NWS, L.NFULL))
        self.tally = np.zeros(L.NTALLY)
        self.rec = np.empty((record_rows, RECORD_COLUMNS))
        self.nbase = int(par[L.P_NBASE])
        self.t = 0.0
        self.h = h
        self.mode = 0
        kernels = kernels_for(par)
        self._plant = kernels.plants
        self._segment = kernels.integrator.segment

    @property
    def max_step(self) -> float:
        return float(self.par[L.P_HMAX])

    @property
    def first_step(self) -> float:
        """The step a fresh start tries."""
        return float(self.par[L.P_H0])

    @property
    def time_limit(self) -> float:
        """How long a period may last before the plant is taken to have stopped [s]."""
        return float(self.par[L.P_TMAX])

    def reset(self) -> None:
        """The plant's jump at the section (a walker's heel strike) on the state."""
        self._plant.reset(self.x, self.par, self.nbase, 0)

    def start(self) -> None:
        """The mode the state is in with the valve closed."""
        self.mode = int(self._plant.initial_mode(self.x, self.par))

    def valve(self, on: bool) -> None:
        """The mode with the valve opened or closed at the current state."""
        self.mode = int(self._plant.valve_mode(self.x, self.par, self.mode, int(on)))

    def set_torque(self, torque: float) -> None:
        """An external torque on the joint from now on [N m]."""
        self.par[L.P_TORQUE] = torque

    def rate(self) -> np.ndarray:
        """dx/dt of the base state now."""
        f = np.zeros(L.NFULL)
        self._plant.rhs(self.x, self.par, self.mode, self.nbase, f, self.ws[L.WS_JAC])
        return f

    def advance(self, t_end: float) -> tuple[int, int]:
        """Integrate towards t_end: (how it ended: SECTION, FULL, END or a status code, rows
        recorded). A segment takes at most the step budget; then it ends FULL."""
        self.tally[L.T_STEPS] = 0.0
        code, self.t, self.h, nrec, self.mode = self._segment(
            self.x, self.t, t_end, self.h, self.par, self.mode, self.nbase, self.ws, self.rec, 0,
            self.tally,
        )  # fmt: skip
        return int(code), int(nrec)
