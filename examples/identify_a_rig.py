"""Identify a rig from its records, then check the model against a pulsed run.

The three records a rig gives (a free swing, a stretch test of one muscle, a pulsed run)
are made here by ``pamjoint.analysis.synthetic`` from a joint whose damping and braid differ from
the paper's; with a real rig, pass your own CSV files instead. Run it with
``python examples/identify_a_rig.py``; it writes ``rig.toml`` and ``rig.png``.
"""

import pamjoint as pj

true_rig = pj.Joint.paper().replace(beta=0.032, thread_length=0.12)
pulse = pj.Pulse(p_nominal=1.5e5, delta_p=0.4e5, width=0.1)

# the records (CSV files, units in the column names; see docs/files.md)
pj.synthetic.free_swing(joint=true_rig, seed=3, path="swing.csv")
pj.synthetic.stretch_test(joint=true_rig, seed=3, path="stretch.csv")
pj.synthetic.pulsed_run(pulse, joint=true_rig, seed=3, path="run.csv")

mus = pj.fit_muscle("stretch.csv")  # thread length b and turns n of the braid
print("muscle:", {k: round(v, 5) for k, v in mus.values.items()})
fit = pj.fit_damping("swing.csv", p_nominal=pulse.p_nominal, joint=mus.joint)
print(f"damping beta = {fit.beta:.5f} (95 % interval {fit.ci95[0]:.5f} .. {fit.ci95[1]:.5f})")

rig = mus.joint.replace(beta=fit.beta)
rig.to_toml("rig.toml", comment="identified from swing.csv and stretch.csv")

cmp = pj.compare("run.csv", pulse, joint=rig)
print(cmp)
cmp.plot(save="rig.png")
cycle = pj.find_limit_cycle(pulse, joint=rig)
print(f"the identified rig's cycle: {cycle.amplitude_deg:.3f} deg, {cycle.period:.4f} s")
