"""Keep the README true: run its examples, write their outputs under them, and fill in the
tables the code computes.

    python tools/readme.py            # rewrite README.md
    python tools/readme.py --check    # exit 1 if README.md differs from what the code gives

Markers in README.md:

- ``<!-- run -->`` before a ```python or ```bash block: the block is executed (python blocks
  one after the other in one namespace; bash blocks line by line, every line a command);
- ``<!-- output -->`` before a ```text block: replaced by what the run block before it
  printed;
- ``<!-- table: NAME -->`` ... ``<!-- /table -->``: replaced by the table NAME of TABLES.

Everything runs in a fresh temporary folder; numbers are printed by the examples
themselves, so the README shows exactly what a user sees.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import re
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
README = ROOT / "README.md"
RESULTS = ROOT / "benchmarks" / "results"

_BLOCK = re.compile(r"(<!-- (run|output) -->\n)```(\w+)\n(.*?)```\n", re.S)
_TABLE = re.compile(r"(<!-- table: ([\w-]+) -->\n)(.*?)(<!-- /table -->)", re.S)


def _run_python(code: str, namespace: dict) -> str:
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        exec(compile(code, "<README>", "exec"), namespace)  # noqa: S102 - the README's own code
    return out.getvalue()


def _run_bash(code: str) -> str:
    out = []
    for line in code.splitlines():
        line = line.strip()
        if not line or line.startswith("#"):
            continue
        res = subprocess.run(
            line, shell=True, capture_output=True, text=True, env={**os.environ, "COLUMNS": "100"}
        )
        if res.returncode not in (0, 1):
            raise RuntimeError(f"README command failed ({res.returncode}): {line}\n{res.stderr}")
        out.append(res.stdout)
    return "".join(out)


def fill(text: str, progress=None) -> str:
    """The README with every run block's output and every table brought up to date
    (``progress`` as :class:`pamjoint.progress.Progress` takes it, in examples run)."""
    from pamjoint.progress import Progress

    namespace: dict = {"__name__": "__readme__"}
    last = ""
    pieces = []
    pos = 0
    blocks = list(_BLOCK.finditer(text))
    runs = sum(m.group(2) == "run" for m in blocks)
    with Progress("README", runs, "examples", progress) as report:
        for m in blocks:
            pieces.append(text[pos : m.start()])
            marker, kind, lang, body = m.group(1), m.group(2), m.group(3), m.group(4)
            if kind == "run":
                last = _run_python(body, namespace) if lang == "python" else _run_bash(body)
                pieces.append(m.group(0))
                report(report.done + 1)
            else:
                pieces.append(f"{marker}```{lang}\n{last.rstrip()}\n```\n")
            pos = m.end()
    pieces.append(text[pos:])
    text = "".join(pieces)

    def table(m):
        return f"{m.group(1)}{TABLES[m.group(2)]()}\n{m.group(4)}"

    return _TABLE.sub(table, text)


# --- tables ---------------------------------------------------------------------------------
def _comparison_rows():
    from pamjoint import report

    return report.paper_results().rows


def _fmt(v):
    if isinstance(v, list):
        return " … ".join(_fmt(x) for x in v)
    if isinstance(v, float):
        return f"{v:.4g}"
    return "–" if v is None else str(v)


def table_paper() -> str:
    """The paper's published numbers beside the computed ones (all claims)."""
    lines = ["| claim | paper | pamjoint | agrees |", "|---|---|---|---|"]
    for r in _comparison_rows():
        verdict = (
            "yes" if r["agrees"] else ("no (expected)" if not r["expected_to_agree"] else "NO")
        )
        unit = "" if r["unit"] in ("1", "") else f" {r['unit']}"
        paper = _fmt(r["paper"]) + (unit if r["paper"] is not None else "")
        lines.append(
            f"| {r['quantity']} ({r['source']}) | {paper} | {_fmt(r['computed'])}{unit} | "
            f"{verdict} |"
        )
    return "\n".join(lines)


def _result(name):
    path = RESULTS / f"{name}.json"
    return json.loads(path.read_text()) if path.exists() else None


def _spread(runs) -> str:
    """A compile time's runs as the table adds them to the median (they differ by seconds
    from run to run: the range is what another run may give)."""
    return f"; {min(runs):.0f}-{max(runs):.0f} s in {len(runs)} runs" if runs else ""


def table_timings() -> str:
    """What a user waits for, from the benchmarks' saved results (run them with --save)."""
    lines = [
        "| what | first run (empty cache) | later runs | scipy reference | ratio |",
        "|---|---|---|---|---|",
    ]
    comp, ahead = _result("compile"), _result("compile_ahead")
    if comp:
        first, cold, warm, entries = comp["first"], comp["cold"], comp["warm"], comp["entries"]
        lines.append(f"| import pamjoint | {first['import']:.1f} s | {warm['import']:.1f} s | | |")
        rep = _result("reproduce")
        if rep:
            step = rep["longest"].split(" -> ")[0]
            lines.append(
                "| `pamjoint reproduce`, the quick start's main job "
                f"| {rep['median']:.0f} s{_spread(rep['runs'])} (its longest step, the {step}: "
                f"{rep['steps'][rep['longest']]:.0f} s of it, "
                f"{rep['later_steps'][rep['longest']]:.1f} s in later runs) "
                f"| {rep['later']:.0f} s | | |"
            )
        rows = {
            "limit cycle": ("first limit cycle of a process", f"{warm['limit cycle']:.2f} s"),
            "simulate": ("first simulation of a process (`pj.simulate`, no cycle before it)", ""),
            "gait of Garcia's walker": ("first gait of Garcia's walker in a process", ""),
            "gait of the pneumatic walker": ("first gait of the pneumatic walker in a process", ""),
            "gait of the kneed walker": ("first gait of the kneed walker in a process", ""),
        }
        for name, (what, later) in rows.items():
            e = entries.get(name)
            if e is None:
                continue
            spread = _spread(e.get("runs"))
            lines.append(
                f"| {what} | {e['first_answer']:.1f} s (compiling its kernels in the "
                f"background: {e['seconds']:.0f} s{spread}) | {later} | | |"
            )
        if ahead:
            lines.append(
                "| `pamjoint compile`: every plant's kernels compiled ahead into the cache "
                f"| {ahead['median']['total']:.0f} s{_spread(ahead['runs'])} | "
                f"{ahead['loaded']:.1f} s (loaded) | | |"
            )
        alone = comp.get("submodels_alone")
        if alone:
            lines.append(
                f"| a submodel module's functions compiled alone: {', '.join(alone)} | "
                + ", ".join(f"{v:.1f} s" for v in alone.values())
                + " (parts of the joint's kernel set: a joint with other submodels compiles "
                "nothing more) | | | |"
            )
        main = ["limit cycle", "simulate with a push", "dead-beat control", "atlas 10 x 10"]
        main += ["gait of Garcia's walker", "gait of the pneumatic walker"]
        lines.append(
            f"| of the run above: its import, {', '.join(main)} (without its other steps) | "
            f"{first['import'] + sum(first[k] for k in main):.0f} s | "
            f"{warm['import'] + sum(warm[k] for k in main):.1f} s | | |"
        )
        steps = [k for k in first if k not in ("import", "total")]
        lines.insert(
            -1,
            f"| in one process: import, then {', '.join(steps)} | {first['total']:.0f} s "
            f"(compiling in the process instead: {cold['total']:.0f} s) | "
            f"{warm['total']:.1f} s | | |",
        )
    cyc = _result("cycle")
    atl = _result("atlas")
    if cyc:
        lines.append(
            f"| one limit cycle, kernels loaded | | {cyc['cold_ms']:.2f} ms "
            f"| {cyc['reference_ms']:.0f} ms | {cyc['ratio']:.0f}x |"
        )
    if atl:
        lines.append(
            f"| 100 x 100 atlas, paper window, 2 threads | | {atl['paper_wall_s']:.2f} s "
            f"({atl['paper_us_per_point']:.0f} us per point) | "
            f"{atl['reference_ms_per_point']:.0f} ms per point | {atl['ratio']:.0f}x |"
        )
        nc = atl["wide_statuses"].get("not-converged", 0)
        lines.append(
            f"| 4 x 100 x 100 atlas, wide domain | | {atl['wide_wall_s']:.2f} s "
            f"({atl['wide_over_paper']:.1f}x the paper window per point; "
            f"{nc} of {sum(atl['wide_statuses'].values())} points not-converged) | | |"
        )
        if "pneumatics_wall_s" in atl:
            lines.append(
                f"| 100 x 100 atlas, ISO 6358 valve + geometric volume | | "
                f"{atl['pneumatics_wall_s']:.2f} s ({atl['pneumatics_over_paper']:.1f}x the "
                f"paper model) | | |"
            )
    env = _result("envelope")
    if env:
        lines.append(
            f"| the envelope's boundary curves, wide domain, dt = 0.1 s (1 thread) | | "
            f"{env['envelope_s']:.2f} s (the 100 x 100 atlas over it: {env['atlas_s']:.2f} s) "
            f"| | |"
        )
        ratio = env["reference_s"] / env["branch_s"]
        lines.append(
            f"| a branch along dP with its special points | | {env['branch_s']:.2f} s | "
            f"{env['reference_s']:.1f} s (pointwise) | {ratio:.0f}x |"
        )
    wal = _result("walker")
    if wal:
        for name, label in (
            ("simplest", "Garcia's walker"),
            ("pneumatic", "the pneumatic walker"),
            ("kneed", "the kneed walker (passive)"),
            ("kneed-phasic", "the kneed walker (the phasic hip)"),
        ):
            r = wal.get(name)
            if r is None:
                continue
            lines.append(
                f"| one gait of {label}, kernels loaded | | {r['warm_ms']:.2f} ms | "
                f"{r['reference_ms']:.0f} ms | {r['ratio']:.0f}x |"
            )
            atlas = r.get("atlas_point_ms")
            if atlas is not None:
                lines.append(f"| a gait atlas of {label}: a point | | {atlas:.1f} ms | | |")
    exp = _result("explorer")
    if exp:
        cold, warm = exp["sessions"]["empty cache"], exp["sessions"]["warm cache"]
        lines.append(
            f"| `pamjoint explore`: its warm-up (the pages' kernels loaded, or compiled) | "
            f"{cold['ready_s']:.0f} s | {warm['ready_s']:.1f} s | | |"
        )

        def updates(r):
            times = [r["first_ms"], *r["later_ms"]]
            return f"{r['first_ms']:.0f}, {statistics.median(times):.0f}, {max(times):.0f} ms"

        lines.append(
            f"| an explorer update in chromium after it: first, median, longest of "
            f"{1 + len(warm['later_ms'])} | {updates(cold)} | {updates(warm)} | | |"
        )
    des = _result("design")
    if des:
        asked = des["questions_s"]
        least, passage = asked["least air"], asked["with a mean first passage"]
        question = "`pamjoint design`, the README's least-air question"
        lines.append(f"| {question} | | {least:.0f} s | | |")
        lines.append(
            f"| ... with a mean first passage required (a chain of 600 cells x 9 nodes: "
            f"{des['chain_s']:.1f} s, {des['exact_chain_s']:.1f} s with every image "
            f"computed; a screen of {des['screen_bins']} cells first, "
            f"{des['screen_chain_s']:.1f} s, kept far from the bound) | | {passage:.0f} s | | |"
        )
    mem = _result("memory")
    if mem:
        for k, v in mem.items():
            if k not in ("machine", "date", "kernel_stamp"):
                lines.append(f"| {k}: peak resident memory | | {v:.0f} MB | | |")
    runs = [r for r in (comp, ahead, cyc, atl, env, wal, exp, des, mem) if r]
    machines = sorted({r["machine"] for r in runs})
    dates = sorted({r["date"] for r in runs})
    stamps = sorted({r.get("kernel_stamp", "?")[:12] for r in runs})
    runs_each = len(next(iter(comp["entries"].values())).get("runs", [0])) if comp else 1
    repeats = f" (each first call alone: the median of {runs_each} runs)" if runs_each > 1 else ""
    lines.append("")
    lines.append(
        f"Measured on {', '.join(machines)}, {dates[0]}"
        + (f" to {dates[-1]}" if len(dates) > 1 else "")
        + f", kernels {', '.join(stamps)} (the stamp of their sources; a test fails when the "
        "kernels change until they are measured again); wall times, a first run in a fresh "
        f"process with an empty numba cache{repeats}, where the first calls run the kernels "
        "as Python while a background process compiles them (`PAMJOINT_BACKGROUND_COMPILE=0` "
        "compiles in the call instead, and waits); `python benchmarks/bench_*.py --save`."
    )
    return "\n".join(lines)


def table_pneumatics() -> str:
    """The paper's point under each model beyond the paper's, one change at a time."""
    from pamjoint.analysis import pneumatics

    lines = [
        "| model | 10-90 % rise | Θ_F | T_F | multiplier | air per cycle | free air "
        "| pneumatic power | Q / pneumatic |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in pneumatics.model_study():
        c = r["change"]
        lines.append(
            f"| {r['model']} | {1e3 * r['rise_time_s']:.1f} ms "
            f"| {r['amplitude_deg']:.3f}° ({100 * c['amplitude_deg']:+.1f} %) "
            f"| {r['period_s']:.4f} s ({100 * c['period_s']:+.2f} %) "
            f"| {r['multiplier']:.4f} ({100 * c['multiplier']:+.1f} %) "
            f"| {r['air_mg_per_cycle']:.2f} mg ({100 * c['air_mg_per_cycle']:+.1f} %) "
            f"| {r['free_air_nl_min']:.3f} NL/min | {r['pneumatic_power_mW']:.0f} mW "
            f"| {100 * r['efficiency']:.1f} % |"
        )
    return "\n".join(lines)


def table_muscle_laws() -> str:
    """Each data-sheet muscle on the paper's pendulum under each law."""
    from pamjoint.analysis import pneumatics

    lines = [
        "| muscle | law | miss of the curves (RMS) | status | Θ_F | T_F | multiplier "
        "| air per cycle |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in pneumatics.muscle_law_study():
        figures = (
            f"{r['amplitude_deg']:.3f}° | {r['period_s']:.4f} s | {r['multiplier']:.4f} "
            f"| {r['air_mg_per_cycle']:.2f} mg"
            if r["amplitude_deg"] == r["amplitude_deg"]
            else "– | – | – | –"
        )
        lines.append(
            f"| `{r['muscle']}` | {r['law']} | {100 * r['rms_share']:.2g} % | {r['status']} "
            f"| {figures} |"
        )
    return "\n".join(lines)


def table_presets() -> str:
    """The presets of real parts with their sources."""
    from pamjoint import Joint
    from pamjoint.analysis import pneumatics
    from pamjoint.model import presets

    lines = ["| preset | part | from | 10-90 % rise on the paper's joint |", "|---|---|---|---|"]
    for name, p in presets.PRESETS.items():
        rise = pneumatics.rise_time(Joint.preset(name))
        lines.append(f"| `{name}` | {p.description} | {p.source} | {1e3 * rise:.1f} ms |")
    return "\n".join(lines)


def table_walking() -> str:
    """The passive walkers on slopes beside the pneumatic walker on level ground."""
    import math

    from pamjoint.analysis.gait import find_gait
    from pamjoint.model.walkers import KneedWalker, PneumaticWalker, SimplestWalker

    ell, g = PneumaticWalker().leg_length, PneumaticWalker().gravity
    lines = [
        "| walker | slope | speed | step length | step time | largest \\|multiplier\\| "
        "| cost of transport | free air |",
        "|---|---|---|---|---|---|---|---|",
    ]
    simplest = find_gait(SimplestWalker(0.009))
    rate = math.sqrt(g / ell)
    lines.append(
        f"| simplest walker (Garcia), legs of {ell:g} m | 0.009 rad | "
        f"{simplest.speed * math.sqrt(g * ell):.3f} m/s | {simplest.step_length * ell:.3f} m | "
        f"{simplest.step_period / rate:.3f} s | {simplest.multiplier_modulus:.3f} | "
        f"{simplest.cost_of_transport:.4f} | – |"
    )
    for slope in (0.0, 0.02):
        gait = find_gait(PneumaticWalker(slope=slope))
        p = gait.pulse
        lines.append(
            f"| pneumatic walker (P_N {p.p_nominal / 1e5:g} bar, dP {p.delta_p / 1e5:g} bar, "
            f"dt {p.width:g} s) | {slope:g} rad | {gait.speed:.3f} m/s | "
            f"{gait.step_length:.3f} m | {gait.step_period:.3f} s | "
            f"{gait.multiplier_modulus:.3f} | "
            f"{gait.cost_of_transport:.4f} | {gait.air['free_air_nl_min']:.2f} NL/min |"
        )
    for walker in (KneedWalker.passive(), KneedWalker()):
        gait = find_gait(walker)
        p = gait.pulse
        what = (
            "kneed walker, passive (Hsu Chen's set)"
            if p is None
            else f"kneed walker (P_N {p.p_nominal / 1e5:g} bar, dP {p.delta_p / 1e5:g} bar, "
            f"dt {p.width:g} s)"
        )
        air = "–" if p is None else f"{gait.air['free_air_nl_min']:.2f} NL/min"
        lines.append(
            f"| {what} | {walker.slope:g} rad | {gait.speed:.3f} m/s | "
            f"{gait.step_length:.3f} m | {gait.step_period:.3f} s | "
            f"{gait.multiplier_modulus:.3f} | {gait.cost_of_transport:.4f} | {air} |"
        )
    return "\n".join(lines)


# Collins, Ruina, Tedrake and Wisse, Science 307 (2005): specific costs of transport
COLLINS = {"Delft biped": (0.08, 5.3), "Cornell biped": (0.055, 0.2), "human": (0.05, 0.2)}


def table_kneed_costs() -> str:
    """The kneed walker's costs of transport beside the published ones."""
    from pamjoint.analysis.gait import find_gait
    from pamjoint.model.walkers import KneedWalker

    gait = find_gait(KneedWalker())
    lines = [
        "| walker | mechanical cost of transport | supply (energetic) cost of transport |",
        "|---|---|---|",
        f"| pamjoint: `KneedWalker()`, level ground | {gait.cost_of_transport:.3f} | "
        f"{gait.supply_cost_of_transport:.2f} (the air's exergy) |",
    ]
    lines += [
        f"| {name} (Collins et al. 2005) | {m:g} | {e:g} |" for name, (m, e) in COLLINS.items()
    ]
    return "\n".join(lines)


def table_robustness() -> str:
    """Boundaries, special points and the largest push, computed."""
    import pamjoint as pj
    from pamjoint.analysis.gait import find_gait
    from pamjoint.model.walkers import PneumaticWalker, SimplestWalker

    paper = pj.Pulse(1.5e5, 0.4e5, 0.1)
    b = pj.continuation(pj.Pulse(1e5, 0.4e5, 0.1), "delta_p", 2.5e5)
    sp = {p.kind: p.value for p in b.special_points}
    push = pj.largest_push(paper)
    cyc = push.cycle
    simplest = pj.continuation(find_gait(SimplestWalker(0.009)), "slope", 0.0175)
    uphill = pj.continuation(find_gait(PneumaticWalker()), "slope", -0.006, max_points=300)
    fold = uphill.points_of("fold")[0].value
    pd = simplest.points_of("period-doubling")[0].value
    noise = 1e5
    mfpt = pj.mean_first_passage(cyc, noise)
    rows = [
        ("slack onset at P_N = 1 bar, dt = 0.1 s", f"dP = {sp['grazing'] / 1e3:.3f} kPa"),
        ("run-away (braid's limit) there", f"dP = {sp['run-away'] / 1e3:.3f} kPa"),
        (
            "largest push survived at the paper's point",
            f"{push.delta_omega:.2f} rad/s (the rate there: {push.stopping_push:.3f} rad/s)",
        ),
        ("cycles to recover from it (to 1e-6 rad)", f"{push.cycles_to_recover}"),
        ("a larger push ends", push.fate_beyond),
        ("gait sensitivity norm (pulse-width error)", f"{pj.gait_sensitivity_norm(cyc):.3f}"),
        (
            f"mean first passage, dP noise of {noise / 1e3:g} kPa",
            pj.analysis.robustness.passage_text(mfpt, "cycles"),
        ),
        ("simplest walker: period doubling", f"slope {pd:.6f} rad"),
        ("pneumatic walker uphill: fold (no gait beyond)", f"slope {fold:.6f} rad"),
    ]
    lines = ["| what | computed |", "|---|---|"]
    lines += [f"| {a} | {b} |" for a, b in rows]
    return "\n".join(lines)


def _firmware_on(res) -> str:
    rt = res["rows"][0].get("runtime") if res["rows"] else None
    return f", the firmware on {rt['name']} {rt['version']}" if rt else ""


def table_rig() -> str:
    """The rig simulator at a range of link latencies (benchmarks/bench_rig.py --save)."""
    res = _result("rig")
    if not res:
        return "(run `python benchmarks/bench_rig.py --save`)"
    lines = [
        "| latency each way (+- 5 ms) | steady error | cycles to recover a 0.28 rad/s push "
        "| peaks missed | lines rejected | widths out of range | holds the cycle |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in res["rows"]:
        lines.append(
            f"| {1e3 * r['latency_s']:.0f} ms | {r['steady_error_deg']:.3f}° | "
            f"{'never' if r['cycles_to_recover'] is None else r['cycles_to_recover']} | "
            f"{r['peaks_missed']} | {r['rejected_lines']} | "
            f"{r['widths_out_of_range']} | {'yes' if r['holds'] else 'no'} |"
        )
    in_time = [r["latency_s"] for r in res["rows"] if r["stale_widths"] <= 2]
    late = [r["latency_s"] for r in res["rows"] if r["stale_widths"] > 2]
    lines.append("")
    holds_to = None
    for r in res["rows"]:  # the latencies from the smallest up, while every one holds
        if not r["holds"]:
            break
        holds_to = r["latency_s"]
    if holds_to is not None:
        lines.append(
            f"The cycle is held (within 0.05° once settled, a push corrected within two "
            f"cycles) at every latency up to {1e3 * holds_to:.0f} ms each way."
        )
    if in_time and late:
        lines.append(
            f"The host's answers reach the device before the next pulse up to "
            f"{1e3 * max(in_time):.0f} ms each way; at {1e3 * min(late):.0f} ms they come after "
            f"the next peak, are rejected, and the loop runs open. Runs of "
            f"{res['duration_s']:g} s in real time on {res['machine']}{_firmware_on(res)}."
        )
    return "\n".join(lines)


TABLES = {
    "rig": table_rig,
    "robustness": table_robustness,
    "walking": table_walking,
    "kneed-costs": table_kneed_costs,
    "paper": table_paper,
    "timings": table_timings,
    "pneumatics": table_pneumatics,
    "presets": table_presets,
    "muscle-laws": table_muscle_laws,
}


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    check = "--check" in argv
    text = README.read_text()
    with tempfile.TemporaryDirectory() as tmp:
        cwd = os.getcwd()
        os.chdir(tmp)
        try:
            new = fill(text, progress=True)
        finally:
            os.chdir(cwd)
    if check:
        if new != text:
            import difflib

            sys.stdout.writelines(
                difflib.unified_diff(
                    text.splitlines(True), new.splitlines(True), "README.md", "generated"
                )
            )
            return 1
        return 0
    README.write_text(new)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
