"""The command line's shared parts: the group with its error mapping, the quantity
types, the shared options, the joint from --preset/--params/--set, and output helpers.

Every quantity takes a unit (``150kPa``, ``100ms``, ``10deg``, ``20mm``, ``30deg/s``); a plain
number is in the SI unit its ``--help`` names. Bad input ends with one line on stderr and
exit code 2; a setting the model has no answer for with one line and exit code 1.
"""

from __future__ import annotations

import atexit
import json
import math
import os
import signal
import sys
import warnings

import click
import numpy as np

from ..errors import OutcomeError, PamjointError, ParameterError
from ..model.joint import FIELDS, Joint
from ..units import parse_quantity
from ..validate import check_number

EXIT_BAD_INPUT = 2
EXIT_NO_ANSWER = 1
EXIT_INTERNAL = 3


class QuantityParam(click.ParamType):
    """A number in ``unit`` or a quantity with a unit; with ``high``, at most that (in
    ``unit``), refused naming the option and the value as typed."""

    def __init__(self, unit: str, name: str, high: float | None = None, shown: str = ""):
        self.unit = unit
        self.name = name
        self.high = high
        self.shown = shown  # the bound as a user reads it, e.g. "180 deg"

    def convert(self, value, param, ctx):
        if isinstance(value, float):
            return value
        name = max(param.opts, key=len) if param is not None and param.opts else "value"
        return self.parse(value, name)

    def parse(self, value, name):
        """``value`` (text) in the SI unit, checked; errors name the option ``name``."""
        v = parse_quantity(value, self.unit, name)
        if self.high is not None and not 0.0 < v <= self.high:
            plain = (
                " (a plain number is in rad: write 10deg for degrees)" if self.unit == "rad" else ""
            )
            raise ParameterError(
                f"{name} must be > 0 and <= {self.shown or f'{self.high:g} {self.unit}'}, got "
                f"{value!r}{plain}"
            )
        return v


PRESSURE = QuantityParam("Pa", "pressure")
TIME = QuantityParam("s", "time")
ANGLE = QuantityParam("rad", "angle")
AMPLITUDE = QuantityParam("rad", "angle", high=math.pi, shown="180 deg (pi rad)")
RATE = QuantityParam("rad/s", "rate")
FREQUENCY = QuantityParam("Hz", "frequency")
GAIN = QuantityParam("s/rad", "gain")
LENGTH = QuantityParam("m", "length")


KEPT_ON_INTERRUPT = ["nothing was kept"]  # what Ctrl-C leaves: a command with a store says


def one_line(message: str) -> str:
    return " ".join(str(message).split())


class _Interrupted(Exception):
    """A Ctrl-C inside a command, past click (which would print an empty line first)."""


class _Group(click.Group):
    """Every failure as one line on stderr: exit 2 for bad input, 1 for no answer."""

    def invoke(self, ctx):
        try:
            return super().invoke(ctx)
        except KeyboardInterrupt as exc:
            raise _Interrupted from exc

    def main(self, args=None, prog_name=None, **kwargs):
        def show(message, category, filename, lineno, file=None, line=None):
            click.echo(f"pamjoint: warning: {one_line(message)}", err=True)

        code = 0
        with warnings.catch_warnings():
            warnings.simplefilter("default")  # a warning is a line, whatever the caller's filters
            # but not a file left to the collector (an interrupt inside an import leaves
            # importlib's): ignored as by Python's own filters, nothing a user can act on
            warnings.simplefilter("ignore", ResourceWarning)
            warnings.showwarning = show
            try:
                rv = super().main(args=args, prog_name=prog_name, standalone_mode=False, **kwargs)
                code = rv if isinstance(rv, int) else 0
            except click.exceptions.Exit as exc:
                code = exc.exit_code
            except click.UsageError as exc:
                hint = f" (see '{exc.ctx.command_path} --help')" if exc.ctx else ""
                click.echo(f"pamjoint: error: {one_line(exc.format_message())}{hint}", err=True)
                code = EXIT_BAD_INPUT
            except click.ClickException as exc:
                click.echo(f"pamjoint: error: {one_line(exc.format_message())}", err=True)
                code = exc.exit_code
            except OutcomeError as exc:
                click.echo(f"pamjoint: {one_line(exc)}", err=True)
                code = EXIT_NO_ANSWER
            except PamjointError as exc:
                click.echo(f"pamjoint: error: {one_line(exc)}", err=True)
                code = EXIT_BAD_INPUT
            except (click.Abort, KeyboardInterrupt, _Interrupted):
                click.echo(f"pamjoint: interrupted ({KEPT_ON_INTERRUPT[0]})", err=True)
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
                    f"pamjoint: internal error: {type(exc).__name__}: {one_line(exc)} "
                    "(please report it; PAMJOINT_DEBUG=1 shows the traceback)",
                    err=True,
                )
                code = EXIT_INTERNAL
        sys.exit(code)


def program():
    """The ``pamjoint`` program (its console script and ``python -m pamjoint``): the
    command; then, its work and its words done, a Ctrl-C while Python ends finishes the
    process at once with the command's exit code, and once the command's own exit
    handlers have run it is ignored. Left to its default, a Ctrl-C in the fifth of a
    second a first run's interpreter takes to end killed it (exit -2) after its answer."""
    atexit.register(signal.signal, signal.SIGINT, signal.SIG_IGN)  # runs after theirs
    try:
        main()
    except SystemExit as done:
        code = done.code if isinstance(done.code, int) else int(done.code is not None)
        signal.signal(signal.SIGINT, lambda *_: _end_now(code))
        raise


def _end_now(code: int):
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (AttributeError, OSError, ValueError):
            pass
    os._exit(code)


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
            joint = Joint.preset(*presets, base=joint)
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


def echo_json(obj):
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


def text_table(rows):
    """Rows of (label, value, unit) as aligned text."""
    w = max(len(r[0]) for r in rows)
    lines = []
    for label, value, unit in rows:
        if value is None or value == "" or (isinstance(value, float) and not math.isfinite(value)):
            value, unit = "–", ""  # no value: never a bare None or nan
        elif isinstance(value, float):
            value = f"{value:.6g}"
        lines.append(f"  {label:<{w}}  {value} {unit}".rstrip())
    return "\n".join(lines)


def say_written(*files):
    """One line for each file a command wrote: ``files`` are (what, path) pairs, a pair
    without a path (an option not given) is skipped."""
    for what, path in files:
        if path:
            click.echo(f"wrote {what} to {path}")


def check_outputs(
    overwrite=False, *, plot=None, animate=None, csv=None, toml=None, plot_option="--plot"
):
    """Every file a command will write (a figure, an animation, a CSV of samples, a joint's
    TOML), checked before any work: a known format, a folder that exists, nothing there
    pamjoint did not write (unless ``overwrite``)."""
    from ..outputs import check_animation_path, check_figure_path, check_output

    if plot:
        check_figure_path(plot, overwrite=overwrite, option=plot_option)
    if animate:
        check_animation_path(animate, overwrite=overwrite, option="--animate")
    if csv:
        check_output(csv, "csv", overwrite=overwrite, option="--csv")
    if toml:
        check_output(toml, "toml", overwrite=overwrite, option="-o")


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


SAMPLES_DRAWN = 100_000  # what a run only drawn keeps (the figure shows 8000 a line)
NOISE_FLOOR = 1e-12  # a multiplier below this is the integration's round-off, not a number


def multiplier_text(m) -> str:
    """A multiplier (a float or [re, im]) at the precision it holds: below 1e-12 it is
    round-off (the second multiplier of the paper's map is ~1e-8; 1e-322 is noise)."""
    if isinstance(m, list | tuple):
        if math.hypot(*m) < NOISE_FLOOR:
            return f"< {NOISE_FLOOR:g}"
        return f"{m[0]:.6g}{m[1]:+.6g}j"
    return f"< {NOISE_FLOOR:g}" if abs(m) < NOISE_FLOOR else f"{m:.6g}"


def pulse_text(p):
    return f"P_N = {p.p_nominal:g} Pa, dP = {p.delta_p:g} Pa, dt = {p.width:g} s"


def _unreachable(scheduler, exc) -> ParameterError:
    return ParameterError(
        f"--scheduler: cannot reach the Dask scheduler at {scheduler!r}: {one_line(exc)}"
    )


def connect_client(scheduler, timeout):
    from distributed import Client
    from distributed.comm import parse_address
    from distributed.comm.addressing import parse_host_port

    timeout = check_number("connect-timeout", timeout, "s", high=3600.0)
    try:  # an address without a port: a Client made for it never closes (its __del__
        # waits 20 s at the interpreter's end, then prints a traceback)
        scheme, where = parse_address(scheduler)
        if scheme in ("tcp", "tls"):
            parse_host_port(where)
    except ValueError as exc:
        raise _unreachable(scheduler, exc) from None
    try:
        # not the default scheduler: pamjoint hands the client over, and a client that
        # fails to start would leave dask's global setting pointing at it
        return Client(scheduler, timeout=timeout, set_as_default=False)
    except (OSError, TimeoutError, ValueError) as exc:
        import gc

        # the client that failed to start is finalised now: left to a later collection, its
        # __del__ can run inside the next Client's start and deadlock on dask's loop lock
        gc.collect()
        raise _unreachable(scheduler, exc) from None
