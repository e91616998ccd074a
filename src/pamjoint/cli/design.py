"""``pamjoint design``: the settings, fields and parts for a wanted swing at the least air
(or the most robustness), meeting the requirements."""

from __future__ import annotations

import math

import click

from ..errors import ParameterError
from ..model.joint import FIELDS
from ..units import parse_quantity
from ._base import (
    AMPLITUDE,
    PRESSURE,
    TIME,
    check_outputs,
    echo_json,
    joint_options,
    json_option,
    load_joint,
    main,
    overwrite_option,
    plot_option,
    say_written,
)


def _target(text, unit, name):
    """``10deg`` or ``9.5deg:10.5deg`` (a range) in ``unit`` (a unit, or a QuantityParam)."""
    if text is None:
        return None
    parts = str(text).split(":")
    if len(parts) > 2:
        raise ParameterError(f"{name} must be VALUE or LOW:HIGH, got {text!r}")
    if isinstance(unit, str):
        values = [parse_quantity(p, unit, name) for p in parts]
    else:
        values = [unit.parse(p, name) for p in parts]
    return values[0] if len(values) == 1 else tuple(values)


def _unit(name):
    from ..analysis.design import PULSE_SETTINGS, unit_of
    from ..model.walkers import PNEUMATIC_BOUNDS

    if name not in PULSE_SETTINGS and name not in FIELDS and name not in PNEUMATIC_BOUNDS:
        raise ParameterError(
            f"--free: {name!r} is no pulse setting (p_nominal, delta_p, width), Joint field "
            f"(`pamjoint params` lists them) or walker field"
        )
    return unit_of(name)


def _free(items) -> dict:
    out = {}
    for item in items:
        name, sep, rng = item.partition("=")
        lo, sep2, hi = rng.partition(":")
        if not sep or not sep2:
            raise ParameterError(f"--free takes NAME=LOW:HIGH, e.g. radius=10mm:30mm, got {item!r}")
        unit = _unit(name.strip())
        out[name.strip()] = (parse_quantity(lo, unit, name), parse_quantity(hi, unit, name))
    return out


def _choices(items) -> dict:
    from ..model import presets

    out = {}
    for item in items:
        group, sep, options = item.partition("=")
        if not sep or not options:
            raise ParameterError(
                f"--choose takes GROUP=A,B,..., e.g. valve=festo-mha2,festo-mh1 or "
                f"radius=12mm,18mm, got {item!r}"
            )
        group = group.strip()
        values = []
        for o in options.split(","):
            o = o.strip()
            if o in presets.names():
                values.append(o)
            elif group in FIELDS and not FIELDS[group].options:
                values.append(parse_quantity(o, FIELDS[group].unit, group))
            else:
                values.append(o)  # refused by design() with the presets listed
        out[group] = values
    return out


def _noise(text):
    if text is None:
        return None
    from ..analysis.robustness import NOISES

    name, sep, std = text.partition("=")
    if not sep or name not in NOISES:
        raise ParameterError(
            f"--noise takes SETTING=STD with SETTING one of {', '.join(NOISES)}, e.g. "
            f"delta_p=10kPa, got {text!r}"
        )
    return name, parse_quantity(std, NOISES[name], "--noise")


@main.command(short_help="Settings, fields and parts for a wanted swing at the least air.")
@click.option(
    "--amplitude",
    default=None,
    help="Wanted Theta_F [rad], e.g. 10deg, or a range 9deg:11deg (a plain number is rad, "
    "as for every angle).",
)
@click.option(
    "--walker",
    type=click.Choice(["pneumatic"]),
    default=None,
    help="Design the pneumatic walker's gait (its documented design) instead of a joint.",
)
@click.option(
    "--speed", default=None, help="A walker's wanted speed [m/s], e.g. 0.3m/s or 0.25:0.35."
)
@click.option("--step-length", default=None, help="A walker's wanted step length [m], e.g. 15cm.")
@click.option(
    "--period", default=None, help="Wanted T_F [s], e.g. 0.8s or 750ms:850ms; free if omitted."
)
@click.option(
    "--p-nominal", type=PRESSURE, default=None, help="Hold P_N at this [Pa] (free if omitted)."
)
@click.option(
    "--delta-p", type=PRESSURE, default=None, help="Hold dP at this [Pa] (free if omitted)."
)
@click.option("--width", type=TIME, default=None, help="Hold dt at this [s] (free if omitted).")
@click.option(
    "--free",
    "free_items",
    multiple=True,
    metavar="NAME=LOW:HIGH",
    help="Bounds of a pulse setting, or a Joint field made free, e.g. radius=10mm:30mm.",
)
@click.option(
    "--choose",
    "choose_items",
    multiple=True,
    metavar="GROUP=A,B",
    help="Discrete choices, every combination tried: presets (valve=festo-mha2,festo-mh1) "
    "or a field's values (radius=12mm,18mm,24mm). Repeatable.",
)
@click.option(
    "--minimize", default=None, help="free-air (default), air-per-cycle, pneumatic-power."
)
@click.option("--maximize", default=None, help="largest-push or mean-first-passage.")
@click.option(
    "--require",
    multiple=True,
    metavar="NAME>=VALUE",
    help="A requirement on a figure of the cycle (multiplier<=0.9, largest_push>=1.4rad/s, "
    "mean_first_passage>=1e6, ...). Repeatable.",
)
@click.option(
    "--noise",
    default=None,
    metavar="SETTING=STD",
    help="Noise of mean_first_passage, e.g. delta_p=10kPa.",
)
@click.option(
    "--pareto", default=None, metavar="NAME", help="Also trace the objective against this figure."
)
@click.option(
    "--pareto-points", type=int, default=6, show_default=True, help="Points of the front (3 .. 40)."
)
@plot_option("the Pareto front (needs --pareto)")
@click.option(
    "--workers", type=int, default=None, help="Threads for the choices (every core by default)."
)
@click.option(
    "--scheduler", default=None, metavar="ADDRESS", help="Solve the choices on this Dask scheduler."
)
@click.option("--quiet", is_flag=True, help="Do not say each SQP iteration on stderr.")
@overwrite_option
@joint_options
@json_option
def design(
    amplitude,
    walker,
    speed,
    step_length,
    period,
    p_nominal,
    delta_p,
    width,
    free_items,
    choose_items,
    minimize,
    maximize,
    require,
    noise,
    pareto,
    pareto_points,
    plot_path,
    workers,
    scheduler,
    quiet,
    overwrite,
    params_file,
    sets,
    as_json,
):
    """The least free air (or another objective) for a wanted swing, meeting every
    requirement; the physical limits (dt <= T_F/2, P_N + dP <= P_max, taut muscles inside
    the braid, a stable cycle) always hold. Exit 1 names a requirement that cannot be met
    and the best value reachable."""
    from ..analysis.design import design as solve_design

    amp = _target(amplitude, AMPLITUDE, "--amplitude")  # rad, as every angle; the design: deg
    if amp is not None:
        amp = tuple(map(math.degrees, amp)) if isinstance(amp, tuple) else math.degrees(amp)
    walker_obj = None
    if walker is not None:
        from ..model.walkers import PneumaticWalker

        walker_obj = PneumaticWalker()
    per = _target(period, "s", "--period")
    if plot_path is not None and pareto is None:
        raise ParameterError("--plot draws the Pareto front: give --pareto NAME too")
    check_outputs(overwrite, plot=plot_path)
    if walker is not None and (params_file or sets):
        raise ParameterError(
            "--walker designs the documented walker: --params and --set "
            "change a joint; make its fields free with --free instead"
        )
    joint = load_joint(params_file, sets) if walker is None else None
    fixed = {
        k: v
        for k, v in (("p_nominal", p_nominal), ("delta_p", delta_p), ("width", width))
        if v is not None
    }
    client = None
    if scheduler is not None:
        from ._base import connect_client

        client = connect_client(scheduler, 10.0)
    d = solve_design(
        amp,
        per,
        speed=_target(speed, "m/s", "--speed"),
        step_length=_target(step_length, "m", "--step-length"),
        walker=walker_obj,
        joint=joint,
        minimize=minimize,
        maximize=maximize,
        require=require,
        free=_free(free_items),
        fixed=fixed,
        choices=_choices(choose_items),
        noise=_noise(noise),
        pareto=pareto,
        pareto_points=pareto_points,
        workers=workers,
        client=client,
        progress=not quiet and not as_json,
    )
    if plot_path is not None:
        d.plot_front(save=plot_path, overwrite=overwrite)
    if as_json:
        echo_json(d.to_dict())
    else:
        click.echo(d.text())
        if d.front is not None:
            click.echo(f"Pareto front ({pareto} against {d.objective}):")
            for row in d.front:
                click.echo(f"  {pareto} {row[pareto]:.6g}: {d.objective} {row[d.objective]:.6g}")
    if plot_path is not None:
        say_written(("the Pareto front", plot_path))
