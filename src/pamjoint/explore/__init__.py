"""``pamjoint explore``: the joint and the pneumatic walker live in the browser.

A Bokeh server on 127.0.0.1 holds each tab's state and calls the package's functions;
the page only shows what it is sent. ``/`` is the joint page, ``/walker`` the walker's.
See ``docs/explore.md``.

Examples
--------
>>> from pamjoint.explore import check_port
>>> check_port(70000)
Traceback (most recent call last):
    ...
pamjoint.errors.ParameterError: --port must be an integer in 1 .. 65535, got 70000
"""

from .server import DEFAULT_PORT, check_port, make_server, serve

__all__ = ["DEFAULT_PORT", "check_port", "make_server", "serve"]
