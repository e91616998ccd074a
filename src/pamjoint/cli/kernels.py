"""The kernels compiled ahead of use."""

from __future__ import annotations

import click

from ..kernels import PLANTS
from ._base import KEPT_ON_INTERRUPT, main, text_table


@main.command("compile", short_help="Compile the numerical kernels into numba's cache, ahead.")
@click.argument("plants", nargs=-1, type=click.Choice(list(PLANTS)), metavar="[PLANT]...")
def compile_cmd(plants):
    """Compile the kernels of each PLANT (joint, simplest, pneumatic, kneed; all of them by
    default) into numba's cache, so that later runs load them: a first call then answers
    at compiled speed at once (a lab machine before a session, a container image, a CI job
    before its tests). What the cache has already is loaded, not compiled again."""
    from ..kernels import compile_kernels

    KEPT_ON_INTERRUPT[0] = "the kernels compiled before it stay in the cache"
    seconds = compile_kernels(plants or None)
    click.echo(text_table([(PLANTS[name][0], f"{s:.1f}", "s") for name, s in seconds.items()]))
