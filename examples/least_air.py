"""The least air for a wanted swing, robust enough.

200 mm DMSP-10 muscles behind an MHA2 valve on the paper's pendulum should swing 10 degrees
each way (the period left to the muscles' stiffness). Which pulse settings and which pulley
radius do it with the least air, with the return map's multiplier at most 0.83 (a push
dies out by at least 17 % a swing)?
Run it with ``python examples/least_air.py``; it writes ``least_air.png`` and
``least_air.toml`` into the current folder.
"""

import numpy as np

import pamjoint as pj
from pamjoint.analysis.inverse import settings_for
from pamjoint.errors import OutcomeError
from pamjoint.plotting import save_figure

AMPLITUDE = 10.0  # deg
joint = pj.Joint.preset("festo-dmsp-10-200", "festo-mha2")

# 1. The design: free air minimised over (P_N, dP, dt) and three pulley radii
d = pj.design(
    AMPLITUDE,
    None,  # any period
    joint=joint,
    require=["multiplier<=0.83"],
    choices={"radius": [0.012, 0.018, 0.024]},
)
print(d.text())
for c in d.candidates:
    air = c["free_air_nl_min"]  # None: no setting of this radius meets the requirement
    print(f"radius {c['radius'] * 1e3:.0f} mm: " + ("-" if air is None else f"{air:.4f} NL/min"))

# 2. The trade-off behind it: along the settings with the design's swing (the chosen radius,
#    its period held), free air and the multiplier against the pulse width
chosen = joint.replace(**d.changed)
PERIOD = d.cycle.period
widths, air, mult, guess = [], [], [], None
for w in np.geomspace(5e-3, 0.45 * PERIOD, 24):
    try:
        c = settings_for(AMPLITUDE, PERIOD, float(w), joint=chosen, guess=guess)
    except OutcomeError:  # this width cannot give the swing
        continue
    guess = (c.pulse.p_nominal, c.pulse.delta_p)
    widths.append(w * 1e3)
    air.append(c.air["free_air_nl_min"])
    mult.append(c.multiplier)

import matplotlib.pyplot as plt  # noqa: E402

fig, (a1, a2) = plt.subplots(2, 1, sharex=True, figsize=(6.4, 5.6), constrained_layout=True)
a1.loglog(widths, air, "o-", ms=3)
a1.plot(d.pulse.width * 1e3, d.value, "*", ms=12, color="C3", label="the design")
a1.set_ylabel("free air [NL/min]")
a1.legend()
a2.semilogx(widths, mult, "o-", ms=3)
a2.axhline(0.83, color="C3", ls="--", label="required: multiplier <= 0.83")
a2.set_xlabel("pulse width dt [ms]")
a2.set_ylabel("multiplier")
a2.legend()
a1.set_title(f"{AMPLITUDE:g} deg at {PERIOD:.3f} s, radius {chosen.radius * 1e3:.0f} mm")
save_figure(a1, "least_air.png", overwrite=True)
d.joint.to_toml("least_air.toml", comment="least air for 10 deg, multiplier <= 0.83")
print("wrote least_air.png and least_air.toml")
