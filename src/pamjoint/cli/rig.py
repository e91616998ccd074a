"""A real rig: serve it, simulate it, write its firmware."""

from __future__ import annotations

import math

import click

from ..model.joint import Pulse
from ._base import (
    FREQUENCY,
    RATE,
    TIME,
    echo_json,
    joint_options,
    json_option,
    load_joint,
    main,
    overwrite_option,
    pulse_options,
    say_written,
    text_table,
)


@main.group("rig", short_help="A real rig: run a session, simulate one, get the firmware.")
def rig():
    """Per-cycle control of a rig over a serial link (docs/rig.md)."""


def _rig_controller_option(f):
    from ..analysis.control import CONTROLLERS

    return click.option(
        "--controller",
        type=click.Choice(list(CONTROLLERS)),
        default="deadbeat",
        show_default=True,
        help="The width law for each pulse (pamjoint.analysis.control).",
    )(f)


def _rig_logs(f):
    f = click.option(
        "--log",
        default=None,
        metavar="FILE.csv",
        help="Write the samples to this measurement CSV (the format `pamjoint compare` reads).",
    )(f)
    return click.option(
        "--cycles-log",
        default=None,
        metavar="FILE.csv",
        help="Write one row per cycle (peak, widths fired and sent) to this CSV.",
    )(f)


def _live(quiet):
    if quiet:
        return None

    def show(r):
        sat = " saturated" if r.saturated else ""
        click.echo(
            f"cycle {r.seq:5d}  t {r.time_s:9.3f} s  peak {math.degrees(r.peak_rad):8.4f} deg  "
            f"width {1e3 * r.width_fired_s:6.1f} ms -> {1e3 * r.next_width_s:6.1f} ms{sat}",
            err=True,
        )

    return show


def _check_logs(log, cycles_log, overwrite):
    from ..outputs import check_output

    for path, opt in ((log, "--log"), (cycles_log, "--cycles-log")):
        if path:
            check_output(path, "measurement", overwrite=overwrite, option=opt)


@rig.command("run", short_help="Serve a rig on a serial port, one width per swing.")
@pulse_options
@click.option("--port", required=True, help="The device's serial port, e.g. /dev/ttyACM0.")
@click.option("--duration", type=TIME, default=3600.0, show_default=True, help="Run length [s].")
@click.option(
    "--dead-time", type=TIME, default=0.005, show_default=True, help="Valve dead time [s]."
)
@click.option(
    "--reply-timeout", type=TIME, default=1.0, show_default=True,
    help="How long a command waits for the device's answer before it is sent again [s].",
)  # fmt: skip
@_rig_controller_option
@_rig_logs
@click.option("--quiet", "-q", is_flag=True, help="No live status.")
@overwrite_option
@joint_options
@json_option
def rig_run(
    p_nominal, delta_p, width, port, duration, dead_time, reply_timeout, controller, log,
    cycles_log, quiet, overwrite, params_file, sets, as_json,
):  # fmt: skip
    """Configure the device, start it, and answer each peak with the next pulse's width;
    Ctrl-C stops it cleanly (the valve is closed first)."""
    from ..analysis.control import controller_for
    from ..analysis.limit_cycle import find_limit_cycle
    from ..rig import RigSession
    from ..rig.host import check_duration, check_settings

    check_settings(dead_time=dead_time, reply_timeout=reply_timeout)  # before any work
    check_duration(duration)
    joint = load_joint(params_file, sets)
    _check_logs(log, cycles_log, overwrite)
    cyc = find_limit_cycle(Pulse(p_nominal, delta_p, width), joint=joint)
    ctl = controller_for(controller, cyc, joint=joint)
    session = RigSession(
        port, cyc, ctl, log=log, cycles_log=cycles_log, status=_live(quiet),
        dead_time=dead_time, overwrite=overwrite, reply_timeout=reply_timeout,
    )  # fmt: skip
    with session:
        session.configure()
        session.start()
        records = session.run(duration)
    d = {"cycles": len(records), "rejected_lines": session.rejected, "errors": session.errors}
    if as_json:
        echo_json(d)
    else:
        rows = [
            ("cycles served", d["cycles"], ""),
            ("lines the host rejected", d["rejected_lines"], ""),
            ("device errors", ", ".join(map(str, d["errors"])) or "none", ""),
        ]
        click.echo(text_table(rows))


@rig.command("simulate", short_help="The host and the firmware against a simulated rig.")
@pulse_options
@_rig_controller_option
@click.option(
    "--sample-rate",
    type=FREQUENCY,
    default=1000.0,
    show_default=True,
    help="The device's sampling rate [Hz], e.g. 1kHz.",
)
@click.option(
    "--gyro-noise",
    type=RATE,
    default=0.01,
    show_default=True,
    help="Standard deviation of the rate sensor's noise [rad/s], e.g. 0.5deg/s.",
)
@click.option(
    "--dead-time", type=TIME, default=0.005, show_default=True, help="Valve dead time [s]."
)
@click.option(
    "--latency", type=TIME, default=0.016, show_default=True, help="Link latency each way [s]."
)
@click.option(
    "--jitter", type=TIME, default=0.005, show_default=True, help="Latency jitter each way [s]."
)
@click.option(
    "--drop", type=click.FloatRange(0, 1), default=0.0, help="Share of lines lost (0 to 1)."
)
@click.option(
    "--corrupt", type=click.FloatRange(0, 1), default=0.0, help="Share of lines damaged (0 to 1)."
)
@click.option("--push", type=RATE, default=0.0, help="A push [rad/s] at --push-time.")
@click.option("--push-time", type=TIME, default=None, help="When [s]; half-way by default.")
@click.option(
    "--duration", type=TIME, default=30.0, show_default=True,
    help="The rig's time [s], run in real time (longer where the simulator falls behind).",
)  # fmt: skip
@click.option(
    "--seed",
    type=click.IntRange(0, 2**63 - 1),
    default=0,
    show_default=True,
    help="Seed of the sensor noise and the link's faults (the same seed, the same run).",
)
@click.option(
    "--runtime",
    type=click.Choice(["micropython", "cpython"]),
    default=None,
    help="The firmware's interpreter: MicroPython's unix port (the board's; the default "
    "where it is installed) or CPython.",
)
@_rig_logs
@click.option("--quiet", "-q", is_flag=True, help="No live status.")
@overwrite_option
@joint_options
@json_option
def rig_simulate(
    p_nominal, delta_p, width, controller, sample_rate, gyro_noise, dead_time, latency, jitter,
    drop, corrupt, push, push_time, duration, seed, runtime, log, cycles_log, quiet, overwrite,
    params_file, sets, as_json,
):  # fmt: skip
    """Run the host session and the device firmware (on MicroPython or CPython) against
    the joint model over a pseudo-terminal, in real time, and report how well the cycle
    is held."""
    from ..rig import simulate_session
    from ..rig.runtime import check_runtime
    from ..rig.simulator import BEHIND_S

    joint = load_joint(params_file, sets)
    _check_logs(log, cycles_log, overwrite)
    runtime = check_runtime(runtime)
    out = simulate_session(
        Pulse(p_nominal, delta_p, width), controller=controller, duration=duration,
        joint=joint, log=log, cycles_log=cycles_log, status=_live(quiet or as_json),
        overwrite=overwrite,
        sample_rate=sample_rate, gyro_noise=gyro_noise, dead_time=dead_time,
        latency=latency, jitter=jitter, drop=drop, corrupt=corrupt, push=push,
        push_time=0.5 * duration if push_time is None else push_time, seed=seed,
        runtime=runtime,
    )  # fmt: skip
    out.pop("session")
    if out["behind_real_time_s"] > BEHIND_S:
        click.echo(
            f"pamjoint: warning: the run fell behind real time by up to "
            f"{out['behind_real_time_s']:.3g} s (simulated over real time "
            f"{out['real_time_ratio']:.3g}): the link was slower than --latency says",
            err=True,
        )
    if as_json:
        echo_json(out)
    else:
        click.echo(_rig_report_text(out))


def _rig_report_text(r) -> str:
    """The simulator's report in words, with units."""
    steady = r["steady_error_deg"]
    if r["push_time"] is None:
        recover = "no push"
    elif r["cycles_to_recover"] is None:
        recover = "never (within the run)"
    else:
        recover = f"{r['cycles_to_recover']} cycles after the push at {r['push_time']:.3g} s"
    rt = r["runtime"]
    rows = [
        ("firmware runtime", f"{rt['name']} {rt['version']}", ""),
        ("the model's cycle Theta_F", r["theta_f_deg"], "deg"),
        (
            "steady error of the peaks",
            "not settled in the run" if not math.isfinite(steady) else f"{steady:.3g}",
            "" if not math.isfinite(steady) else "deg",
        ),
        ("back within 0.05 deg", recover, ""),
        ("peaks", r["peaks"], ""),
        ("peaks the firmware missed", r["peaks_missed"], ""),
        ("pulses at the nominal width (no answer in time)", r["stale_widths"], ""),
        ("pulses longer than T_F/2", r["widths_out_of_range"], ""),
        ("pulses cut by the firmware's bound", r["cut_pulses"], ""),
        ("lines the firmware rejected", r["rejected_lines"], ""),
        ("lines lost / damaged on the link", f"{r['lines_dropped']} / {r['lines_corrupted']}", ""),
        ("behind real time, at most", f"{r['behind_real_time_s']:.3g}", "s"),
        ("status", r["status"], ""),
    ]
    return text_table(rows)


@rig.command("firmware", short_help="Write the device firmware (MicroPython) to a folder.")
@click.argument("folder", type=click.Path(file_okay=False))
@click.option(
    "--hal",
    type=click.Choice(["board", "unix"]),
    default="board",
    show_default=True,
    help="board: the Raspberry Pi Pico's (hal_board.py, main.py); unix: MicroPython's unix "
    "port fed by the rig simulator (hal_unix.py, run as `micropython hal_unix.py`).",
)
@overwrite_option
def rig_firmware(folder, hal, overwrite):
    """protocol.py, device.py and the HAL (hal_board.py and main.py for the board), to
    copy to the board (e.g. with mpremote cp). A file of these that was edited since
    pamjoint wrote it (your wiring in hal_board.py) is the user's: replaced only with
    --overwrite."""
    from importlib import resources

    from ..outputs import check_folder, check_output, writing

    out = check_folder(folder, option="folder")
    src = resources.files("pamjoint.rig.firmware")
    names = ("protocol.py", "device.py") + (
        ("hal_board.py", "main.py") if hal == "board" else ("hal_unix.py",)
    )
    if out.is_dir():  # every file checked before any is written
        for name in names:
            check_output(out / name, "firmware", overwrite=overwrite, option="firmware file")
    out.mkdir(exist_ok=True)
    for name in names:
        with writing(out / name, "firmware", overwrite=overwrite, option="firmware file") as tmp:
            tmp.write_text(src.joinpath(name).read_text())
        say_written(("firmware", out / name))
