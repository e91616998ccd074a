"""Parameters of the joint (Table I) and of the pressure course (the pulse).

Everything is in SI units; pressures are gauge pressures (relative to ambient).
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np

from .errors import ParameterError


def check_number(name: str, value, unit: str = "", *, low=0.0, low_open=True, high=None):
    """Return ``value`` as a float if it is finite and inside the range, else raise.

    The error message names the parameter, the allowed range and the value received,
    e.g. ``"delta_p must be > 0 Pa, got -4000.0"``.
    """
    u = f" {unit}" if unit else ""
    if low is None:
        rng = f"<= {high}{u}" if high is not None else "finite"
    else:
        rng = f"{'>' if low_open else '>='} {low:g}{u}"
        if high is not None:
            rng += f" and <= {high:g}{u}"
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ParameterError(f"{name} must be a finite number {rng}, got {value!r}") from None
    bad = not math.isfinite(v)
    if not bad and low is not None:
        bad = v <= low if low_open else v < low
    if not bad and high is not None:
        bad = v > high
    if bad:
        raise ParameterError(f"{name} must be {rng}, got {v!r}")
    return v


# name -> (unit, description, lower bound, lower bound open?)
_JOINT_FIELDS = {
    "mass": ("kg", "pendulum mass M", 0.0, True),
    "gravity": ("m/s^2", "gravitational acceleration g", 0.0, False),
    "com_distance": ("m", "joint to centre of gravity, l", 0.0, True),
    "inertia": ("kg m^2", "pendulum inertia about the joint, I_P", 0.0, True),
    "radius": ("m", "radius of the cylinder the muscles act on, r", 0.0, True),
    "thread_length": ("m", "thread length of one braid fibre, b", 0.0, True),
    "turns": ("-", "number of turns of one fibre, n", 0.0, True),
    "pre_elongation": ("m", "pre-elongation of each muscle, U_0", 0.0, False),
    "beta": ("-", "dimensionless damping ratio (fitted)", 0.0, False),
    "hose_resistance": ("Pa s/kg", "pneumatic resistance of the hose, R", 0.0, True),
    "gas_constant": ("J/(kg K)", "specific gas constant of air, R_gas", 0.0, True),
    "gas_temperature": ("K", "gas temperature, T_gas", 0.0, True),
    "muscle_volume": ("m^3", "muscle volume for the pressure dynamics, V_M", 0.0, True),
    "p_max": ("Pa", "highest allowed muscle pressure", 0.0, True),
}


@dataclass(frozen=True)
class Joint:
    """The pendulum joint with two antagonistic McKibben muscles (SPEC section 2).

    Parameters
    ----------
    mass : float
        Pendulum mass M [kg].
    gravity : float
        Gravitational acceleration g [m/s^2].
    com_distance : float
        Distance from the joint to the centre of gravity, l [m].
    inertia : float
        Pendulum inertia about the joint, I_P [kg m^2].
    radius : float
        Radius of the cylinder the muscles act on, r [m].
    thread_length : float
        Thread length of one braid fibre, b [m].
    turns : float
        Number of turns of one fibre, n [-].
    pre_elongation : float
        Pre-elongation of each muscle, U_0 [m].
    beta : float
        Dimensionless damping ratio beta [-], eq. (8).
    hose_resistance : float
        Pneumatic resistance of the hose, R [Pa s/kg].
    gas_constant : float
        Specific gas constant, R_gas [J/(kg K)].
    gas_temperature : float
        Gas temperature, T_gas [K].
    muscle_volume : float
        Muscle volume taken constant for the pressure dynamics, V_M [m^3].
    p_max : float
        Highest allowed muscle (gauge) pressure [Pa].
    """

    mass: float = 0.309
    gravity: float = 9.81
    com_distance: float = 0.273
    inertia: float = 0.0317
    radius: float = 0.018
    thread_length: float = 0.1126
    turns: float = 1.83
    pre_elongation: float = 0.01
    beta: float = 0.026
    hose_resistance: float = 2.80e8
    gas_constant: float = 287.0
    gas_temperature: float = 293.0
    muscle_volume: float = 13.1e-6
    p_max: float = 3.5e5

    def __post_init__(self):
        for name, (unit, _, low, low_open) in _JOINT_FIELDS.items():
            v = check_number(name, getattr(self, name), unit, low=low, low_open=low_open)
            object.__setattr__(self, name, v)
        if self.pre_elongation >= self.rest_length:
            raise ParameterError(
                f"pre_elongation must be < rest_length = {self.rest_length:.6g} m "
                f"(thread_length/sqrt(3)), got {self.pre_elongation!r}"
            )

    @classmethod
    def paper(cls) -> Joint:
        """The parameters of Table I of the paper (the dataclass defaults).

        References
        ----------
        R. Q. van der Linde, "Design, Analysis, and Control of a Low Power Joint for
        Walking Robots, by Phasic Activation of McKibben Muscles", IEEE Trans. Robotics
        and Automation 15(4), 1999, Table I.
        """
        return cls()

    def replace(self, **changes) -> Joint:
        """A copy with some fields changed (validated like the constructor)."""
        unknown = sorted(set(changes) - set(_JOINT_FIELDS))
        if unknown:
            raise ParameterError(_unknown_message("Joint parameter", unknown[0]))
        return dataclasses.replace(self, **changes)

    # -- derived quantities (SPEC section 2) ---------------------------------
    @property
    def rest_length(self) -> float:
        """Muscle rest length L_0 = b/sqrt(3) [m] (no stretch without load)."""
        return self.thread_length / math.sqrt(3.0)

    @property
    def capacitance(self) -> float:
        """Pneumatic capacitance C_M = V_M/(R_gas T_gas) [kg/Pa], eq. (3)."""
        return self.muscle_volume / (self.gas_constant * self.gas_temperature)

    @property
    def time_constant(self) -> float:
        """Time constant of the activation pressure tau = R C_M [s], eq. (1)."""
        return self.hose_resistance * self.capacitance

    @property
    def force_coefficient(self) -> float:
        """b^2/(4 pi n^2) [m^2], the pressure-to-force area of eq. (5)."""
        return self.thread_length**2 / (4.0 * math.pi * self.turns**2)

    @property
    def rest_strain(self) -> float:
        """Strain of both muscles at theta = 0, eps_0 = U_0/L_0 [-]."""
        return self.pre_elongation / self.rest_length

    @property
    def slack_angle(self) -> float:
        """|theta| beyond which one muscle is slack, U_0/r [rad]."""
        return self.pre_elongation / self.radius

    def _stiffness_slope(self) -> float:
        """d(omega_B^2)/dP_N [1/(Pa s^2)]: both muscles' stiffness per unit pressure."""
        dfde_per_pa = self.force_coefficient * (2.0 + 2.0 * self.rest_strain)  # dF/deps / P
        return 2.0 * self.radius**2 * dfde_per_pa / (self.rest_length * self.inertia)

    def natural_frequency(self, p_nominal: float) -> float:
        """Small-oscillation frequency omega_B about theta = 0 with both muscles at P_N.

        omega_B^2 = (M g l + 2 r^2 dF/deps(eps_0, P_N)/L_0)/I_P  [rad/s].
        """
        p = check_number("p_nominal", p_nominal, "Pa", low=0.0, low_open=False)
        return float(self.natural_frequencies(p))

    def natural_frequencies(self, p_nominal):
        """omega_B for an array of P_N (unchecked; see :meth:`natural_frequency`)."""
        gravity_term = self.mass * self.gravity * self.com_distance / self.inertia
        return np.sqrt(gravity_term + self._stiffness_slope() * np.asarray(p_nominal, float))

    def settings_allowed(self, p_nominal, delta_p, width):
        """True where P_N + dP <= p_max and dt <= pi/omega_B (half the natural period)."""
        pn = np.asarray(p_nominal, float)
        return (pn + np.asarray(delta_p, float) <= self.p_max) & (
            np.asarray(width, float) <= np.pi / self.natural_frequencies(pn)
        )

    def natural_frequency_slope(self, p_nominal: float) -> float:
        """d omega_B / d P_N [rad/(s Pa)]."""
        return self._stiffness_slope() / (2.0 * self.natural_frequency(p_nominal))

    def derived(self) -> dict:
        """The derived quantities, by name, in SI units."""
        return {
            "rest_length": self.rest_length,
            "capacitance": self.capacitance,
            "time_constant": self.time_constant,
            "force_coefficient": self.force_coefficient,
            "slack_angle": self.slack_angle,
        }

    def to_dict(self) -> dict:
        return {f.name: getattr(self, f.name) for f in fields(self)}

    # -- TOML ---------------------------------------------------------------
    @classmethod
    def from_toml(cls, path) -> Joint:
        """Read a joint from a TOML file of ``name = value`` lines (SI units).

        Keys are the field names; missing keys keep the paper's value. A table
        ``[joint]`` is accepted too.
        """
        path = Path(path)
        try:
            data = tomllib.loads(path.read_text())
        except FileNotFoundError:
            raise ParameterError(f"params file {str(path)!r} does not exist") from None
        except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
            raise ParameterError(f"params file {str(path)!r} is not valid TOML: {exc}") from None
        if isinstance(data.get("joint"), dict) and len(data) == 1:
            data = data["joint"]
        unknown = sorted(set(data) - set(_JOINT_FIELDS))
        if unknown:
            raise ParameterError(f"{path}: " + _unknown_message("key", unknown[0]))
        return cls(**data)

    def to_toml(self, path, comment: str = "") -> None:
        """Write every field as ``name = value  # unit`` to a TOML file (atomically: a
        failed write leaves no half-written file)."""
        import os

        lines = ["# pamjoint joint parameters, SI units"]
        lines += [f"# {c}" for c in comment.splitlines()]
        for name, (unit, desc, _, _) in _JOINT_FIELDS.items():
            lines.append(f"{name} = {getattr(self, name)!r}  # [{unit}] {desc}")
        path = Path(path)
        tmp = path.with_name(path.name + ".tmp")
        tmp.write_text("\n".join(lines) + "\n")
        os.replace(tmp, path)


def _unknown_message(what: str, name: str) -> str:
    import difflib

    close = difflib.get_close_matches(name, list(_JOINT_FIELDS), n=1)
    hint = f" (did you mean {close[0]!r}?)" if close else ""
    return f"unknown {what} {name!r}{hint}; expected one of: {', '.join(_JOINT_FIELDS)}"


JOINT_FIELDS = tuple(_JOINT_FIELDS)
JOINT_UNITS = {k: v[0] for k, v in _JOINT_FIELDS.items()}
JOINT_DESCRIPTIONS = {k: v[1] for k, v in _JOINT_FIELDS.items()}


@dataclass(frozen=True)
class Pulse:
    """The pressure course of the activation muscle (SPEC section 1).

    Parameters
    ----------
    p_nominal : float
        Nominal pressure P_N of both muscles [Pa].
    delta_p : float
        Pressure rise Delta P of the supply of muscle 1 during a pulse [Pa].
    width : float
        Pulse width Delta t [s], started at each positive peak.
    """

    p_nominal: float
    delta_p: float
    width: float

    def __post_init__(self):
        object.__setattr__(self, "p_nominal", check_number("p_nominal", self.p_nominal, "Pa"))
        object.__setattr__(self, "delta_p", check_number("delta_p", self.delta_p, "Pa"))
        object.__setattr__(self, "width", check_number("width", self.width, "s"))

    def replace(self, **changes) -> Pulse:
        return dataclasses.replace(self, **changes)

    def check_for(self, joint: Joint) -> None:
        """Check the limits that need the joint: P_N + dP <= p_max, width <= T_B/2."""
        if joint.settings_allowed(self.p_nominal, self.delta_p, self.width):
            return
        total = self.p_nominal + self.delta_p
        if total > joint.p_max:
            raise ParameterError(
                f"p_nominal + delta_p must be <= p_max = {joint.p_max:g} Pa, got "
                f"{total:g} Pa ({self.p_nominal:g} + {self.delta_p:g})"
            )
        half_period = math.pi / joint.natural_frequency(self.p_nominal)
        if self.width > half_period:
            raise ParameterError(
                f"width must be > 0 s and <= half the natural period pi/omega_B = "
                f"{half_period:.4g} s, got {self.width!r}"
            )

    def to_dict(self) -> dict:
        return {"p_nominal": self.p_nominal, "delta_p": self.delta_p, "width": self.width}
