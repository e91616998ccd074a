"""The dead-beat controller through the rig simulator at a range of link latencies: the
steady error and the cycles to recover from a push like Fig. 4(b), in real time.

    python benchmarks/bench_rig.py [--save] [--duration 30]

1 kHz sampling, gyro noise 0.01 rad/s, 5 ms valve dead time, jitter 5 ms each way, a
push of 0.28 rad/s 10 s before the end; the host answers each peak with the next pulse's
width, so the answer must arrive within about a period (T_F = 0.80 s at the paper's
point, a round trip of twice the latency). The session starts once the host has every
setting confirmed (about ten round trips: 9 s at 450 ms each way), so the push comes late
enough for the steady error to be measured over several settled cycles before it.
"""

import sys

from _common import save

import pamjoint as pj
from pamjoint.rig import simulate_session

LATENCIES = (0.016, 0.05, 0.1, 0.2, 0.3, 0.38, 0.45)


def main():
    duration = (
        float(sys.argv[sys.argv.index("--duration") + 1]) if "--duration" in sys.argv else 30.0
    )
    rows = []
    for lat in LATENCIES:
        out = simulate_session(
            pj.Pulse(1.5e5, 0.4e5, 0.1), duration=duration, latency=lat, jitter=0.005,
            push=0.28, push_time=duration - 10.0,
        )  # fmt: skip
        out.pop("session")
        holds = out["steady_error_deg"] < 0.05 and (out["cycles_to_recover"] or 99) <= 2
        rows.append({"latency_s": lat, **out, "holds": bool(holds)})
        print(
            f"latency {1e3 * lat:5.0f} ms: steady error {out['steady_error_deg']:.4f} deg, "
            f"recovered in {out['cycles_to_recover']} cycles, {out['stale_widths']} pulses "
            f"without an answer in time, missed {out['peaks_missed']}, rejected "
            f"{out['rejected_lines']}: {'holds' if holds else 'does NOT hold'}"
        )
    if "--save" in sys.argv:
        save("rig", {"rows": rows, "duration_s": duration})


if __name__ == "__main__":
    main()
