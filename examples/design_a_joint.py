"""Design a joint for a wanted swing.

A leg that should swing 12 degrees each way with a period of 0.8 s: which pulley radius
and which pressure settings give that swing, how much air it costs, and how fast the
swing recovers from a push. Run it with ``python examples/design_a_joint.py``; it writes
``design.png`` and ``design.toml`` into the current folder.
"""

import numpy as np

import pamjoint as pj

WANTED_AMPLITUDE = 12.0  # deg
WANTED_PERIOD = 0.8  # s
WIDTH = 0.1  # s, the valve's pulse width

# 1. Which pulley radius? Map the swing over the pressures for three radii and keep the
#    radius whose map holds the wanted swing with the lowest power.
ds = pj.atlas(
    np.linspace(1e5, 3e5, 21),
    np.linspace(2e4, 1.2e5, 21),
    WIDTH,
    axes={"radius": [0.02, 0.025, 0.03]},
)
print(pj.atlas_summary(ds)["status_counts"])

best = None
for radius in ds.radius.values:
    joint = pj.Joint.paper().replace(radius=float(radius))
    try:
        cyc = pj.settings_for(WANTED_AMPLITUDE, WANTED_PERIOD, WIDTH, joint=joint)
    except pj.errors.Unreachable as exc:
        print(f"r = {radius * 1e3:.0f} mm: out of reach ({exc})")
        continue
    print(
        f"r = {radius * 1e3:.0f} mm: P_N = {cyc.pulse.p_nominal / 1e5:.3f} bar, "
        f"dP = {cyc.pulse.delta_p / 1e5:.3f} bar, Q = {cyc.power_mW:.2f} mW, "
        f"multiplier {cyc.multiplier:.3f}, {cyc.air['air_mg_per_cycle']:.2f} mg air per cycle"
    )
    if cyc.status == "ok" and (best is None or cyc.power_mW < best[1].power_mW):
        best = (joint, cyc)

joint, cyc = best
print(f"chosen: radius {joint.radius * 1e3:.0f} mm")
print(cyc)

# 2. Keep it there with dead-beat feedback on the pulse width, and look at a push.
ctl = pj.PulseWidthController.deadbeat(cyc.pulse, joint=joint)
run = pj.simulate(
    cyc.pulse,
    8.0,
    theta0=cyc.amplitude_rad,
    p0=cyc.p_activation,
    joint=joint,
    controller=ctl,
    disturbances=[pj.Impulse(time=3.0, delta_omega=0.3)],
)
after = np.degrees(run.peaks[run.trigger_times > 3.0])
print("peaks after the push [deg]:", np.round(after[:4], 3))
run.plot(save="design.png")
joint.to_toml("design.toml", comment=f"designed for {WANTED_AMPLITUDE} deg, {WANTED_PERIOD} s")
