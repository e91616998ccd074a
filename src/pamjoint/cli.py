"""The ``pamjoint`` command line (DESIGN.md section 3)."""

from __future__ import annotations

import json
import math
import os
import sys

import click
import numpy as np

from .errors import ConvergenceError, NoLimitCycle, PamjointError, ParameterError
from .joint import JOINT_DESCRIPTIONS, JOINT_FIELDS, JOINT_UNITS, Joint, Pulse
from .units import parse_quantity

EXIT_BAD_INPUT = 2
EXIT_NO_CYCLE = 1
EXIT_INTERNAL = 3


class _Quantity(click.ParamType):
    """A number in SI units or with a unit suffix (``150kPa``, ``1.5bar``, ``100ms``)."""

    def __init__(self, kind):
        self.kind = kind
        self.name = kind

    def convert(self, value, param, ctx):
        if isinstance(value, float):
            return value
        try:
            return parse_quantity(value, self.kind, param.name if param else "value")
        except ParameterError as exc:
            self.fail(str(exc), param, ctx)


PRESSURE = _Quantity("pressure")
TIME = _Quantity("time")
ANGLE = _Quantity("angle")


class _Group(click.Group):
    """Turns usage errors and pamjoint's own errors into one line on stderr, exit code 2."""

    def main(self, args=None, prog_name=None, **kwargs):
        try:
            rv = super().main(args=args, prog_name=prog_name, standalone_mode=False, **kwargs)
        except click.UsageError as exc:
            hint = f" (see '{exc.ctx.command_path} --help')" if exc.ctx else ""
            click.echo(f"pamjoint: error: {exc.format_message()}{hint}", err=True)
            sys.exit(EXIT_BAD_INPUT)
        except click.ClickException as exc:
            click.echo(f"pamjoint: error: {exc.format_message()}", err=True)
            sys.exit(exc.exit_code)
        except click.Abort:
            click.echo("pamjoint: interrupted", err=True)
            sys.exit(130)
        sys.exit(rv if isinstance(rv, int) else 0)

    def invoke(self, ctx):
        try:
            return super().invoke(ctx)
        except (NoLimitCycle, ConvergenceError) as exc:
            click.echo(f"pamjoint: {exc}", err=True)
            ctx.exit(EXIT_NO_CYCLE)
        except PamjointError as exc:
            click.echo(f"pamjoint: error: {exc}", err=True)
            ctx.exit(EXIT_BAD_INPUT)
        except OSError as exc:  # a file that cannot be read or written
            click.echo(f"pamjoint: error: {exc.strerror or exc}: {exc.filename or ''}", err=True)
            ctx.exit(EXIT_BAD_INPUT)
        except KeyboardInterrupt:
            click.echo("pamjoint: interrupted (finished chunks are kept)", err=True)
            ctx.exit(130)
        except (click.ClickException, click.exceptions.Exit, click.Abort):
            raise
        except Exception as exc:
            if os.environ.get("PAMJOINT_DEBUG"):
                raise
            click.echo(
                f"pamjoint: internal error: {type(exc).__name__}: {exc} "
                "(set PAMJOINT_DEBUG=1 for the traceback)",
                err=True,
            )
            ctx.exit(EXIT_INTERNAL)


def _joint_options(f):
    f = click.option(
        "--set",
        "sets",
        multiple=True,
        metavar="NAME=VALUE",
        help="Change one joint parameter (SI units), e.g. --set beta=0.03. Repeatable.",
    )(f)
    f = click.option(
        "--params",
        "params_file",
        type=click.Path(dir_okay=False),
        default=None,
        help="TOML file of joint parameters (keys as in `pamjoint params --json`).",
    )(f)
    return f


def _json_option(f):
    return click.option("--json", "as_json", is_flag=True, help="Machine-readable output.")(f)


def _pulse_options(f):
    f = click.option("--width", type=TIME, required=True, help="Pulse width dt [s], e.g. 0.1.")(f)
    f = click.option(
        "--delta-p",
        type=PRESSURE,
        required=True,
        help="Pressure rise dP [Pa], e.g. 0.4e5 or 40kPa.",
    )(f)
    f = click.option(
        "--p-nominal",
        type=PRESSURE,
        required=True,
        help="Nominal pressure P_N [Pa], e.g. 1.5e5 or 1.5bar.",
    )(f)
    return f


def load_joint(params_file, sets) -> Joint:
    """The joint from --params and --set (the paper's Table I by default)."""
    joint = Joint.from_toml(params_file) if params_file else Joint.paper()
    changes = {}
    for item in sets:
        name, sep, value = item.partition("=")
        name = name.strip()
        if not sep:
            raise ParameterError(f"--set takes NAME=VALUE, got {item!r}")
        if name not in JOINT_FIELDS:
            joint.replace(**{name: 0.0})  # raises the unknown-name error with a hint
        try:
            changes[name] = float(value)
        except ValueError:
            raise ParameterError(
                f"--set {name} must be a number in {JOINT_UNITS[name]}, got {value!r}"
            ) from None
    return joint.replace(**changes) if changes else joint


def _echo_json(obj):
    click.echo(json.dumps(obj, indent=2, allow_nan=True))


def _table(rows):
    """Rows of (label, value, unit) as aligned text."""
    w = max(len(r[0]) for r in rows)
    lines = []
    for label, value, unit in rows:
        if isinstance(value, float):
            value = f"{value:.6g}"
        lines.append(f"  {label:<{w}}  {value} {unit}".rstrip())
    return "\n".join(lines)


@click.group(cls=_Group, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(package_name="pamjoint")
def main():
    """pamjoint: joints that oscillate by phasic activation of McKibben muscles.

    Pressures are in Pa (or with a unit: 150kPa, 1.5bar), times in s, angles in rad
    unless the option name says otherwise. Every command takes --params FILE.toml,
    --set NAME=VALUE and --json.
    """


@main.command()
@_joint_options
@click.option(
    "--p-nominal",
    type=PRESSURE,
    default=1.5e5,
    show_default=True,
    help="P_N at which to give the natural frequency omega_B.",
)
@_json_option
def params(params_file, sets, p_nominal, as_json):
    """The joint's parameters (Table I) and the derived values."""
    joint = load_joint(params_file, sets)
    derived = joint.derived()
    derived["natural_frequency"] = joint.natural_frequency(p_nominal)
    if as_json:
        _echo_json(
            {"joint": joint.to_dict(), "derived": derived, "derived_at_p_nominal": p_nominal}
        )
        return
    rows = [
        (f"{k} ({JOINT_DESCRIPTIONS[k]})", v, JOINT_UNITS[k]) for k, v in joint.to_dict().items()
    ]
    click.echo("Joint parameters:")
    click.echo(_table(rows))
    units = {
        "rest_length": "m",
        "capacitance": "kg/Pa",
        "time_constant": "s",
        "force_coefficient": "m^2",
        "slack_angle": "rad",
        "braid_angle": "rad",
        "natural_frequency": "rad/s",
    }
    click.echo(f"Derived (natural_frequency at P_N = {p_nominal:g} Pa):")
    click.echo(_table([(k, v, units[k]) for k, v in derived.items()]))


@main.command()
@_pulse_options
@_joint_options
@click.option(
    "--guess-deg", type=float, default=None, help="Start of Newton: the peak angle [deg]."
)
@_json_option
def cycle(p_nominal, delta_p, width, params_file, sets, guess_deg, as_json):
    """The limit cycle at one setting: amplitude, period, multipliers, power."""
    from .limit_cycle import find_limit_cycle

    joint = load_joint(params_file, sets)
    pulse = Pulse(p_nominal, delta_p, width)
    guess = None if guess_deg is None else math.radians(guess_deg)
    try:
        cyc = find_limit_cycle(pulse, joint=joint, guess=guess)
    except (NoLimitCycle, ConvergenceError) as exc:
        if as_json:
            _echo_json(
                {
                    **pulse.to_dict(),
                    "status": exc.status,
                    "reason": str(exc),
                }
            )
            sys.exit(EXIT_NO_CYCLE)
        raise
    d = cyc.to_dict()
    if as_json:
        _echo_json(d)
        return
    mult = ", ".join(
        f"{m:.6g}" if isinstance(m, float) else f"{m[0]:.6g}{m[1]:+.6g}j" for m in d["multipliers"]
    )
    click.echo(f"Limit cycle at P_N = {p_nominal:g} Pa, dP = {delta_p:g} Pa, dt = {width:g} s")
    click.echo(
        _table(
            [
                ("amplitude Theta_F", d["amplitude_deg"], "deg"),
                ("period T_F", d["period_s"], "s"),
                ("multipliers", mult, ""),
                ("dominant multiplier", d["multiplier"], ""),
                ("power Q", d["power_mW"], "mW"),
                ("dTheta_{n+1}/d(dt)", d["dmap_dwidth"], "rad/s"),
                ("dead-beat gain G", d["deadbeat_gain"], "s/rad"),
                ("in working area", str(d["in_working_area"]), ""),
                ("status", d["status"], ""),
            ]
        )
    )


@main.command()
@_pulse_options
@click.option("--duration", type=TIME, default=10.0, show_default=True, help="Run length [s].")
@click.option(
    "--theta0",
    type=ANGLE,
    default=0.2,
    show_default=True,
    help="Initial angle [rad] (or with a unit: 10deg).",
)
@click.option("--omega0", type=float, default=0.0, show_default=True, help="Initial rate [rad/s].")
@click.option(
    "--push",
    "pushes",
    multiple=True,
    metavar="TIME:DOMEGA",
    help="A push: rate change DOMEGA [rad/s] at TIME [s]. Repeatable.",
)
@click.option(
    "--csv",
    "csv_path",
    type=click.Path(dir_okay=False),
    default=None,
    help="Write the samples to this CSV file.",
)
@click.option(
    "--plot",
    "plot_path",
    type=click.Path(dir_okay=False),
    default=None,
    help="Draw theta, omega and P_AM against time into this image file.",
)
@_joint_options
@_json_option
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
    params_file,
    sets,
    as_json,
):
    """Simulate the joint in time; a pulse starts at every positive peak."""
    from .simulate import Impulse
    from .simulate import simulate as run

    joint = load_joint(params_file, sets)
    pulse = Pulse(p_nominal, delta_p, width)
    impulses = []
    for item in pushes:
        t, sep, dw = item.partition(":")
        try:
            impulses.append(Impulse(float(t), float(dw)))
        except ValueError:
            raise ParameterError(f"--push takes TIME:DOMEGA (s:rad/s), got {item!r}") from None
    import warnings

    from .simulate import SimulationStopped

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SimulationStopped)  # said below, in one line
        traj = run(
            pulse, duration, theta0=theta0, omega0=omega0, joint=joint, disturbances=impulses
        )
    if csv_path:
        traj.to_csv(csv_path)
    if plot_path:
        traj.plot(save=plot_path)
    stopped = None
    if traj.status != "ok":
        from .status import by_name

        stopped = (
            f"pamjoint: the simulation stopped at t = {traj.t[-1]:.6g} s: "
            f"{by_name(traj.status).sentence} (status {traj.status})"
        )
    if as_json:
        _echo_json(
            {
                **pulse.to_dict(),
                "duration_s": duration,
                "samples": int(traj.t.size),
                "trigger_times_s": traj.trigger_times.tolist(),
                "peaks_deg": traj.peaks_deg.tolist(),
                "pulse_widths_s": traj.pulse_widths.tolist(),
                "final_theta_deg": math.degrees(traj.theta[-1]),
                "status": traj.status,
            }
        )
        if stopped:
            click.echo(stopped, err=True)
            sys.exit(EXIT_NO_CYCLE)
        return
    click.echo(f"Simulated {duration:g} s: {traj.trigger_times.size} pulses, {traj.t.size} samples")
    rows = [
        (f"peak {i}", f"t = {t:8.4f} s", f"theta = {p:8.4f} deg")
        for i, (t, p) in enumerate(zip(traj.trigger_times, traj.peaks_deg, strict=True))
    ]
    if len(rows) > 12:
        rows = rows[:6] + [("...", "", "")] + rows[-5:]
    if rows:
        click.echo(_table(rows))
    for path, what in ((csv_path, "samples"), (plot_path, "plot")):
        if path:
            click.echo(f"wrote {what} to {path}")
    if stopped:
        click.echo(stopped, err=True)
        sys.exit(EXIT_NO_CYCLE)


@main.command()
@click.option("--amplitude-deg", type=float, required=True, help="Wanted peak angle [deg].")
@click.option("--period", type=TIME, required=True, help="Wanted period [s].")
@click.option("--width", type=TIME, required=True, help="Pulse width dt [s].")
@click.option(
    "--method",
    type=click.Choice(["linear", "exact"]),
    default="exact",
    show_default=True,
    help="Eq. (12) on the plane, or Newton on the true model.",
)
@click.option(
    "--around",
    default="1.5e5,0.4e5",
    show_default=True,
    metavar="P_N,DP",
    help="Operating point of the linear map (and start of Newton) [Pa].",
)
@_joint_options
@_json_option
def inverse(amplitude_deg, period, width, method, around, params_file, sets, as_json):
    """Settings (P_N, dP) for a wanted amplitude and period (eqs. 11-12)."""
    from .design import linearize, settings_for
    from .errors import Unreachable
    from .limit_cycle import find_limit_cycle

    joint = load_joint(params_file, sets)
    parts = around.split(",")
    if len(parts) != 2:
        raise ParameterError(f"--around takes P_N,DP (two pressures), got {around!r}")
    op = tuple(parse_quantity(v, "pressure", "--around") for v in parts)
    if method == "linear":
        lin = linearize(Pulse(op[0], op[1], width), joint)
        pn, dp = lin.settings_for(amplitude_deg, period)
        if not (pn > 0 and dp > 0 and joint.settings_allowed(pn, dp, width)):
            raise Unreachable(
                f"the linear map puts amplitude {amplitude_deg:g} deg, period {period:g} s "
                f"at p_nominal={pn:.4g} Pa, delta_p={dp:.4g} Pa: outside the allowed "
                f"settings; try --method exact"
            )
        predicted = lin.predict(pn, dp)
        cyc = find_limit_cycle(Pulse(pn, dp, width), joint=joint)
    else:
        cyc = settings_for(amplitude_deg, period, width, joint=joint, guess=op)
        pn, dp = cyc.pulse.p_nominal, cyc.pulse.delta_p
        predicted = (cyc.amplitude_deg, cyc.period)
    d = {
        "method": method,
        "p_nominal": pn,
        "delta_p": dp,
        "width": width,
        "requested_amplitude_deg": amplitude_deg,
        "requested_period_s": period,
        "predicted_amplitude_deg": float(predicted[0]),
        "predicted_period_s": float(predicted[1]),
        "achieved_amplitude_deg": cyc.amplitude_deg,
        "achieved_period_s": cyc.period,
        "in_working_area": cyc.in_working_area,
    }
    if as_json:
        _echo_json(d)
        return
    click.echo(
        f"Settings for {amplitude_deg:g} deg and {period:g} s at dt = {width:g} s ({method}):"
    )
    click.echo(
        _table(
            [
                ("p_nominal", pn, "Pa"),
                ("delta_p", dp, "Pa"),
                ("predicted amplitude", d["predicted_amplitude_deg"], "deg"),
                ("predicted period", d["predicted_period_s"], "s"),
                ("achieved amplitude", d["achieved_amplitude_deg"], "deg"),
                ("achieved period", d["achieved_period_s"], "s"),
            ]
        )
    )


@main.command()
@_pulse_options
@click.option("--push", type=float, required=True, help="Push: change of omega [rad/s].")
@click.option("--push-time", type=TIME, default=2.0, show_default=True, help="When [s].")
@click.option(
    "--controller",
    type=click.Choice(["none", "deadbeat", "scheduled", "exact"]),
    default="deadbeat",
    show_default=True,
    help="Feedback on the pulse width: none, eq. (16), gain-scheduled from an "
    "atlas, or the exact one-step solve.",
)
@click.option(
    "--gain",
    type=float,
    default=None,
    help="Use this gain G [s/rad] instead of the dead-beat one (deadbeat only).",
)
@click.option(
    "--noise-deg",
    type=float,
    default=0.0,
    show_default=True,
    help="Standard deviation of noise on the measured peak [deg].",
)
@click.option("--seed", type=int, default=0, show_default=True, help="Seed of the noise.")
@click.option(
    "--cycles",
    type=click.IntRange(min=2),
    default=12,
    show_default=True,
    help="Cycles to follow after the push.",
)
@click.option(
    "--plot",
    "plot_path",
    type=click.Path(dir_okay=False),
    default=None,
    help="Draw the response without and with feedback (Fig. 4) into this file.",
)
@_joint_options
@_json_option
def control(
    p_nominal,
    delta_p,
    width,
    push,
    push_time,
    controller,
    gain,
    noise_deg,
    seed,
    cycles,
    plot_path,
    params_file,
    sets,
    as_json,
):
    """A push on the limit cycle, rejected with or without feedback (Fig. 4)."""
    import warnings

    from .control import (
        ExactPulseWidthController,
        LoopStabilityWarning,
        PulseWidthController,
        ScheduledPulseWidthController,
        closed_loop_multiplier,
        push_response,
    )
    from .limit_cycle import find_limit_cycle
    from .simulate import PeakNoise

    joint = load_joint(params_file, sets)
    pulse = Pulse(p_nominal, delta_p, width)
    if gain is not None and controller != "deadbeat":
        raise ParameterError("--gain goes with --controller deadbeat")
    cyc = find_limit_cycle(pulse, joint=joint)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", LoopStabilityWarning)
        ctl = None
        if controller == "deadbeat":
            ctl = PulseWidthController.for_cycle(cyc, gain=gain)
        elif controller == "exact":
            ctl = ExactPulseWidthController(cyc)
        elif controller == "scheduled":
            from .sweep import atlas as run_atlas

            pns = [p_nominal * f for f in (0.9, 0.95, 1.0, 1.05, 1.1)]
            dps = [delta_p * f for f in (0.8, 0.9, 1.0, 1.1, 1.2)]
            table = run_atlas(pns, dps, width, joint=joint, workers=1)
            ctl = ScheduledPulseWidthController(table, p_nominal, delta_p)
    for w in caught:
        click.echo(f"pamjoint: warning: {w.message}", err=True)
    noise = PeakNoise(np.radians(noise_deg), seed) if noise_deg > 0 else None
    duration = push_time + cycles * cyc.period
    resp = push_response(pulse, push, push_time, ctl, joint, duration, noise=noise)
    g = getattr(ctl, "gain", 0.0) if ctl is not None else 0.0
    d = {
        **pulse.to_dict(),
        "controller": controller,
        "gain": g,
        "deadbeat_gain": cyc.deadbeat_gain,
        "open_loop_multiplier": cyc.multiplier,
        "closed_loop_multiplier": closed_loop_multiplier(cyc, g),
        **resp.to_dict(),
    }
    if ctl is not None:
        _, widths, sat = ctl.history.as_arrays()
        after = resp.trajectory.trigger_times > push_time
        d["widths_s"] = widths[after].tolist()
        d["saturated"] = sat[after].tolist()
    if plot_path:
        from .plotting import plot_response

        base = resp if ctl is None else push_response(pulse, push, push_time, None, joint, duration)
        axs = plot_response(
            base.trajectory,
            resp.trajectory,
            cyc.amplitude_rad,
            push_time,
            labels=("(a) without feedback", f"(b) controller: {controller}"),
        )
        axs[0].figure.savefig(plot_path, dpi=120)
    if as_json:
        _echo_json(d)
        return
    click.echo(
        f"Push of {push:g} rad/s at t = {push_time:g} s on the cycle of "
        f"{cyc.amplitude_deg:.4f} deg, {cyc.period:.4f} s; controller: {controller}"
    )
    click.echo(
        _table(
            [
                ("gain G", g, "s/rad"),
                ("dead-beat gain", cyc.deadbeat_gain, "s/rad"),
                ("multiplier without feedback", cyc.multiplier, ""),
                ("multiplier with this gain", d["closed_loop_multiplier"], ""),
            ]
        )
    )
    rows = [
        (f"peak {k + 1} after the push", f"{v:+.6f}", "deg")
        for k, v in enumerate(resp.deviations_deg)
    ]
    click.echo("Deviation of each peak from Theta_F:")
    click.echo(_table(rows))
    rec = resp.cycles_to_recover
    click.echo(
        f"Cycles to get back within 1 % of the amplitude: "
        f"{rec if rec is not None else 'not within the run'}"
    )
    if plot_path:
        click.echo(f"wrote plot to {plot_path}")


@main.command()
@click.option(
    "-o",
    "--output",
    type=click.Path(file_okay=False),
    default="pamjoint-reproduction",
    show_default=True,
    help="Folder for the figures, tables and report.",
)
@_joint_options
@_json_option
def reproduce(output, params_file, sets, as_json):
    """Every figure and number of the paper, beside the published values (report.html)."""
    from .report import reproduce as run

    joint = load_joint(params_file, sets)
    command = "pamjoint reproduce" + (f" -o {output}" if output != "pamjoint-reproduction" else "")
    rows = run(
        output,
        joint=joint,
        echo=(lambda m: click.echo(m, err=True)) if as_json else click.echo,
        command=command,
    )
    if as_json:
        _echo_json({"output": output, "comparison": rows})


def _write_fitted(joint, output, what):
    if output:
        joint.to_toml(output, comment=f"fitted by pamjoint {what}")


@main.command("fit-damping")
@click.argument("file", type=click.Path(dir_okay=False))
@click.option(
    "--p-nominal",
    type=PRESSURE,
    required=True,
    help="Nominal pressure of both muscles during the free swing [Pa].",
)
@click.option(
    "-o",
    "--output",
    type=click.Path(dir_okay=False),
    default=None,
    help="Write the joint with the fitted beta to this TOML file.",
)
@_joint_options
@_json_option
def fit_damping_cmd(file, p_nominal, output, params_file, sets, as_json):
    """Fit the damping ratio beta to a free swing (time_s, theta_rad and/or omega_rad_s)."""
    from .identify import fit_damping

    joint = load_joint(params_file, sets)
    fit = fit_damping(file, p_nominal, joint=joint)
    _write_fitted(fit.joint, output, f"fit-damping {file}")
    if as_json:
        _echo_json({**fit.to_dict(), "output": output})
        return
    click.echo(f"Damping fitted to {file} at P_N = {p_nominal:g} Pa:")
    click.echo(
        _table(
            [
                ("beta", fit.beta, ""),
                ("95 % interval", f"{fit.ci95[0]:.5g} .. {fit.ci95[1]:.5g}", ""),
                ("start (log decrement)", fit.log_decrement_beta, ""),
                ("omega_B of the model", fit.natural_frequency, "rad/s"),
                ("damped frequency of the record", fit.measured_frequency, "rad/s"),
                ("RMS residual", fit.residual_rms, "rad"),
            ]
        )
    )
    if output:
        click.echo(f"wrote {output}")


@main.command("fit-muscle")
@click.argument("file", type=click.Path(dir_okay=False))
@click.option(
    "--free",
    default="thread_length,turns",
    show_default=True,
    help="The parameters to fit (comma separated: thread_length, turns).",
)
@click.option(
    "-o",
    "--output",
    type=click.Path(dir_okay=False),
    default=None,
    help="Write the joint with the fitted parameters to this TOML file.",
)
@_joint_options
@_json_option
def fit_muscle_cmd(file, free, output, params_file, sets, as_json):
    """Fit the muscle parameters of eq. (5) to a stretch test (length_m, pressure_pa,
    force_n)."""
    from .identify import fit_muscle

    joint = load_joint(params_file, sets)
    fit = fit_muscle(file, joint=joint, free=[f.strip() for f in free.split(",") if f.strip()])
    _write_fitted(fit.joint, output, f"fit-muscle {file}")
    if as_json:
        _echo_json({**fit.to_dict(), "output": output})
        return
    click.echo(f"Muscle parameters fitted to {file}:")
    rows = [(k, v, JOINT_UNITS[k]) for k, v in fit.values.items()]
    rows += [
        (f"{k} 95 % interval", f"{lo:.5g} .. {hi:.5g}", JOINT_UNITS[k])
        for k, (lo, hi) in fit.ci95.items()
    ]
    rows.append(("mean relative force error", f"{100 * fit.mean_relative_error:.2f} %", ""))
    click.echo(_table(rows))
    if output:
        click.echo(f"wrote {output}")


@main.command("compare")
@click.argument("file", type=click.Path(dir_okay=False))
@_pulse_options
@click.option(
    "--plot",
    "plot_path",
    type=click.Path(dir_okay=False),
    default=None,
    help="Overlay model and measurement in this image file.",
)
@_joint_options
@_json_option
def compare_cmd(file, p_nominal, delta_p, width, plot_path, params_file, sets, as_json):
    """The model beside a measured pulsed run (time_s, theta_rad and/or omega_rad_s)."""
    from .identify import compare

    joint = load_joint(params_file, sets)
    cmp = compare(file, Pulse(p_nominal, delta_p, width), joint=joint)
    if plot_path:
        ax = cmp.plot()
        ax.figure.savefig(plot_path, dpi=120)
    d = cmp.to_dict()
    if as_json:
        _echo_json(d)
        return
    click.echo(
        f"Model against {file}: RMS error of theta {d['rms_theta_deg']:.4f} deg, "
        f"worst peak error {d['worst_peak_error_deg']:.4f} deg"
    )
    n = min(len(d["peaks_measured_deg"]), len(d["peaks_model_deg"]))
    rows = [
        (
            f"peak {k + 1}",
            f"measured {d['peaks_measured_deg'][k]:8.4f}",
            f"model {d['peaks_model_deg'][k]:8.4f} deg",
        )
        for k in range(n)
    ]
    click.echo(_table(rows))
    if plot_path:
        click.echo(f"wrote plot to {plot_path}")


def _connect(scheduler):
    from distributed import Client

    try:
        return Client(scheduler, timeout="5s")
    except (OSError, TimeoutError, ValueError) as exc:
        raise ParameterError(
            f"--scheduler: cannot reach the Dask scheduler at {scheduler!r}: {exc}"
        ) from None


@main.command()
@click.option(
    "--p-nominal",
    required=True,
    metavar="P|START:STOP:COUNT",
    help="Nominal pressure P_N [Pa]: a value or a range, e.g. 1e5:3e5:41.",
)
@click.option(
    "--delta-p",
    required=True,
    metavar="P|START:STOP:COUNT",
    help="Pressure rise dP [Pa]: a value or a range, e.g. 2e4:1e5:41.",
)
@click.option(
    "--width",
    required=True,
    metavar="T|START:STOP:COUNT",
    help="Pulse width dt [s]: a value or a range.",
)
@click.option(
    "--axis",
    "axis_items",
    multiple=True,
    metavar="NAME=START:STOP:COUNT",
    help="A further dimension over a Joint field, e.g. beta=0.02:0.04:5.",
)
@click.option(
    "-o",
    "--output",
    type=click.Path(dir_okay=True),
    default=None,
    help="Write the atlas to F.nc (or F.zarr); a rerun resumes an interrupted one.",
)
@click.option(
    "--plot",
    "plot_path",
    type=click.Path(dir_okay=False),
    default=None,
    help="Draw the four panels of Fig. 2 into this image file.",
)
@click.option(
    "--workers",
    type=click.IntRange(min=1),
    default=None,
    help="Local threads [default: all cores].",
)
@click.option(
    "--scheduler",
    default=None,
    metavar="ADDRESS",
    help="Run on this Dask scheduler (e.g. tcp://10.0.0.5:8786).",
)
@click.option("--quiet", "-q", is_flag=True, help="No progress bar.")
@_joint_options
@_json_option
def atlas(
    p_nominal,
    delta_p,
    width,
    axis_items,
    output,
    plot_path,
    workers,
    scheduler,
    quiet,
    params_file,
    sets,
    as_json,
):
    """Limit cycles over a grid of settings (the paper's Fig. 2)."""
    import time

    from .sweep import STATUS_NAMES
    from .sweep import atlas as run
    from .units import parse_range

    joint = load_joint(params_file, sets)
    pn = parse_range(p_nominal, "pressure", "p_nominal")
    dp = parse_range(delta_p, "pressure", "delta_p")
    w = parse_range(width, "time", "width")
    axes = {}
    for item in axis_items:
        name, sep, rng = item.partition("=")
        if not sep:
            raise ParameterError(f"--axis takes NAME=START:STOP:COUNT, got {item!r}")
        axes[name.strip()] = parse_range(rng, "number", name.strip())
    client = _connect(scheduler) if scheduler else None
    show = not quiet and not as_json and sys.stderr.isatty()
    t0 = time.perf_counter()
    try:
        ds = run(
            pn,
            dp,
            w,
            joint=joint,
            axes=axes,
            client=client,
            progress=show,
            store=output,
            workers=workers,
        )
    finally:
        if client is not None:
            client.close()
    wall = time.perf_counter() - t0
    if plot_path:
        from .plotting import plot_atlas

        axs = plot_atlas(ds)
        axs.ravel()[0].figure.savefig(plot_path, dpi=120)
    status = ds["status"].values
    counts = {n: int((status == i).sum()) for i, n in enumerate(STATUS_NAMES)}
    ok = status == 0
    ranges = {}
    for name in ("amplitude_deg", "period", "multiplier", "power_mW", "deadbeat_gain"):
        v = ds[name].values[ok]
        ranges[name] = [float(v.min()), float(v.max())] if v.size else [None, None]
    summary = {
        "dims": {d: int(n) for d, n in ds.sizes.items()},
        "fixed": {k: float(ds[k]) for k in ds.coords if ds[k].ndim == 0},
        "points": int(status.size),
        "wall_time_s": wall,
        "status_counts": counts,
        "ranges_in_working_area": ranges,
        "output": output,
        "plot": plot_path,
    }
    if as_json:
        _echo_json(summary)
        return
    shape = " x ".join(f"{d} ({n})" for d, n in ds.sizes.items()) or "one point"
    fixed = ", ".join(f"{k} = {v:g}" for k, v in summary["fixed"].items())
    click.echo(
        f"Atlas over {shape}{', ' + fixed if fixed else ''}: {status.size} points in {wall:.2f} s"
    )
    click.echo("  " + ", ".join(f"{n}: {c}" for n, c in counts.items() if c))
    units = {
        "amplitude_deg": "deg",
        "period": "s",
        "multiplier": "",
        "power_mW": "mW",
        "deadbeat_gain": "s/rad",
    }
    click.echo("In the working area:")
    click.echo(
        _table(
            [
                (k, "n/a" if lo is None else f"{lo:.4g} .. {hi:.4g}", units[k])
                for k, (lo, hi) in ranges.items()
            ]
        )
    )
    for path, what in ((output, "atlas"), (plot_path, "plot")):
        if path:
            click.echo(f"wrote {what} to {path}")


if __name__ == "__main__":  # pragma: no cover
    main()
