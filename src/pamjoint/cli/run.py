"""Runs in time: a simulation, and a push with or without feedback."""

from __future__ import annotations

import math
import warnings

import click

from ..errors import OutcomeError, ParameterError
from ..model.joint import Pulse
from ..units import parse_quantity
from ._base import (
    ANGLE,
    GAIN,
    RATE,
    SAMPLES_DRAWN,
    TIME,
    animate_option,
    check_outputs,
    echo_json,
    joint_options,
    json_option,
    load_joint,
    main,
    one_line,
    overwrite_option,
    plot_option,
    pulse_options,
    say_written,
    text_table,
)


def _pushes(items):
    from ..analysis.simulate import Impulse

    out = []
    for item in items:
        t, sep, dw = item.partition(":")
        if not sep:
            raise ParameterError(f"--push takes TIME:DOMEGA (s:rad/s), got {item!r}")
        out.append(
            Impulse(
                parse_quantity(t, "s", "--push time"), parse_quantity(dw, "rad/s", "--push rate")
            )
        )
    return out


@main.command(short_help="Simulate the joint in time.")
@pulse_options
@click.option("--duration", type=TIME, default=10.0, show_default=True, help="Run length [s].")
@click.option(
    "--theta0", type=ANGLE, default=0.2, show_default=True, help="Initial angle [rad], e.g. 10deg."
)
@click.option("--omega0", type=RATE, default=0.0, show_default=True, help="Initial rate [rad/s].")
@click.option(
    "--push",
    "pushes",
    multiple=True,
    metavar="TIME:DOMEGA",
    help="A push: the rate changes by DOMEGA [rad/s] at TIME [s], e.g. 5:0.3 or 5s:20deg/s. "
    "Repeatable.",
)
@click.option(
    "--csv",
    "csv_path",
    type=click.Path(dir_okay=False),
    default=None,
    help="Write the samples to this CSV file.",
)
@plot_option("theta, omega and P_AM against time")
@animate_option("the run (the pendulum and its muscles beside theta and P_AM)")
@click.option(
    "--max-samples",
    type=click.IntRange(2, 10_000_000),
    default=None,
    help="Keep at most this many samples: a longer run is thinned evenly (every 2nd, "
    "4th, ... step); the peaks and pulses are always kept whole. [default: 1000000, or "
    "100000 when the samples are only drawn (no --csv, --json)]",
)
@overwrite_option
@joint_options
@json_option
def simulate(
    p_nominal,
    delta_p,
    width,
    duration,
    theta0,
    omega0,
    pushes,
    csv_path,
    plot_path,
    animate_path,
    max_samples,
    overwrite,
    params_file,
    sets,
    as_json,
):
    """Simulate the joint in time; a pulse starts at every positive peak. The run stops
    early (exit 1) where the model ends: a muscle at its thread length, over the top."""
    from ..analysis.simulate import SimulationStopped
    from ..analysis.simulate import simulate as run
    from ..status import by_name

    joint = load_joint(params_file, sets)
    pulse = Pulse(p_nominal, delta_p, width)
    check_outputs(overwrite, plot=plot_path, animate=animate_path, csv=csv_path)
    if max_samples is None:  # a figure draws a few thousand points a line
        max_samples = 1_000_000 if csv_path or as_json else SAMPLES_DRAWN
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SimulationStopped)  # said below, in one line
        traj = run(
            pulse,
            duration,
            theta0=theta0,
            omega0=omega0,
            joint=joint,
            disturbances=_pushes(pushes),
            max_samples=max_samples,
            progress=True,
        )
    if csv_path:
        traj.to_csv(csv_path, overwrite=overwrite)
    if plot_path:
        traj.plot(save=plot_path, overwrite=overwrite)
    if animate_path:  # ~30 ms a frame: say so on stderr before the wait
        click.echo(f"writing {animate_path} ({traj.t[-1]:.1f} s of swinging) ...", err=True)
        animate_path = str(traj.animate(animate_path, overwrite=overwrite, progress=True))
    if as_json:
        echo_json({**_run_dict(pulse, duration, traj), "animation": animate_path})
    else:
        click.echo(
            f"Simulated {traj.t_end:g} s: {traj.trigger_times.size} pulses, {traj.t.size} "
            f"samples" + (f" (1 in {traj.decimation} kept)" if traj.decimation > 1 else "")
        )
        rows = [
            (f"peak {i}", f"t = {t:8.4f} s", f"theta = {p:8.4f} deg")
            for i, (t, p) in enumerate(zip(traj.trigger_times, traj.peaks_deg, strict=True))
        ]
        if len(rows) > 12:
            rows = rows[:6] + [("...", "", "")] + rows[-5:]
        if rows:
            click.echo(text_table(rows))
        say_written(("samples", csv_path), ("plot", plot_path), ("animation", animate_path))
    if traj.status != "ok":
        raise OutcomeError(
            f"the simulation stopped at t = {traj.t_end:.6g} s: "
            f"{by_name(traj.status).sentence} (status {traj.status})",
            traj.status,
        )


def _run_dict(pulse, duration, traj):
    """What `pamjoint simulate --json` prints of a run."""
    return {
        **pulse.to_dict(),
        "duration_s": duration,
        "simulated_s": traj.t_end,
        "samples": int(traj.t.size),
        "decimation": traj.decimation,
        "trigger_times_s": traj.trigger_times.tolist(),
        "peaks_deg": traj.peaks_deg.tolist(),
        "pulse_widths_s": traj.pulse_widths.tolist(),
        "final_theta_deg": math.degrees(traj.theta[-1]),
        "status": traj.status,
    }


@main.command(short_help="A push on the limit cycle, with or without feedback.")
@pulse_options
@click.option(
    "--push", type=RATE, required=True, help="Push: change of omega [rad/s], e.g. 0.3 or 20deg/s."
)
@click.option("--push-time", type=TIME, default=2.0, show_default=True, help="When [s].")
@click.option(
    "--controller",
    type=click.Choice(["none", "deadbeat", "scheduled", "exact"]),
    default="deadbeat",
    show_default=True,
    help="Feedback on the pulse width: none, eq. (16), gain-scheduled from an atlas, or the "
    "exact one-step solve.",
)
@click.option(
    "--gain", type=GAIN, default=None, help="Use this gain G [s/rad] (deadbeat only), e.g. -3.4."
)
@click.option(
    "--noise",
    type=ANGLE,
    default=0.0,
    show_default=True,
    help="Standard deviation of noise on the measured peak [rad], e.g. 0.05deg.",
)
@click.option(
    "--seed",
    type=click.IntRange(0, 2**63 - 1),
    default=0,
    show_default=True,
    help="Seed of the noise.",
)
@click.option(
    "--cycles",
    type=click.IntRange(2, 10_000_000),
    default=12,
    show_default=True,
    help="Cycles to follow after the push.",
)
@plot_option("the response without and with feedback (Fig. 4)")
@animate_option("the run with the chosen controller")
@overwrite_option
@joint_options
@json_option
def control(
    p_nominal,
    delta_p,
    width,
    push,
    push_time,
    controller,
    gain,
    noise,
    seed,
    cycles,
    plot_path,
    animate_path,
    overwrite,
    params_file,
    sets,
    as_json,
):
    """A push on the limit cycle, rejected with or without feedback (the paper's Fig. 4)."""
    from ..analysis.control import push_experiment

    joint = load_joint(params_file, sets)
    pulse = Pulse(p_nominal, delta_p, width)
    if gain is not None and controller != "deadbeat":
        raise ParameterError("--gain goes with --controller deadbeat")
    check_outputs(overwrite, plot=plot_path, animate=animate_path)
    from ..analysis.simulate import SimulationStopped

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SimulationStopped)  # said below, in one line
        exp = push_experiment(
            pulse,
            push,
            push_time=push_time,
            controller=controller,
            gain=gain,
            noise=noise,
            seed=seed,
            cycles=cycles,
            joint=joint,
            progress=True,
        )
    status = exp.response.trajectory.status
    if status != "ok":  # the push drove the swing out of the model
        from .. import status as S

        raise OutcomeError(
            f"the push of {push:g} rad/s ends the swing: {S.by_name(status).sentence} "
            f"(status {status})",
            status,
        )
    for w in exp.stability_warnings:
        click.echo(f"pamjoint: warning: {one_line(w)}", err=True)
    if plot_path:
        exp.plot(save=plot_path, overwrite=overwrite)
    if animate_path:
        traj = exp.response.trajectory
        click.echo(f"writing {animate_path} ({traj.t[-1]:.1f} s of swinging) ...", err=True)
        animate_path = str(traj.animate(animate_path, overwrite=overwrite, progress=True))
    d = exp.to_dict()
    if as_json:
        echo_json({**d, "animation": animate_path})
        return
    _echo_push(exp, d, push, push_time, controller)
    say_written(("plot", plot_path), ("animation", animate_path))


def _echo_push(exp, d, push, push_time, controller):
    """The push experiment's gains, multipliers and deviations, as text."""
    click.echo(
        f"Push of {push:g} rad/s at t = {push_time:g} s on the cycle of "
        f"{d['amplitude_deg']:.4f} deg, {exp.cycle.period:.4f} s; controller: {controller}"
    )
    click.echo(
        text_table(
            [
                ("gain G", d["gain"], "s/rad"),
                ("dead-beat gain", d["deadbeat_gain"], "s/rad"),
                ("multiplier without feedback", d["open_loop_multiplier"], ""),
                ("multiplier with this gain", d["closed_loop_multiplier"], ""),
            ]
        )
    )
    dev = d["deviations_deg"]
    rows = [(f"peak {k + 1} after the push", f"{v:+.6f}", "deg") for k, v in enumerate(dev[:12])]
    if len(dev) > 12:
        rows.append((f"... {len(dev) - 12} more", "", ""))
    click.echo("Deviation of each peak from Theta_F:")
    click.echo(text_table(rows))
    rec = d["cycles_to_recover"]
    click.echo(
        f"Cycles to get back within {100 * d['recovery_band']:g} % of the amplitude: "
        f"{rec if rec is not None else 'not within the run'}"
    )
