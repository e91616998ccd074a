"""Map the joint's limit cycles, then move the swing with a scheduled controller.

The atlas over the pressure settings (the paper's Fig. 2), the settings for two swings,
and a gain-scheduled pulse-width controller that takes the joint from the first swing to
the second. Run it with ``python examples/map_and_control.py``; it writes ``map.png`` and
``control.png``.
"""

import numpy as np

import pamjoint as pj

ds = pj.atlas(np.linspace(1e5, 3e5, 41), np.linspace(2e4, 1e5, 41), 0.1)
summary = pj.atlas_summary(ds)
print(summary["status_counts"])
pj.plotting.save_figure(pj.plotting.plot_atlas(ds), "map.png")

small = pj.settings_for(9.0, 0.78, 0.1)
large = pj.settings_for(12.0, 0.78, 0.1)
for name, cyc in (("small", small), ("large", large)):
    p = cyc.pulse
    print(
        f"{name}: P_N = {p.p_nominal:.0f} Pa, dP = {p.delta_p:.0f} Pa -> "
        f"{cyc.amplitude_deg:.3f} deg, {cyc.power_mW:.2f} mW"
    )

# the map is the schedule: gain and target peak come from the atlas at the settings
ctl = pj.ScheduledPulseWidthController(ds, small.pulse.p_nominal, small.pulse.delta_p)
print(ctl)
run = pj.simulate(
    small.pulse, 6.0, theta0=small.amplitude_rad, p0=small.p_activation, controller=ctl
)
# new supply pressures: the controller follows
ctl.retarget(large.pulse.p_nominal, large.pulse.delta_p)
more = pj.simulate(large.pulse, 6.0, theta0=run.peaks[-1], p0=small.p_activation, controller=ctl)
print("peaks after retargeting [deg]:", np.round(np.degrees(more.peaks[:6]), 3))
more.plot(save="control.png")
