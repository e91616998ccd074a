"""The ``pamjoint`` command line: thin commands over the library.

Every quantity takes a unit (``150kPa``, ``100ms``, ``10deg``, ``20mm``, ``30deg/s``); a plain
number is in the SI unit its ``--help`` names. Bad input ends with one line on stderr and
exit code 2; a setting the model has no answer for (no cycle, no convergence, an
unreachable target, a run stopped at the model's limit) with one line and exit code 1.
"""

from __future__ import annotations

import json
import math
import os
import sys
import warnings

import click
import numpy as np

from .errors import OutcomeError, PamjointError, ParameterError
from .joint import FIELDS, Joint, Pulse
from .units import parse_choices, parse_quantity, parse_range
from .validate import check_number, format_value

__all__ = ["main"]

EXIT_BAD_INPUT = 2
EXIT_NO_ANSWER = 1
EXIT_INTERNAL = 3


class _Quantity(click.ParamType):
    """A number in ``unit`` or a quantity with a unit."""

    def __init__(self, unit: str, name: str):
        self.unit = unit
        self.name = name

    def convert(self, value, param, ctx):
        if isinstance(value, float):
            return value
        name = max(param.opts, key=len) if param is not None and param.opts else "value"
        return parse_quantity(value, self.unit, name)


PRESSURE = _Quantity("Pa", "pressure")
TIME = _Quantity("s", "time")
ANGLE = _Quantity("rad", "angle")
RATE = _Quantity("rad/s", "rate")
FREQUENCY = _Quantity("Hz", "frequency")
GAIN = _Quantity("s/rad", "gain")


_KEPT_ON_INTERRUPT = ["nothing was kept"]  # what Ctrl-C leaves: a command with a store says


def _one_line(message: str) -> str:
    return " ".join(str(message).split())


class _Group(click.Group):
    """Every failure as one line on stderr: exit 2 for bad input, 1 for no answer."""

    def main(self, args=None, prog_name=None, **kwargs):
        def show(message, category, filename, lineno, file=None, line=None):
            click.echo(f"pamjoint: warning: {_one_line(message)}", err=True)

        code = 0
        with warnings.catch_warnings():
            warnings.simplefilter("default")  # a warning is a line, whatever the caller's filters
            warnings.showwarning = show
            try:
                rv = super().main(args=args, prog_name=prog_name, standalone_mode=False, **kwargs)
                code = rv if isinstance(rv, int) else 0
            except click.exceptions.Exit as exc:
                code = exc.exit_code
            except click.UsageError as exc:
                hint = f" (see '{exc.ctx.command_path} --help')" if exc.ctx else ""
                click.echo(f"pamjoint: error: {_one_line(exc.format_message())}{hint}", err=True)
                code = EXIT_BAD_INPUT
            except click.ClickException as exc:
                click.echo(f"pamjoint: error: {_one_line(exc.format_message())}", err=True)
                code = exc.exit_code
            except OutcomeError as exc:
                click.echo(f"pamjoint: {_one_line(exc)}", err=True)
                code = EXIT_NO_ANSWER
            except PamjointError as exc:
                click.echo(f"pamjoint: error: {_one_line(exc)}", err=True)
                code = EXIT_BAD_INPUT
            except (click.Abort, KeyboardInterrupt):
                click.echo(f"pamjoint: interrupted ({_KEPT_ON_INTERRUPT[0]})", err=True)
                code = 130
            except BrokenPipeError:  # the reader went away (| head): stop quietly
                _silence_stdout()
                code = 0
            except OSError as exc:
                where = f": {exc.filename}" if exc.filename else ""
                click.echo(f"pamjoint: error: {exc.strerror or exc}{where}", err=True)
                code = EXIT_BAD_INPUT
            except Exception as exc:
                if os.environ.get("PAMJOINT_DEBUG"):
                    raise
                click.echo(
                    f"pamjoint: internal error: {type(exc).__name__}: {_one_line(exc)} "
                    "(please report it; PAMJOINT_DEBUG=1 shows the traceback)",
                    err=True,
                )
                code = EXIT_INTERNAL
        sys.exit(code)


def _silence_stdout():
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError):
        pass


# --- shared options -----------------------------------------------------------------------
def _remember_presets(ctx, param, value):
    ctx.meta["pamjoint_presets"] = tuple(value or ())
    return value


def joint_options(f):
    f = click.option(
        "--preset",
        "presets",
        multiple=True,
        metavar="NAME",
        expose_value=False,
        callback=_remember_presets,
        help="Start from real parts (a muscle, a valve) on the paper's joint; "
        "`pamjoint params --presets` lists them. Repeatable; --params and --set apply on top.",
    )(f)
    f = click.option(
        "--set",
        "sets",
        multiple=True,
        metavar="NAME=VALUE",
        help="Change one joint parameter, e.g. --set beta=0.03 or --set radius=20mm (SI "
        "units unless given; `pamjoint params` lists them). Repeatable.",
    )(f)
    f = click.option(
        "--params",
        "params_file",
        type=click.Path(dir_okay=False),
        default=None,
        help="TOML file of joint parameters (keys as in `pamjoint params --json`).",
    )(f)
    return f


def json_option(f):
    return click.option("--json", "as_json", is_flag=True, help="Machine-readable output.")(f)


def pulse_options(f):
    f = click.option(
        "--width", type=TIME, required=True, help="Pulse width dt [s], e.g. 0.1 or 100ms."
    )(f)
    f = click.option(
        "--delta-p", type=PRESSURE, required=True, help="Pressure rise dP [Pa], e.g. 4e4 or 40kPa."
    )(f)
    f = click.option(
        "--p-nominal",
        type=PRESSURE,
        required=True,
        help="Nominal pressure P_N [Pa], e.g. 1.5e5 or 1.5bar.",
    )(f)
    return f


def plot_option(what):
    return click.option(
        "--plot",
        "plot_path",
        type=click.Path(dir_okay=False),
        default=None,
        help=f"Draw {what} into this image file (.png, .pdf, .svg, ...).",
    )


def animate_option(what):
    return click.option(
        "--animate",
        "animate_path",
        default=None,
        metavar="FILE",
        help=f"Write {what} as an animation to this file (.gif, or .mp4 with ffmpeg).",
    )


def overwrite_option(f):
    return click.option(
        "--overwrite", is_flag=True, help="Replace output files pamjoint did not write."
    )(f)


def load_joint(params_file, sets) -> Joint:
    """The joint from --preset, --params and --set, in that order (the paper's Table I by
    default)."""
    ctx = click.get_current_context(silent=True)
    presets = ctx.meta.get("pamjoint_presets", ()) if ctx else ()
    if params_file:
        joint = Joint.from_toml(params_file)
        if presets:
            from .presets import joint_preset

            joint = joint_preset(*presets, base=joint)
    else:
        joint = Joint.preset(*presets) if presets else Joint.paper()
    changes = {}
    for item in sets:
        name, sep, value = item.partition("=")
        name = name.strip()
        if not sep:
            raise ParameterError(f"--set takes NAME=VALUE, got {item!r}")
        if name not in FIELDS:
            joint.replace(**{name: 0.0})  # raises the unknown-name error with a hint
        if name in changes:
            raise ParameterError(f"--set {name} is given twice; give each parameter once")
        spec = FIELDS[name]
        if spec.is_choice:
            changes[name] = value.strip()
        else:
            changes[name] = parse_quantity(value, spec.unit, f"--set {name}")
    return joint.replace(**changes) if changes else joint


class _Encoder(json.JSONEncoder):
    """numpy arrays and scalars as JSON, one at a time (a long run's arrays are never all
    lists at once); NaN as null."""

    def default(self, o):
        if isinstance(o, np.ndarray):
            if o.dtype.kind == "f":
                return _no_nan(o.tolist())
            return o.tolist()
        if isinstance(o, np.generic):
            return _no_nan(o.item())
        return super().default(o)


def _echo_json(obj):
    """Write JSON to stdout as it is encoded."""
    json.dump(_no_nan(obj), sys.stdout, indent=2, allow_nan=False, cls=_Encoder)
    sys.stdout.write("\n")


def _no_nan(obj):
    """JSON has no NaN: null instead (and plain Python numbers)."""
    if isinstance(obj, dict):
        return {k: _no_nan(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_no_nan(v) for v in obj]
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def _table(rows):
    """Rows of (label, value, unit) as aligned text."""
    w = max(len(r[0]) for r in rows)
    lines = []
    for label, value, unit in rows:
        if value is None or (isinstance(value, float) and not math.isfinite(value)):
            value, unit = "–", ""  # no value: never a bare None or nan
        elif isinstance(value, float):
            value = f"{value:.6g}"
        lines.append(f"  {label:<{w}}  {value} {unit}".rstrip())
    return "\n".join(lines)


def _check_plot(plot_path, overwrite=False):
    if plot_path:
        from .outputs import check_figure_path

        check_figure_path(plot_path, overwrite=overwrite, option="--plot")


# --- commands -----------------------------------------------------------------------------
@click.group(cls=_Group, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(package_name="pamjoint")
def main():
    """pamjoint: joints that oscillate by phasic activation of McKibben muscles.

    Quantities take units (150kPa, 1.5bar, 100ms, 10deg, 20mm, 30deg/s, 1kHz); plain
    numbers are in SI units (Pa, s, rad, m, rad/s, Hz), and a plain pressure must be at
    least 1000 Pa (1.5 alone is refused: write 1.5bar, or 1.5Pa if you mean it).

    Every command that builds a joint takes --preset NAME (real parts; `pamjoint params
    --presets` lists them), --params FILE.toml and --set NAME=VALUE (applied in that
    order), and --json for machine-readable output; commands that write files take
    --overwrite to replace a file pamjoint did not write.

    Exit codes: 0 done, 1 no answer (no limit cycle, no convergence, a target out of
    reach, a run stopped at the model's limit), 2 bad input.
    """


@main.command(short_help="The joint's parameters and the derived values.")
@joint_options
@click.option(
    "--p-nominal",
    type=PRESSURE,
    default=1.5e5,
    show_default=True,
    help="P_N [Pa] at which to give omega_B and the pressure's rise time.",
)
@click.option(
    "--delta-p",
    type=PRESSURE,
    default=0.4e5,
    show_default=True,
    help="The pressure step dP [Pa] whose 10-90 % rise time is given.",
)
@click.option("--presets", "list_presets", is_flag=True, help="List the presets of real parts.")
@json_option
def params(params_file, sets, p_nominal, delta_p, list_presets, as_json):
    """The joint's parameters (the paper's Table I unless changed) and the derived values."""
    if list_presets:
        _list_presets(as_json)
        return
    from .pneumatics import equivalent_time_constant, rise_time

    joint = load_joint(params_file, sets)
    p_nominal = check_number("p-nominal", p_nominal, "Pa", low=0.0, low_open=False, high=1e8)
    delta_p = check_number("delta-p", delta_p, "Pa", high=1e8)
    derived = joint.derived()
    derived["natural_frequency"] = joint.natural_frequency(p_nominal)
    derived["rise_time_10_90"] = rise_time(joint, p_nominal, delta_p)
    derived["equivalent_time_constant"] = equivalent_time_constant(joint, p_nominal, delta_p)
    if as_json:
        _echo_json(
            {
                "joint": joint.to_dict(),
                "derived": derived,
                "derived_at_p_nominal": p_nominal,
                "derived_at_delta_p": delta_p,
            }
        )
        return
    rows = [
        (f"{k} ({FIELDS[k].description})", v, FIELDS[k].unit) for k, v in joint.to_dict().items()
    ]
    click.echo("Joint parameters:")
    click.echo(_table(rows))
    click.echo(
        f"Derived (omega_B at P_N = {p_nominal:g} Pa; the pulsed muscle's pressure for a step "
        f"of {delta_p:g} Pa, held at theta = 0):"
    )
    click.echo(_table([(k, v, _DERIVED_UNITS[k]) for k, v in derived.items()]))


_DERIVED_UNITS = {
    "rest_length": "m",
    "capacitance": "kg/Pa",
    "time_constant": "s",
    "force_coefficient": "m^2",
    "slack_angle": "rad",
    "braid_angle": "rad",
    "natural_frequency": "rad/s",
    "rise_time_10_90": "s",
    "equivalent_time_constant": "s",
}


def _list_presets(as_json):
    from .presets import PRESETS

    if as_json:
        _echo_json(
            {
                n: {
                    "kind": p.kind,
                    "description": p.description,
                    "source": p.source,
                    "fields": p.fields,
                }
                for n, p in PRESETS.items()
            }
        )
        return
    for name, p in PRESETS.items():
        click.echo(f"{name} ({p.kind}): {p.description}")
        click.echo(f"    source: {p.source}")
        click.echo(
            "    "
            + ", ".join(
                (
                    f"{k} = {v:.6g} {FIELDS[k].unit}" if isinstance(v, float) else f"{k} = {v}"
                ).rstrip()
                for k, v in p.fields.items()
            )
        )


@main.command(short_help="The limit cycle at one setting.")
@pulse_options
@joint_options
@click.option(
    "--guess", type=ANGLE, default=None, help="Start of Newton: a peak angle [rad], e.g. 10deg."
)
@animate_option("two periods of the cycle")
@overwrite_option
@json_option
def cycle(p_nominal, delta_p, width, params_file, sets, guess, animate_path, overwrite, as_json):
    """The limit cycle at one setting: amplitude, period, multipliers, power."""
    from .limit_cycle import find_limit_cycle
    from .outputs import check_animation_path

    joint = load_joint(params_file, sets)
    pulse = Pulse(p_nominal, delta_p, width)
    if animate_path:
        check_animation_path(animate_path, overwrite=overwrite, option="--animate")
    try:
        cyc = find_limit_cycle(pulse, joint=joint, guess=guess)
    except OutcomeError as exc:
        if as_json:
            _echo_json({**pulse.to_dict(), "status": exc.status, "reason": str(exc)})
        raise
    d = cyc.to_dict()
    if animate_path:
        d["animation"] = str(cyc.animate(animate_path, overwrite=overwrite))
    if as_json:
        _echo_json(d)
        return
    mult = ", ".join(_multiplier_text(m) for m in d["multipliers"])
    click.echo(f"Limit cycle at P_N = {p_nominal:g} Pa, dP = {delta_p:g} Pa, dt = {width:g} s")
    click.echo(
        _table(
            [
                ("amplitude Theta_F", d["amplitude_deg"], "deg"),
                ("period T_F", d["period_s"], "s"),
                ("multipliers", mult, ""),
                ("dominant multiplier", _multiplier_text(d["multiplier"]), ""),
                ("power Q", d["power_mW"], "mW"),
                ("dTheta_{n+1}/d(dt)", d["dmap_dwidth"], "rad/s"),
                ("dead-beat gain G", d["deadbeat_gain"], "s/rad"),
                ("air per cycle", d["air_mg_per_cycle"], "mg"),
                ("free air", d["free_air_nl_min"], "NL/min"),
                ("pneumatic power", d["pneumatic_power_mW"], "mW"),
                ("in working area", "yes" if d["in_working_area"] else "no", ""),
                ("status", d["status"], ""),
            ]
        )
    )
    if animate_path:
        click.echo(f"wrote animation to {d['animation']}")


SAMPLES_DRAWN = 100_000  # what a run only drawn keeps (the figure shows 8000 a line)
NOISE_FLOOR = 1e-12  # a multiplier below this is the integration's round-off, not a number


def _multiplier_text(m) -> str:
    """A multiplier (a float or [re, im]) at the precision it holds: below 1e-12 it is
    round-off (the second multiplier of the paper's map is ~1e-8; 1e-322 is noise)."""
    if isinstance(m, list | tuple):
        if math.hypot(*m) < NOISE_FLOOR:
            return f"< {NOISE_FLOOR:g}"
        return f"{m[0]:.6g}{m[1]:+.6g}j"
    return f"< {NOISE_FLOOR:g}" if abs(m) < NOISE_FLOOR else f"{m:.6g}"


def _pushes(items):
    from .simulate import Impulse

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
    from .outputs import check_animation_path, check_output
    from .simulate import SimulationStopped
    from .simulate import simulate as run
    from .status import by_name

    joint = load_joint(params_file, sets)
    pulse = Pulse(p_nominal, delta_p, width)
    if csv_path:
        check_output(csv_path, "csv", overwrite=overwrite, option="--csv")
    _check_plot(plot_path, overwrite)
    if animate_path:
        check_animation_path(animate_path, overwrite=overwrite, option="--animate")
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
        animate_path = str(traj.animate(animate_path, overwrite=overwrite))
    if as_json:
        _echo_json({**_run_dict(pulse, duration, traj), "animation": animate_path})
    else:
        click.echo(
            f"Simulated {traj.t[-1]:g} s: {traj.trigger_times.size} pulses, {traj.t.size} samples"
        )
        rows = [
            (f"peak {i}", f"t = {t:8.4f} s", f"theta = {p:8.4f} deg")
            for i, (t, p) in enumerate(zip(traj.trigger_times, traj.peaks_deg, strict=True))
        ]
        if len(rows) > 12:
            rows = rows[:6] + [("...", "", "")] + rows[-5:]
        if rows:
            click.echo(_table(rows))
        for path, what in ((csv_path, "samples"), (plot_path, "plot"), (animate_path, "animation")):
            if path:
                click.echo(f"wrote {what} to {path}")
    if traj.status != "ok":
        raise OutcomeError(
            f"the simulation stopped at t = {traj.t[-1]:.6g} s: "
            f"{by_name(traj.status).sentence} (status {traj.status})",
            traj.status,
        )


def _run_dict(pulse, duration, traj):
    """What `pamjoint simulate --json` prints of a run."""
    return {
        **pulse.to_dict(),
        "duration_s": duration,
        "samples": int(traj.t.size),
        "decimation": traj.decimation,
        "trigger_times_s": traj.trigger_times.tolist(),
        "peaks_deg": traj.peaks_deg.tolist(),
        "pulse_widths_s": traj.pulse_widths.tolist(),
        "final_theta_deg": math.degrees(traj.theta[-1]),
        "status": traj.status,
    }


@main.command(short_help="Settings for a wanted amplitude and period.")
@click.option("--amplitude", type=ANGLE, required=True, help="Wanted peak angle [rad], e.g. 10deg.")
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
@joint_options
@json_option
def inverse(amplitude, period, width, method, around, params_file, sets, as_json):
    """Settings (P_N, dP) for a wanted amplitude and period (eqs. 11-12)."""
    from .design import inverse as solve_inverse

    joint = load_joint(params_file, sets)
    parts = around.split(",")
    if len(parts) != 2:
        raise ParameterError(f"--around takes P_N,DP (two pressures), got {around!r}")
    op = tuple(parse_quantity(v, "Pa", "--around") for v in parts)
    d = solve_inverse(math.degrees(amplitude), period, width, joint=joint, around=op, method=method)
    if as_json:
        _echo_json(d)
        return
    click.echo(
        f"Settings for {d['requested_amplitude_deg']:g} deg and {period:g} s at dt = {width:g} s "
        f"({method}):"
    )
    click.echo(
        _table(
            [
                ("p_nominal", d["p_nominal"], "Pa"),
                ("delta_p", d["delta_p"], "Pa"),
                ("predicted amplitude", d["predicted_amplitude_deg"], "deg"),
                ("predicted period", d["predicted_period_s"], "s"),
                ("achieved amplitude", d["achieved_amplitude_deg"], "deg"),
                ("achieved period", d["achieved_period_s"], "s"),
            ]
        )
    )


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
    from .control import push_experiment
    from .outputs import check_animation_path

    joint = load_joint(params_file, sets)
    pulse = Pulse(p_nominal, delta_p, width)
    if gain is not None and controller != "deadbeat":
        raise ParameterError("--gain goes with --controller deadbeat")
    _check_plot(plot_path, overwrite)
    if animate_path:
        check_animation_path(animate_path, overwrite=overwrite, option="--animate")
    from .simulate import SimulationStopped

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
        from . import status as S

        raise OutcomeError(
            f"the push of {push:g} rad/s ends the swing: {S.by_name(status).sentence} "
            f"(status {status})",
            status,
        )
    for w in exp.stability_warnings:
        click.echo(f"pamjoint: warning: {_one_line(w)}", err=True)
    if plot_path:
        exp.plot(save=plot_path, overwrite=overwrite)
    if animate_path:
        traj = exp.response.trajectory
        click.echo(f"writing {animate_path} ({traj.t[-1]:.1f} s of swinging) ...", err=True)
        animate_path = str(traj.animate(animate_path, overwrite=overwrite))
    d = exp.to_dict()
    if as_json:
        _echo_json({**d, "animation": animate_path})
        return
    _echo_push(exp, d, push, push_time, controller)
    for path, what in ((plot_path, "plot"), (animate_path, "animation")):
        if path:
            click.echo(f"wrote {what} to {path}")


def _echo_push(exp, d, push, push_time, controller):
    """The push experiment's gains, multipliers and deviations, as text."""
    click.echo(
        f"Push of {push:g} rad/s at t = {push_time:g} s on the cycle of "
        f"{d['amplitude_deg']:.4f} deg, {exp.cycle.period:.4f} s; controller: {controller}"
    )
    click.echo(
        _table(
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
    click.echo(_table(rows))
    rec = d["cycles_to_recover"]
    click.echo(
        f"Cycles to get back within {100 * d['recovery_band']:g} % of the amplitude: "
        f"{rec if rec is not None else 'not within the run'}"
    )


@main.command(short_help="Every figure and number of the paper, beside the published values.")
@click.option(
    "-o",
    "--output",
    type=click.Path(file_okay=False),
    default="pamjoint-reproduction",
    show_default=True,
    help="Folder for the figures, tables and report.",
)
@overwrite_option
@joint_options
@json_option
def reproduce(output, overwrite, params_file, sets, as_json):
    """Every figure and number of the paper, beside the published values (report.html)."""
    from .report import reproduce as run

    joint = load_joint(params_file, sets)
    command = "pamjoint reproduce" + (f" -o {output}" if output != "pamjoint-reproduction" else "")
    rows = run(
        output,
        joint=joint,
        echo=(lambda m: click.echo(m, err=True)) if as_json else click.echo,
        command=command,
        overwrite=overwrite,
    )
    if as_json:
        _echo_json({"output": output, "comparison": rows})


def _toml_output(f):
    return click.option(
        "-o",
        "--output",
        type=click.Path(dir_okay=False),
        default=None,
        help="Write the joint with the fitted values to this TOML file.",
    )(f)


@main.command("fit-damping", short_help="Fit the damping ratio to a free swing.")
@click.argument("file", type=click.Path(dir_okay=False))
@click.option(
    "--p-nominal",
    type=PRESSURE,
    required=True,
    help="Nominal pressure of both muscles during the free swing [Pa].",
)
@_toml_output
@overwrite_option
@joint_options
@json_option
def fit_damping_cmd(file, p_nominal, output, overwrite, params_file, sets, as_json):
    """Fit the damping ratio beta to a free swing (time_s, theta_rad and/or omega_rad_s)."""
    from .identify import fit_damping
    from .outputs import check_output

    joint = load_joint(params_file, sets)
    if output:
        check_output(output, "toml", overwrite=overwrite, option="-o")
    fit = fit_damping(file, p_nominal, joint=joint)
    if output:
        fit.joint.to_toml(
            output, comment=f"fitted by pamjoint fit-damping {file}", overwrite=overwrite
        )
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
                (
                    "samples fitted",
                    f"{fit.samples_fitted} of {fit.samples}"
                    + (" (evenly thinned)" if fit.samples_fitted < fit.samples else ""),
                    "",
                ),
            ]
        )
    )
    if output:
        click.echo(f"wrote {output}")


@main.command("fit-muscle", short_help="Fit the muscle law to a stretch test.")
@click.argument("file", type=click.Path(dir_okay=False))
@click.option(
    "--model",
    type=click.Choice(["chou-hannaford", "tondu-lopez"]),
    default=None,
    help="The muscle law to fit [default: the joint's]: chou-hannaford fits thread_length "
    "and turns, tondu-lopez also end_effect.",
)
@click.option(
    "--free",
    default=None,
    help="The parameters to fit, comma separated [default: all the law has].",
)
@_toml_output
@overwrite_option
@joint_options
@json_option
def fit_muscle_cmd(file, model, free, output, overwrite, params_file, sets, as_json):
    """Fit a muscle law to a stretch test (length_m, pressure_pa, force_n)."""
    from .identify import fit_muscle
    from .outputs import check_output

    joint = load_joint(params_file, sets)
    if output:
        check_output(output, "toml", overwrite=overwrite, option="-o")
    names = None if free is None else [f.strip() for f in free.split(",") if f.strip()]
    fit = fit_muscle(file, joint=joint, model=model, free=names)
    if output:
        fit.joint.to_toml(
            output, comment=f"fitted by pamjoint fit-muscle {file}", overwrite=overwrite
        )
    if as_json:
        _echo_json({**fit.to_dict(), "output": output})
        return
    click.echo(f"Muscle parameters ({fit.model}) fitted to {file}:")
    rows = [(k, v, FIELDS[k].unit) for k, v in fit.values.items()]
    rows += [
        (f"{k} 95 % interval", f"{lo:.5g} .. {hi:.5g}", FIELDS[k].unit)
        for k, (lo, hi) in fit.ci95.items()
    ]
    rows.append(("mean relative force error", f"{100 * fit.mean_relative_error:.2f} %", ""))
    click.echo(_table(rows))
    if output:
        click.echo(f"wrote {output}")


@main.command("walk", short_help="Gaits of a walker, and a walk (simplest or pneumatic).")
@click.option(
    "--walker",
    "kind",
    type=click.Choice(["pneumatic", "simplest"]),
    default="pneumatic",
    show_default=True,
    help="Garcia's simplest walker on a slope, or the biped with the phasic hip.",
)
@click.option("--slope", type=ANGLE, default=None, help="Ground slope gamma [rad], e.g. 0.5deg.")
@click.option("--p-nominal", type=PRESSURE, default=None, help="P_N [Pa] of the hip.")
@click.option("--delta-p", type=PRESSURE, default=None, help="Pulse dP [Pa].")
@click.option("--width", type=TIME, default=None, help="Pulse width dt [s].")
@click.option(
    "--walker-set",
    "walker_sets",
    multiple=True,
    metavar="NAME=VALUE",
    help="Change a field of the pneumatic walker (leg_length, leg_mass, leg_com, leg_inertia, "
    "hip_mass, hip_damping, slope, gravity), SI units unless given; Garcia's walker is "
    "dimensionless and has only slope. Repeatable.",
)
@click.option("--steps", type=click.IntRange(0, 100000), default=0, help="Walk this many steps.")
@click.option(
    "--push",
    "pushes",
    multiple=True,
    metavar="STEP:RATE",
    help="Change the stance leg's rate [rad/s] just after heel strike STEP. Repeatable.",
)
@animate_option("the walk")
@plot_option("a stick figure of the walk")
@overwrite_option
@joint_options
@json_option
def walk_cmd(
    kind,
    slope,
    p_nominal,
    delta_p,
    width,
    walker_sets,
    steps,
    pushes,
    animate_path,
    plot_path,
    overwrite,
    params_file,
    sets,
    as_json,
):
    """The period-one gait of a walker (Newton on the step map), and with --steps a walk
    from it (with --push disturbances), its stick figure and its animation. For the
    pneumatic walker, --preset/--params/--set change the hip's joint."""
    import warnings

    from . import walking as w

    walker = _walker_from(kind, slope, walker_sets, params_file, sets)
    pulse = None
    if kind == "pneumatic":
        base = w.LEVEL_GROUND_PULSE
        pulse = Pulse(
            base.p_nominal if p_nominal is None else p_nominal,
            base.delta_p if delta_p is None else delta_p,
            base.width if width is None else width,
        )
    elif any(v is not None for v in (p_nominal, delta_p, width)):
        raise ParameterError("the simplest walker has no pulse: drop --p-nominal/--delta-p/--width")
    _check_plot(plot_path, overwrite)
    if animate_path:
        from .outputs import check_animation_path

        check_animation_path(animate_path, overwrite=overwrite, option="animation")
    gait = w.find_gait(walker, pulse)
    d = gait.to_dict()
    traj = None
    if steps or plot_path or animate_path:
        push = [_push_item(item) for item in pushes]
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", w.WalkerFell)
            traj = w.simulate_walk(  # its samples are only drawn: a figure's worth
                walker, steps or 10, pulse, state=gait.state, pushes=push,
                max_samples=SAMPLES_DRAWN, progress=True,
            )  # fmt: skip
        d["walk"] = {"steps": traj.steps, "status": traj.status, "time": float(traj.t[-1])}
        if plot_path:
            traj.plot(save=plot_path, overwrite=overwrite)
        if animate_path:  # ~25 ms a frame: say so on stderr before the wait
            click.echo(f"writing {animate_path} ({traj.t[-1]:.1f} s of walking) ...", err=True)
            d["walk"]["animation"] = str(traj.animate(animate_path, overwrite=overwrite))
    if as_json:
        _echo_json(d)
    else:
        click.echo(
            f"Gait of the {kind} walker on slope {walker.slope:g} rad"
            + (f", {_pulse_text(pulse)}" if pulse else _DIMENSIONLESS)
        )
        length, time_, speed = _WALK_UNITS[kind]
        rows = [
            ("stance angle after heel strike", gait.state[0], "rad"),
            ("step length", gait.step_length, length),
            ("step period", gait.step_period, time_),
            ("speed", gait.speed, speed),
            ("largest |multiplier|", gait.multiplier_modulus, ""),
            ("cost of transport", gait.cost_of_transport, ""),
            ("status", gait.status, ""),
        ]
        if pulse is not None:
            rows += [
                ("muscle work per step", gait.muscle_work, "J"),
                ("air per step", gait.air["air_mg_per_step"], "mg"),
                ("free air", gait.air["free_air_nl_min"], "NL/min"),
            ]
        click.echo(_table(rows))
        if traj is not None:
            click.echo(f"walked {traj.steps} steps in {traj.t[-1]:.4g} {time_}: {traj.status}")
            for path in (plot_path, d.get("walk", {}).get("animation")):
                if path:
                    click.echo(f"wrote {path}")
    if traj is not None and traj.fell:
        raise OutcomeError(
            f"the walker stopped after {traj.steps} steps: {traj.status}", traj.status
        )


_DIMENSIONLESS = " (dimensionless: lengths in leg lengths l, time in sqrt(l/g))"
_WALK_UNITS = {  # length, time, speed as each walker reports them
    "pneumatic": ("m", "s", "m/s"),
    "simplest": ("l", "sqrt(l/g)", "sqrt(g l)"),
}


def _pulse_text(p):
    return f"P_N = {p.p_nominal:g} Pa, dP = {p.delta_p:g} Pa, dt = {p.width:g} s"


def _push_item(item):
    step, sep, rate = item.partition(":")
    if not sep:
        raise ParameterError(f"--push takes STEP:RATE, got {item!r}")
    try:
        k = int(step)
    except ValueError:
        raise ParameterError(f"--push STEP must be a whole number, got {step!r}") from None
    if k < 0:
        raise ParameterError(f"--push STEP must be >= 0, got {k}")
    return k, parse_quantity(rate, "rad/s", "--push RATE")


def _walker_from(kind, slope, walker_sets, params_file, sets):
    from . import walking as w
    from .walking import _PNEUMATIC_BOUNDS

    changes = {} if slope is None else {"slope": slope}
    for item in walker_sets:
        name, sep, value = item.partition("=")
        name = name.strip()
        simplest = kind == "simplest" and name != "slope"
        if not sep or name not in _PNEUMATIC_BOUNDS or simplest:
            allowed = (
                "slope (Garcia's walker is dimensionless: legs of length 1, time in sqrt(l/g))"
                if kind == "simplest"
                else ", ".join(_PNEUMATIC_BOUNDS)
            )
            raise ParameterError(
                f"--walker-set takes NAME=VALUE with NAME one of {allowed}, got {item!r}"
            )
        changes[name] = parse_quantity(value, _PNEUMATIC_BOUNDS[name][0], f"--walker-set {name}")
    if kind == "simplest":
        if params_file or sets:
            raise ParameterError("the simplest walker has no joint: drop --params/--set")
        return w.SimplestWalker(**changes)
    base = w.PneumaticWalker(**changes)
    if params_file or sets or click.get_current_context().meta.get("pamjoint_presets"):
        base = base.replace(joint=load_joint(params_file, sets))
    return base


@main.command("compare", short_help="The model beside a measured pulsed run.")
@click.argument("file", type=click.Path(dir_okay=False))
@pulse_options
@plot_option("model and measurement")
@overwrite_option
@joint_options
@json_option
def compare_cmd(file, p_nominal, delta_p, width, plot_path, overwrite, params_file, sets, as_json):
    """The model beside a measured pulsed run (time_s, theta_rad and/or omega_rad_s)."""
    from .identify import compare

    joint = load_joint(params_file, sets)
    _check_plot(plot_path, overwrite)
    cmp = compare(file, Pulse(p_nominal, delta_p, width), joint=joint)
    if plot_path:
        cmp.plot(save=plot_path, overwrite=overwrite)
    d = cmp.to_dict()
    if as_json:
        _echo_json(d)
        return
    worst = d["worst_peak_error_deg"]
    click.echo(
        f"Model against {file}: RMS error of theta {d['rms_theta_deg']:.4f} deg, "
        f"worst peak error {worst:.4f} deg"
        if worst is not None
        else f"Model against {file}:"
    )
    rows = [
        (f"peak {k + 1}", f"measured {a:8.4f}", f"model {b:8.4f} deg")
        for k, (a, b) in enumerate(zip(d["peaks_measured_deg"], d["peaks_model_deg"], strict=True))
    ]
    if rows:
        click.echo(_table(rows))
    if plot_path:
        click.echo(f"wrote plot to {plot_path}")


def _connect(scheduler, timeout):
    from distributed import Client

    timeout = check_number("connect-timeout", timeout, "s", high=3600.0)
    try:
        return Client(scheduler, timeout=timeout)
    except (OSError, TimeoutError, ValueError) as exc:
        raise ParameterError(
            f"--scheduler: cannot reach the Dask scheduler at {scheduler!r}: {_one_line(exc)}"
        ) from None


def _axes(items):
    axes = {}
    for item in items:
        name, sep, rng = item.partition("=")
        name = name.strip()
        if not sep:
            raise ParameterError(f"--axis takes NAME=START:STOP:COUNT or NAME=V1,V2, got {item!r}")
        if name in axes:
            raise ParameterError(f"--axis {name} is given twice; give each axis once")
        spec = FIELDS.get(name)
        if spec is not None and spec.is_choice:
            axes[name] = list(np.atleast_1d(parse_choices(rng, spec.options, name)))
        else:
            axes[name] = parse_range(rng, spec.unit if spec else "", name)
    return axes


def _at(items, ds):
    """--plot-at NAME=VALUE: the slice of a higher-dimensional atlas to draw."""
    sel = {}
    for item in items:
        name, sep, value = item.partition("=")
        name = name.strip()
        if not sep or name not in ds.dims:
            raise ParameterError(
                f"--plot-at takes NAME=VALUE for a dimension of the atlas "
                f"({', '.join(ds.dims)}), got {item!r}"
            )
        spec = FIELDS.get(name)
        sel[name] = (
            value
            if spec is not None and spec.is_choice
            else parse_quantity(value, spec.unit if spec else "", name)
        )
    return sel


@main.command(short_help="The joint and the walker live in the browser.")
@click.option(
    "--port",
    type=int,
    default=5006,
    show_default=True,
    help="Serve on this port of 127.0.0.1 (1 .. 65535; nothing else may hold it).",
)
@click.option("--no-browser", is_flag=True, help="Do not open a browser; only say the address.")
@joint_options
def explore(port, no_browser, params_file, sets):
    """A local web app on 127.0.0.1: the pulse settings, the joint's fields and presets,
    and live the cycle's numbers, theta(t) and P(t), the phase portrait, the pendulum
    animated, the Fig. 2 map with the envelope's boundaries and a push with and without
    dead-beat feedback; at /walker the pneumatic walker's gait, its walk and its gait map.
    Runs until Ctrl-C."""
    from .explore.server import check_port, serve

    check_port(port)  # before the joint is built: a busy port is said first
    serve(port, browser=not no_browser, joint=load_joint(params_file, sets))


@main.command(short_help="Limit cycles over a grid of settings (Fig. 2).")
@click.option(
    "--p-nominal",
    required=True,
    metavar="P|START:STOP:COUNT",
    help="Nominal pressure P_N [Pa]: a value, V1,V2,..., or a range, e.g. 1e5:3e5:41.",
)
@click.option(
    "--delta-p",
    required=True,
    metavar="P|START:STOP:COUNT",
    help="Pressure rise dP [Pa]: a value, a list or a range, e.g. 20kPa:100kPa:41.",
)
@click.option(
    "--width",
    required=True,
    metavar="T|START:STOP:COUNT",
    help="Pulse width dt [s]: a value, a list or a range.",
)
@click.option(
    "--axis",
    "axis_items",
    multiple=True,
    metavar="NAME=START:STOP:COUNT",
    help="A further dimension over a Joint field, e.g. beta=0.02:0.04:5 or valve=rc,iso6358.",
)
@click.option(
    "-o",
    "--output",
    type=click.Path(dir_okay=True),
    default=None,
    help="Write the atlas to F.nc (or F.zarr); a rerun resumes an interrupted one, and reads a "
    "finished one back.",
)
@plot_option("the four panels of Fig. 2")
@click.option(
    "--plot-at",
    "plot_at",
    multiple=True,
    metavar="NAME=VALUE",
    help="For an atlas with more dimensions: the slice to draw (default: the first value).",
)
@click.option(
    "--workers",
    type=click.IntRange(1, 1024),
    default=None,
    help="Local threads [default: all cores].",
)
@click.option(
    "--scheduler",
    default=None,
    metavar="ADDRESS",
    help="Run on this Dask scheduler (e.g. tcp://10.0.0.5:8786).",
)
@click.option(
    "--connect-timeout",
    type=TIME,
    default="5s",
    show_default=True,
    help="How long to try reaching --scheduler [s].",
)
@click.option("--quiet", "-q", is_flag=True, help="No progress.")
@click.option(
    "--overwrite", is_flag=True, help="Replace what -o (or --plot) holds instead of refusing."
)
@click.option(
    "--wait",
    is_flag=True,
    help="When another process is writing -o, wait for it (then read its atlas back) "
    "instead of refusing.",
)
@joint_options
@json_option
def atlas(
    p_nominal,
    delta_p,
    width,
    axis_items,
    output,
    plot_path,
    plot_at,
    workers,
    scheduler,
    connect_timeout,
    quiet,
    overwrite,
    wait,
    params_file,
    sets,
    as_json,
):
    """Limit cycles over a grid of settings (the paper's Fig. 2). Progress goes to stderr
    (a bar on a terminal, a line per tenth otherwise)."""
    import time

    from .sweep import atlas as run
    from .sweep import grid_points, summary

    joint = load_joint(params_file, sets)
    pn = parse_range(p_nominal, "Pa", "p_nominal")
    dp = parse_range(delta_p, "Pa", "delta_p")
    w = parse_range(width, "s", "width")
    axes = _axes(axis_items)
    grid_points(pn, dp, w, axes)  # refuses a grid too big to hold, before any work
    _check_plot(plot_path, overwrite)
    client = _connect(scheduler, connect_timeout) if scheduler else None
    if output:
        _KEPT_ON_INTERRUPT[0] = (
            f"the finished chunks are kept in {output}.partial/: the same command resumes"
        )
    t0 = time.perf_counter()
    try:
        ds = run(
            pn,
            dp,
            w,
            joint=joint,
            axes=axes,
            client=client,
            progress=not quiet and not as_json,
            store=output,
            workers=workers,
            overwrite=overwrite,
            wait=wait,
        )
    finally:
        if client is not None:
            client.close()
    wall = time.perf_counter() - t0
    slice_note = _plot_atlas_slice(ds, plot_path, plot_at, overwrite) if plot_path else None
    s = {**summary(ds), "wall_time_s": wall, "output": output, "plot": plot_path}
    if as_json:
        _echo_json(s)
        return
    _echo_atlas_summary(ds, s, wall)
    if output:
        read = ds.encoding.get("pamjoint_store") == "read"
        click.echo(
            f"read the finished atlas back from {output}" if read else f"wrote atlas to {output}"
        )
    if plot_path:
        click.echo(f"wrote plot to {plot_path}" + (f" ({slice_note})" if slice_note else ""))


def _plot_atlas_slice(ds, plot_path, plot_at, overwrite):
    """Draw Fig. 2 of the atlas (of its --plot-at slice when it has more dimensions) into
    plot_path; returns a note naming the slice drawn, or None."""
    from .plotting import plot_atlas, save_figure

    sel = _at(plot_at, ds)
    drawn = ds.sel(sel, method="nearest") if sel else ds
    extra = {d: 0 for d in drawn.dims if d not in ("p_nominal", "delta_p")}
    drawn = drawn.isel(extra)
    save_figure(plot_atlas(drawn), plot_path, overwrite=overwrite)
    sliced = [d for d in ds.dims if d not in ("p_nominal", "delta_p")]
    if not sliced:
        return None
    at = ", ".join(f"{d} = {format_value(drawn[d].item())}" for d in sliced)
    return f"the slice {at}; choose another with --plot-at"


def _echo_atlas_summary(ds, s, wall):
    """The atlas's grid, statuses and ranges in the working area, as text."""
    shape = " x ".join(f"{d} ({n})" for d, n in s["dims"].items()) or "one point"
    fixed = ", ".join(
        f"{k} = {format_value(v)} {ds[k].attrs.get('units', '')}".rstrip()
        for k, v in s["fixed"].items()
    )
    click.echo(
        f"Atlas over {shape}{', ' + fixed if fixed else ''}: {s['points']} points in {wall:.2f} s"
    )
    click.echo("  " + ", ".join(f"{n}: {c}" for n, c in s["status_counts"].items()))
    click.echo("In the working area:")
    click.echo(
        _table(
            [
                (k, "n/a" if lo is None else f"{lo:.4g} .. {hi:.4g}", s["units"][k])
                for k, (lo, hi) in s["ranges_in_working_area"].items()
            ]
        )
    )


if __name__ == "__main__":  # pragma: no cover
    main()


# --- continuation, envelope, robustness ---------------------------------------------------
@main.command("continue", short_help="Follow a branch of cycles along a parameter.")
@pulse_options
@click.option(
    "--parameter",
    required=True,
    help="What to vary: p_nominal, delta_p, width or a joint field (beta, mass, ...).",
)
@click.option(
    "--to",
    "stop",
    required=True,
    help="Where to stop, in the parameter's unit (SI unless given), e.g. 250kPa or 0.03.",
)
@click.option("--step", default=None, help="First step, in the parameter's unit; 1/50 of the way.")
@click.option(
    "--max-points",
    type=click.IntRange(2, 100000),
    default=2000,
    show_default=True,
    help="Most points on the branch.",
)
@plot_option("the branch (Theta_F against the parameter)")
@overwrite_option
@joint_options
@json_option
def continue_cmd(
    p_nominal,
    delta_p,
    width,
    parameter,
    stop,
    step,
    max_points,
    plot_path,
    overwrite,
    params_file,
    sets,
    as_json,
):
    """Pseudo-arclength continuation of the limit cycle from a setting as PARAMETER goes to
    --to, with its special points (fold, period doubling, grazing, working-area edge,
    p-max, run-away) located."""
    from .branch import continuation

    joint = load_joint(params_file, sets)
    unit = _parameter_unit(parameter)
    stop = parse_quantity(stop, unit, "--to")
    step = None if step is None else parse_quantity(step, unit, "--step")
    _check_plot(plot_path, overwrite)
    branch = continuation(
        Pulse(p_nominal, delta_p, width),
        parameter,
        stop,
        joint=joint,
        step=step,
        max_points=max_points,
    )
    if plot_path:
        branch.plot(save=plot_path, overwrite=overwrite)
    if as_json:
        _echo_json(branch.to_dict())
        return
    lam = branch.ds[parameter].values
    click.echo(
        f"Branch along {parameter} from {lam[0]:.8g} to {lam[-1]:.8g}: {len(branch)} points, "
        f"ends: {branch.end}"
    )
    rows = [(f"{p.kind} at {parameter}", f"{p.value:.10g}", "") for p in branch.special_points] or [
        ("special points", "none", "")
    ]
    click.echo(_table(rows))
    if plot_path:
        click.echo(f"wrote {plot_path}")


def _parameter_unit(parameter) -> str:
    """The SI unit of a continuation parameter: a pulse setting or a Joint field."""
    units = {"p_nominal": "Pa", "delta_p": "Pa", "width": "s"}
    if parameter in units:
        return units[parameter]
    spec = FIELDS.get(parameter)
    return "" if spec is None or spec.is_choice else spec.unit  # the branch names a bad one


def _pressure_range(flag, name, default, symbol):
    return click.option(
        flag, name, nargs=2, type=PRESSURE, default=default, show_default=True,
        help=f"{symbol} range [Pa]: LOW HIGH.",
    )  # fmt: skip


@main.command("envelope", short_help="The boundary curves of the cycles over (dP, P_N).")
@click.option("--width", type=TIME, default=0.1, show_default=True, help="Pulse width dt [s].")
@_pressure_range("--p-nominal", "pn_range", (1e4, 3.4e5), "P_N")
@_pressure_range("--delta-p", "dp_range", (1e4, 3e5), "dP")
@click.option(
    "--at",
    "at_pn",
    type=PRESSURE,
    multiple=True,
    help="Also print each boundary's dP at this P_N [Pa]. Repeatable.",
)
@plot_option("the boundary curves")
@overwrite_option
@joint_options
@json_option
def envelope_cmd(
    width, pn_range, dp_range, at_pn, plot_path, overwrite, params_file, sets, as_json
):
    """Slack onset, working-area edge and run-away as curves in the (dP, P_N) plane, traced
    by two-parameter continuation."""
    from .boundaries import BOUNDARIES, envelope

    joint = load_joint(params_file, sets)
    _check_plot(plot_path, overwrite)
    for pn in at_pn:  # before the work
        check_number("--at", pn, "Pa", high=joint.p_max)
    env = envelope(width, joint=joint, p_nominal=pn_range, delta_p=dp_range)
    at = {f"{pn:g}": {k: env.delta_p_at(k, pn) for k in BOUNDARIES} for pn in at_pn}
    if plot_path:
        env.plot(save=plot_path, overwrite=overwrite)
    if as_json:
        _echo_json({**env.to_dict(), "delta_p_at": at})
        return
    click.echo(
        f"Envelope at dt = {width:g} s over P_N {pn_range[0]:g}..{pn_range[1]:g} Pa, "
        f"dP {dp_range[0]:g}..{dp_range[1]:g} Pa"
    )
    rows = []
    for kind, pieces in env.curves.items():
        n = sum(len(c) for c in pieces)
        rows.append(
            (kind, f"{len(pieces)} piece(s), {n} points" if pieces else "not in the domain", "")
        )
    for pn, vals in at.items():
        for kind, v in vals.items():
            label = f"{kind} at P_N = {pn} Pa: dP"
            if math.isfinite(v):
                rows.append((label, f"{v:.10g}", "Pa"))
            else:
                rows.append((label, "none (the curve does not reach this P_N)", ""))
    click.echo(_table(rows))
    if plot_path:
        click.echo(f"wrote {plot_path}")


@main.command("robustness", short_help="Largest push, basin, sensitivity, first passage.")
@pulse_options
@click.option(
    "--noise",
    "dp_std",
    type=PRESSURE,
    default=1e4,
    show_default=True,
    help="Standard deviation of dP noise [Pa] for the mean first passage time.",
)
@click.option(
    "--basin",
    "basin_path",
    default=None,
    metavar="FILE",
    help="Draw the basin of attraction over (theta, P_AM) into this image file (.png, ...).",
)
@click.option(
    "--basin-cells",
    type=click.IntRange(2, 400),
    default=40,
    show_default=True,
    help="Cells of the basin's grid along each axis (with --basin).",
)
@overwrite_option
@joint_options
@json_option
def robustness_cmd(
    p_nominal,
    delta_p,
    width,
    dp_std,
    basin_path,
    basin_cells,
    overwrite,
    params_file,
    sets,
    as_json,
):
    """How hard a push the cycle survives and what brings it back."""
    from . import robustness as R
    from .limit_cycle import find_limit_cycle

    check_number("noise", dp_std, "Pa", high=1e6)  # before the work, by its option's name
    joint = load_joint(params_file, sets)
    _check_plot(basin_path, overwrite)
    cyc = find_limit_cycle(Pulse(p_nominal, delta_p, width), joint=joint)
    push = R.largest_push(cyc)
    d = {
        **push.to_dict(),
        "gait_sensitivity_norm": R.gait_sensitivity_norm(cyc),
        "mean_first_passage": R.mean_first_passage(cyc, dp_std),
        "noise_delta_p_std": dp_std,
    }
    if basin_path:
        from .plotting import plot_basin

        ds = R.basin(cyc, n=basin_cells)
        plot_basin(ds, save=basin_path, overwrite=overwrite)
        d["basin_area_fraction"] = ds.attrs["area_fraction"]
    if as_json:
        _echo_json(d)
        return
    click.echo(f"Robustness of the cycle at {_pulse_text(cyc.pulse)}")
    rows = [
        ("largest push survived", d["delta_omega"], "rad/s"),
        ("cycles to recover (to 1e-6 rad)", d["cycles_to_recover"], ""),
        ("a larger push ends", d["fate_beyond"], ""),
        ("push that stops the swing", d["stopping_push"], "rad/s"),
        ("gait sensitivity norm (width)", d["gait_sensitivity_norm"], ""),
        (
            f"mean first passage (dP noise {dp_std:g} Pa)",
            R.passage_text(d["mean_first_passage"], "cycles"),
            "",
        ),
    ]
    if basin_path:
        rows.append(("basin: share of the grid", d["basin_area_fraction"], ""))
    click.echo(_table(rows))
    if basin_path:
        click.echo(f"wrote {basin_path}")


# --- the rig ----------------------------------------------------------------------------
@main.group("rig", short_help="A real rig: run a session, simulate one, get the firmware.")
def rig():
    """Per-cycle control of a rig over a serial link (docs/rig.md)."""


def _rig_controller_option(f):
    from .control import CONTROLLERS

    return click.option(
        "--controller",
        type=click.Choice(list(CONTROLLERS)),
        default="deadbeat",
        show_default=True,
        help="The width law for each pulse (pamjoint.control).",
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
    from .outputs import check_output

    for path, opt in ((log, "--log"), (cycles_log, "--cycles-log")):
        if path:
            check_output(path, "csv", overwrite=overwrite, option=opt)


@rig.command("run", short_help="Serve a rig on a serial port, one width per swing.")
@pulse_options
@click.option("--port", required=True, help="The device's serial port, e.g. /dev/ttyACM0.")
@click.option("--duration", type=TIME, default=3600.0, show_default=True, help="Run length [s].")
@click.option(
    "--dead-time", type=TIME, default=0.005, show_default=True, help="Valve dead time [s]."
)
@_rig_controller_option
@_rig_logs
@click.option("--quiet", "-q", is_flag=True, help="No live status.")
@overwrite_option
@joint_options
@json_option
def rig_run(
    p_nominal, delta_p, width, port, duration, dead_time, controller, log, cycles_log, quiet,
    overwrite, params_file, sets, as_json,
):  # fmt: skip
    """Configure the device, start it, and answer each peak with the next pulse's width;
    Ctrl-C stops it cleanly (the valve is closed first)."""
    from .control import controller_for
    from .limit_cycle import find_limit_cycle
    from .rig import RigSession

    joint = load_joint(params_file, sets)
    _check_logs(log, cycles_log, overwrite)
    cyc = find_limit_cycle(Pulse(p_nominal, delta_p, width), joint=joint)
    ctl = controller_for(controller, cyc, joint=joint)
    session = RigSession(
        port, cyc, ctl, log=log, cycles_log=cycles_log, status=_live(quiet),
        dead_time=dead_time, overwrite=overwrite,
    )  # fmt: skip
    with session:
        session.configure()
        session.start()
        records = session.run(duration)
    d = {"cycles": len(records), "rejected_lines": session.rejected, "errors": session.errors}
    if as_json:
        _echo_json(d)
    else:
        rows = [
            ("cycles served", d["cycles"], ""),
            ("lines the host rejected", d["rejected_lines"], ""),
            ("device errors", ", ".join(map(str, d["errors"])) or "none", ""),
        ]
        click.echo(_table(rows))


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
@click.option("--duration", type=TIME, default=30.0, show_default=True, help="Real time [s].")
@click.option(
    "--seed",
    type=click.IntRange(0, 2**63 - 1),
    default=0,
    show_default=True,
    help="Seed of the sensor noise and the link's faults (the same seed, the same run).",
)
@_rig_logs
@click.option("--quiet", "-q", is_flag=True, help="No live status.")
@overwrite_option
@joint_options
@json_option
def rig_simulate(
    p_nominal, delta_p, width, controller, sample_rate, gyro_noise, dead_time, latency, jitter,
    drop, corrupt, push, push_time, duration, seed, log, cycles_log, quiet, overwrite,
    params_file, sets, as_json,
):  # fmt: skip
    """Run the host session and the device firmware against the joint model over a
    pseudo-terminal, in real time, and report how well the cycle is held."""
    from .rig import simulate_session

    joint = load_joint(params_file, sets)
    _check_logs(log, cycles_log, overwrite)
    out = simulate_session(
        Pulse(p_nominal, delta_p, width), controller=controller, duration=duration,
        joint=joint, log=log, cycles_log=cycles_log, status=_live(quiet or as_json),
        overwrite=overwrite,
        sample_rate=sample_rate, gyro_noise=gyro_noise, dead_time=dead_time,
        latency=latency, jitter=jitter, drop=drop, corrupt=corrupt, push=push,
        push_time=0.5 * duration if push_time is None else push_time, seed=seed,
    )  # fmt: skip
    out.pop("session")
    if as_json:
        _echo_json(out)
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
    rows = [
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
        ("lines the firmware rejected", r["rejected_lines"], ""),
        ("lines lost / damaged on the link", f"{r['lines_dropped']} / {r['lines_corrupted']}", ""),
        ("status", r["status"], ""),
    ]
    return _table(rows)


@rig.command("firmware", short_help="Write the device firmware (MicroPython) to a folder.")
@click.argument("folder", type=click.Path(file_okay=False))
@overwrite_option
def rig_firmware(folder, overwrite):
    """protocol.py, device.py, hal_board.py and main.py, to copy to the board (e.g. with
    mpremote cp)."""
    from importlib import resources
    from pathlib import Path

    from .outputs import check_output

    out = Path(folder)
    out.mkdir(parents=True, exist_ok=True)
    src = resources.files("pamjoint.rig.firmware")
    names = ("protocol.py", "device.py", "hal_board.py", "main.py")
    targets = [  # every file checked before any is written
        check_output(out / name, "firmware", overwrite=overwrite, option="folder") for name in names
    ]
    for name, target in zip(names, targets, strict=True):
        target.write_text(src.joinpath(name).read_text())
        click.echo(f"wrote {target}")
