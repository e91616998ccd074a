"""The explorer in the browser."""

from __future__ import annotations

import click

from ._base import (
    joint_options,
    load_joint,
    main,
)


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
    from ..explore.server import check_port, serve

    check_port(port)  # before the joint is built: a busy port is said first
    serve(port, browser=not no_browser, joint=load_joint(params_file, sets))
