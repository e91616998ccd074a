"""How far can the joint be pushed: where its cycles end, and what push they survive.

Follow the cycle at P_N = 100 kPa as the pulse's pressure rise grows, until a muscle goes
slack and the swing finally reaches the braid's limit; trace those boundaries over the
whole pressure plane; then push the paper's cycle as hard as it survives, and run it on
the simulated rig with the dead-beat controller. Run it with
``python examples/how_far_it_goes.py``; it writes ``branch.png``, ``envelope.png``,
``basin.png`` and ``rig.csv`` into the current folder (the rig runs 12 s in real time).
"""

import math

import pamjoint as pj
from pamjoint.rig import simulate_session

# 1. One branch of cycles along dP, with its special points located.
branch = pj.continuation(pj.Pulse(1e5, 0.4e5, 0.1), "delta_p", 2.5e5)
print(branch)
for p in branch.special_points:
    print(f"  {p.kind:10s} at dP = {p.value / 1e3:.4f} kPa: {p.meaning}")
branch.plot(save="branch.png", overwrite=True)

# 2. The same boundaries as curves over the (dP, P_N) plane.
env = pj.envelope(0.1)
print(f"slack onset at P_N = 200 kPa: dP = {env.delta_p_at('grazing', 2e5) / 1e3:.3f} kPa")
env.plot(save="envelope.png", overwrite=True)

# 3. The paper's cycle: the largest push it survives, and its basin.
paper = pj.find_limit_cycle(pj.Pulse(1.5e5, 0.4e5, 0.1))
push = pj.largest_push(paper)
print(
    f"largest push {push.delta_omega:.2f} rad/s (the rate there is {push.stopping_push:.2f} "
    f"rad/s), back on the cycle in {push.cycles_to_recover} cycles; a larger one ends "
    f"{push.fate_beyond}"
)
basin = pj.basin(paper, n=24)
pj.plotting.plot_basin(basin, save="basin.png", overwrite=True)

# 4. The same cycle on a simulated rig over a serial link: per-cycle dead-beat control.
out = simulate_session(
    paper.pulse, controller="deadbeat", duration=12.0, log="rig.csv", push=0.28,
    push_time=6.0,
)  # fmt: skip
print(
    f"rig: steady error {out['steady_error_deg']:.3f} deg, push recovered in "
    f"{out['cycles_to_recover']} cycles, {out['peaks_missed']} peaks missed, "
    f"Theta_F {out['theta_f_deg']:.3f} deg ({math.radians(out['theta_f_deg']):.4f} rad)"
)
