"""Commands over files: the reproduction, fits to a rig's records, a model beside a record."""

from __future__ import annotations

import click

from ..model import muscle
from ..model.joint import FIELDS, Pulse
from ._base import (
    LENGTH,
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
    pulse_options,
    say_written,
    text_table,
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
    from ..report import reproduce as run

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
        echo_json({"output": output, "comparison": rows})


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
@click.option(
    "--free-from",
    type=TIME,
    default=None,
    help="Fit only the record from this time on [s] (the stretch that swings free).",
)
@click.option("--free-to", type=TIME, default=None, help="... up to this time [s].")
@_toml_output
@overwrite_option
@joint_options
@json_option
def fit_damping_cmd(
    file, p_nominal, free_from, free_to, output, overwrite, params_file, sets, as_json
):
    """Fit the damping ratio beta to a free swing (time_s, theta_rad and/or omega_rad_s).
    A record whose p_activation_pa shows the valve opening (a pulsed run) is refused
    unless --free-from / --free-to say which stretch swings free."""
    from ..analysis.identify import fit_damping

    joint = load_joint(params_file, sets)
    check_outputs(overwrite, toml=output)
    free = None if free_from is None and free_to is None else (free_from, free_to)
    fit = fit_damping(file, p_nominal, joint=joint, free=free)
    _save_fitted(fit, output, f"fit-damping {file}", overwrite)
    if as_json:
        echo_json({**fit.to_dict(), "output": output})
        return
    click.echo(f"Damping fitted to {file} at P_N = {p_nominal:g} Pa:")
    click.echo(
        text_table(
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
    say_written(("parameters", output))


@main.command("fit-muscle", short_help="Fit the muscle law to a stretch test.")
@click.argument("file", type=click.Path(dir_okay=False))
@click.option(
    "--model",
    type=click.Choice([*muscle.names(), "auto"]),
    default=None,
    help="The muscle law to fit [default: the joint's]: each fits its own coefficients "
    "(chou-hannaford thread_length and turns, tondu-lopez also end_effect; `pamjoint "
    "params` lists every law's), tabulated takes the file's own force surface; auto fits "
    "every law and keeps "
    "the one with the smallest RMS force error once each coefficient is paid for "
    "(Schwarz's criterion).",
)
@click.option(
    "--free",
    default=None,
    help="The parameters to fit, comma separated [default: all the law has].",
)
@click.option(
    "--nominal-length",
    type=LENGTH,
    default=None,
    help="The muscle's nominal (free) length [m], e.g. 300mm (default: the joint's "
    "nominal_length): where a law's contraction is counted from, and needed when the "
    "file gives "
    "contraction instead of length_m.",
)
@_toml_output
@plot_option("the record and each law's force against length, a colour per pressure")
@overwrite_option
@joint_options
@json_option
def fit_muscle_cmd(
    file, model, free, nominal_length, output, plot_path, overwrite, params_file, sets, as_json
):
    """Fit a muscle law to a stretch test (length_m or contraction, pressure_pa, force_n)."""
    from ..analysis.identify import fit_muscle

    joint = load_joint(params_file, sets)
    check_outputs(overwrite, toml=output, plot=plot_path)
    names = None if free is None else [f.strip() for f in free.split(",") if f.strip()]
    fit = fit_muscle(file, joint=joint, model=model, free=names, nominal_length=nominal_length)
    _save_fitted(fit, output, f"fit-muscle {file}", overwrite)
    if plot_path:
        fit.plot(save=plot_path, overwrite=overwrite)
    if as_json:
        echo_json({**fit.to_dict(), "output": output})
        return
    click.echo(f"Muscle parameters ({fit.model}) fitted to {file}:")
    if fit.joint.nominal_length != joint.nominal_length:
        click.echo(
            f"  (a {fit.joint.nominal_length:g} m muscle, mounted at its nominal length: the "
            f"joint's {joint.nominal_length:g} m muscle's thread, "
            f"pre-elongation and volume scaled by "
            f"{fit.joint.thread_length / joint.thread_length:.4g})"
        )
    rows = [(k, v, FIELDS[k].unit) for k, v in fit.values.items()]
    rows += [
        (f"{k} 95 % interval", f"{lo:.5g} .. {hi:.5g}", FIELDS[k].unit)
        for k, (lo, hi) in fit.ci95.items()
    ]
    rows.append(("mean relative force error", f"{100 * fit.mean_relative_error:.2f} %", ""))
    for name, f in (fit.candidates or {fit.model: fit}).items():
        chosen = " (kept)" if fit.candidates and name == fit.model else ""
        rows.append(
            (
                f"RMS force error, {name}{chosen}",
                f"{f.rms_force_error_n:.4g} N = {100 * f.rms_share:.2f} % of the largest "
                f"force ({f.max_force_n:.4g} N)",
                "",
            )
        )
    click.echo(text_table(rows))
    for name, why in fit.failed.items():
        click.echo(f"  not fitted, {name}: {why}")
    say_written(("parameters", output), ("plot", plot_path))


@main.command("compare", short_help="The model beside a measured pulsed run.")
@click.argument("file", type=click.Path(dir_okay=False))
@pulse_options
@plot_option("model and measurement")
@overwrite_option
@joint_options
@json_option
def compare_cmd(file, p_nominal, delta_p, width, plot_path, overwrite, params_file, sets, as_json):
    """The model beside a measured pulsed run (time_s, theta_rad and/or omega_rad_s)."""
    from ..analysis.compare import compare

    joint = load_joint(params_file, sets)
    check_outputs(overwrite, plot=plot_path)
    cmp = compare(file, Pulse(p_nominal, delta_p, width), joint=joint)
    if plot_path:
        cmp.plot(save=plot_path, overwrite=overwrite)
    d = cmp.to_dict()
    if as_json:
        echo_json(d)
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
        click.echo(text_table(rows))
    say_written(("plot", plot_path))


def _save_fitted(fit, output, command, overwrite):
    """The fitted joint as TOML at ``output`` (if given), saying which command made it."""
    if output:
        fit.joint.to_toml(output, comment=f"fitted by pamjoint {command}", overwrite=overwrite)
