"""The joint's parameters, its limit cycle and the settings for a wanted swing."""

from __future__ import annotations

import math

import click

from ..errors import OutcomeError, ParameterError
from ..model.joint import FIELDS, Pulse
from ..units import parse_quantity
from ..validate import check_number
from ._base import (
    AMPLITUDE,
    ANGLE,
    PRESSURE,
    TIME,
    animate_option,
    check_outputs,
    echo_json,
    joint_options,
    json_option,
    load_joint,
    main,
    multiplier_text,
    overwrite_option,
    pulse_options,
    say_written,
    text_table,
)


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
    from ..analysis.pneumatics import equivalent_time_constant, rise_time

    joint = load_joint(params_file, sets)
    p_nominal = check_number("p-nominal", p_nominal, "Pa", low=0.0, low_open=False, high=1e8)
    delta_p = check_number("delta-p", delta_p, "Pa", high=1e8)
    derived = joint.derived()
    derived["natural_frequency"] = joint.natural_frequency(p_nominal)
    derived["rise_time_10_90"] = rise_time(joint, p_nominal, delta_p)
    derived["equivalent_time_constant"] = equivalent_time_constant(joint, p_nominal, delta_p)
    if as_json:
        echo_json(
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
    click.echo(text_table(rows))
    click.echo(
        f"Derived (omega_B at P_N = {p_nominal:g} Pa; the pulsed muscle's pressure for a step "
        f"of {delta_p:g} Pa, held at theta = 0):"
    )
    click.echo(text_table([(k, v, _DERIVED_UNITS[k]) for k, v in derived.items()]))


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
    from ..analysis.pneumatics import preset_fit_error
    from ..model.presets import PRESETS

    errors = {n: preset_fit_error(n) for n in PRESETS}
    if as_json:
        echo_json(
            {
                n: {
                    "kind": p.kind,
                    "description": p.description,
                    "source": p.source,
                    "fields": p.fields,
                    **(
                        {"rms_force_error_n": errors[n][0], "rms_share_of_max_force": errors[n][1]}
                        if errors[n]
                        else {}
                    ),
                }
                for n, p in PRESETS.items()
            }
        )
        return
    for name, p in PRESETS.items():
        click.echo(f"{name} ({p.kind}): {p.description}")
        click.echo(f"    source: {p.source}")
        if errors[name]:
            rms, share = errors[name]
            click.echo(
                f"    against its size's data-sheet curves: RMS force error {rms:.3g} N = "
                f"{100 * share:.2g} % of the largest force"
            )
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
    from ..analysis.limit_cycle import find_limit_cycle

    joint = load_joint(params_file, sets)
    pulse = Pulse(p_nominal, delta_p, width)
    check_outputs(overwrite, animate=animate_path)
    try:
        cyc = find_limit_cycle(pulse, joint=joint, guess=guess)
    except OutcomeError as exc:
        if as_json:
            echo_json({**pulse.to_dict(), "status": exc.status, "reason": str(exc)})
        raise
    d = cyc.to_dict()
    if animate_path:
        d["animation"] = str(cyc.animate(animate_path, overwrite=overwrite, progress=True))
    if as_json:
        echo_json(d)
        return
    mult = ", ".join(multiplier_text(m) for m in d["multipliers"])
    click.echo(f"Limit cycle at P_N = {p_nominal:g} Pa, dP = {delta_p:g} Pa, dt = {width:g} s")
    click.echo(
        text_table(
            [
                ("amplitude Theta_F", d["amplitude_deg"], "deg"),
                ("period T_F", d["period_s"], "s"),
                ("multipliers", mult, ""),
                ("dominant multiplier", multiplier_text(d["multiplier"]), ""),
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
    say_written(("animation", d.get("animation")))


@main.command(short_help="Settings for a wanted amplitude and period.")
@click.option(
    "--amplitude", type=AMPLITUDE, required=True, help="Wanted peak angle [rad], e.g. 10deg."
)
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
    from ..analysis.inverse import inverse as solve_inverse

    joint = load_joint(params_file, sets)
    parts = around.split(",")
    if len(parts) != 2:
        raise ParameterError(f"--around takes P_N,DP (two pressures), got {around!r}")
    op = tuple(parse_quantity(v, "Pa", "--around") for v in parts)
    d = solve_inverse(math.degrees(amplitude), period, width, joint=joint, around=op, method=method)
    if as_json:
        echo_json(d)
        return
    click.echo(
        f"Settings for {d['requested_amplitude_deg']:g} deg and {period:g} s at dt = {width:g} s "
        f"({method}):"
    )
    click.echo(
        text_table(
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
