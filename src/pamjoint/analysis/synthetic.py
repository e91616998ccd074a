"""Synthetic measurements with known parameters and seeded noise, in the file format of
:mod:`pamjoint.analysis.identify` (for tests, examples and trying the fits before a rig exists).
Each returns a Measurement and, with ``path``, writes it there too (an existing file
pamjoint did not write is replaced only with ``overwrite``)."""

from __future__ import annotations

import numpy as np

from ..model.joint import Joint, Pulse
from ..validate import check_count, check_number
from .identify import Measurement, free_response

__all__ = [
    "free_swing",
    "pulsed_run",
    "stretch_test",
]


def _finish(m: Measurement, path, overwrite):
    if path is not None:
        m.to_csv(path, overwrite=overwrite)
    return m


def free_swing(
    *,
    joint: Joint | None = None,
    p_nominal: float = 1.5e5,
    duration: float = 8.0,
    theta0: float = 0.2,
    rate: float = 200.0,
    noise_theta: float = np.radians(0.2),
    noise_omega: float | None = None,
    seed: int = 0,
    path=None,
    overwrite: bool = False,
) -> Measurement:
    """An unactuated swing released at rest from theta0, sampled at ``rate`` Hz, with
    Gaussian noise on theta [rad] (and on omega [rad/s] if ``noise_omega`` is given, which
    adds an ``omega_rad_s`` column)."""
    joint = Joint.paper() if joint is None else joint
    duration = check_number("duration", duration, "s")
    rate = check_number("rate", rate, "Hz")
    rng = np.random.default_rng(check_count("seed", seed, 0, 2**63 - 1))
    t = np.arange(0.0, duration, 1.0 / rate)
    th, om = free_response(p_nominal, t, theta0, 0.0, joint=joint)
    cols = {"time_s": t, "theta_rad": th + rng.normal(0.0, noise_theta, t.size)}
    if noise_omega is not None:
        cols["omega_rad_s"] = om + rng.normal(0.0, noise_omega, t.size)
    return _finish(Measurement("free_swing", cols, "<synthetic>"), path, overwrite)


def stretch_test(
    *,
    joint: Joint | None = None,
    pressures=(1e5, 1.5e5, 2e5, 2.5e5, 3e5),
    strains=None,
    noise_force: float = 0.02,
    seed: int = 0,
    path=None,
    overwrite: bool = False,
) -> Measurement:
    """Quasi-static stretch tests: the force of the joint's muscle law at each pressure and
    absolute length L_s (1 + strain), L_s the length below which the muscle is slack (L_0
    for eq. 5), with relative Gaussian noise on the force. Strains default to 12 values
    from 0.02 to 0.25."""
    joint = Joint.paper() if joint is None else joint
    strains = np.linspace(0.02, 0.25, 12) if strains is None else strains
    rng = np.random.default_rng(check_count("seed", seed, 0, 2**63 - 1))
    P, E = np.meshgrid(np.asarray(pressures, float), np.asarray(strains, float))
    L = joint.slack_length * (1.0 + E.ravel())
    F = joint.muscle_force(L, P.ravel())
    F = F * (1.0 + rng.normal(0.0, noise_force, F.size))
    cols = {"length_m": L, "pressure_pa": P.ravel(), "force_n": F}
    return _finish(Measurement("stretch_test", cols, "<synthetic>"), path, overwrite)


def pulsed_run(
    pulse: Pulse,
    *,
    joint: Joint | None = None,
    duration: float = 8.0,
    theta0: float = 0.15,
    rate: float = 200.0,
    noise_theta: float = np.radians(0.2),
    seed: int = 0,
    path=None,
    overwrite: bool = False,
) -> Measurement:
    """A run of the pulsed joint from rest at theta0, sampled at ``rate`` Hz with noise on
    theta; with the activation pressure (noise free) as ``p_activation_pa``."""
    from .simulate import simulate

    joint = Joint.paper() if joint is None else joint
    rng = np.random.default_rng(check_count("seed", seed, 0, 2**63 - 1))
    traj = simulate(pulse, duration, theta0=theta0, joint=joint, sample_rate=rate)
    keep = traj.t < duration
    t = traj.t[keep]
    cols = {
        "time_s": t,
        "theta_rad": traj.theta[keep] + rng.normal(0.0, noise_theta, t.size),
        "p_activation_pa": traj.p_activation[keep],
    }
    return _finish(Measurement("pulsed_run", cols, "<synthetic>"), path, overwrite)
