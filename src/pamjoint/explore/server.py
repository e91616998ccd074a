"""The explorer's server: Bokeh's, on 127.0.0.1 only, one page per model."""

from __future__ import annotations

import errno
import socket
import sys

from ..errors import ParameterError
from ..model.joint import Joint, Pulse

DEFAULT_PORT = 5006
DEFAULT_PULSE = Pulse(1.5e5, 0.4e5, 0.1)
ADDRESS = "127.0.0.1"
SWITCH_INTERVAL_S = 1e-3  # how soon a thread waiting for the GIL gets it (serve's)
SESSION_LIFETIME_MS = 3000  # a closed tab's session (its state and threads) is freed after


def check_port(port) -> int:
    """The port, if it is one a server may listen on here and nothing else holds it."""
    if isinstance(port, bool) or not isinstance(port, int) or not 1 <= port <= 65535:
        raise ParameterError(f"--port must be an integer in 1 .. 65535, got {port!r}")
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        try:
            s.bind((ADDRESS, port))
        except OSError as exc:
            if exc.errno == errno.EADDRINUSE:
                raise ParameterError(
                    f"--port {port} is in use on {ADDRESS} (another server?); choose another "
                    "with --port N"
                ) from None
            if exc.errno == errno.EACCES:
                raise ParameterError(
                    f"--port {port} needs more rights than this user has (ports below 1024 "
                    "are reserved); choose one in 1024 .. 65535"
                ) from None
            raise ParameterError(f"--port {port} cannot be used: {exc.strerror}") from None
    return port


def make_server(port: int = DEFAULT_PORT, joint: Joint | None = None, warm=None, **kw):
    """A Bokeh server (not started) with the joint page at ``/`` and the walker's at
    ``/walker``, listening on 127.0.0.1:port only; ``warm`` (a
    :class:`pamjoint.explore.warmup.WarmUp`) tells the pages when their kernels are
    ready (None: they are taken to be)."""
    import xarray  # noqa: F401 - imported here, not first inside a page's thread
    from bokeh.application import Application
    from bokeh.application.handlers import FunctionHandler
    from bokeh.server.server import Server

    from . import joint_page, walker_page

    joint = Joint.paper() if joint is None else joint
    ready = None if warm is None else warm.ready
    apps = {
        "/": Application(FunctionHandler(joint_page.make_document(joint, DEFAULT_PULSE, ready))),
        "/walker": Application(FunctionHandler(walker_page.make_document(ready))),
    }
    origins = [f"{ADDRESS}:{port}", f"localhost:{port}"]
    return Server(
        apps,
        address=ADDRESS,
        port=port,
        allow_websocket_origin=origins,
        unused_session_lifetime_milliseconds=SESSION_LIFETIME_MS,
        check_unused_sessions_milliseconds=1000,
        **kw,
    )


def serve(port: int = DEFAULT_PORT, *, browser: bool = True, joint: Joint | None = None, say=None):
    """Serve the explorer until Ctrl-C; ``browser`` opens it in the default browser."""
    from .warmup import WarmUp

    say = say or (lambda line: print(line, file=sys.stderr, flush=True))
    port = check_port(port)
    # the page's update thread takes the GIL back from the map's within 1 ms (Python's
    # default 5 ms doubled an update's time while a map was computed); this process only
    sys.setswitchinterval(SWITCH_INTERVAL_S)
    warm = WarmUp(Joint.paper() if joint is None else joint, DEFAULT_PULSE)
    server = make_server(port, joint, warm)
    url = f"http://{ADDRESS}:{port}/"
    try:  # a Ctrl-C from here on, even before the loop runs, stops it the same way
        warm.start()
        server.start()
        say(f"pamjoint explore: serving {url} (the walker at {url}walker); Ctrl-C stops it")
        if browser:
            server.io_loop.add_callback(_open_browser, url, say)
        server.io_loop.start()
    except KeyboardInterrupt:
        pass
    finally:
        from .widgets import close_all

        server.stop()
        warm.stop()
        # the pages' answers dropped, their running jobs not waited for: on an empty cache
        # a job may wait for the compile, which Python's end no longer does (tiers)
        close_all(wait=False)
        say("pamjoint explore: stopped")


def _open_browser(url: str, say) -> None:
    import webbrowser

    try:
        opened = webbrowser.open(url)
    except webbrowser.Error:
        opened = False
    if not opened:
        say(f"pamjoint explore: no browser found here; open {url} in one")


class Background:
    """The explorer served from a thread of this process (a notebook, a test, a script
    that takes a screenshot); ``with Background() as url: ...`` stops it on leaving.

    Examples
    --------
    >>> import urllib.request
    >>> with Background() as url:
    ...     page = urllib.request.urlopen(url + "walker").read().decode()
    >>> "pneumatic walker" in page
    True
    """

    def __init__(self, port: int | None = None, joint: Joint | None = None, warm=None):
        self.port = _free_port() if port is None else check_port(port)
        self.joint = joint
        self.warm = warm  # a WarmUp whose events the pages wait for (None: no notice)
        self.server = None
        self.url = f"http://{ADDRESS}:{self.port}/"
        self._thread = None

    def start(self) -> str:
        import asyncio
        import threading

        ready = threading.Event()
        failed = []

        def run():
            asyncio.set_event_loop(asyncio.new_event_loop())
            try:
                self.server = make_server(self.port, self.joint, self.warm)
                self.server.start()
            except Exception as exc:  # noqa: BLE001 - raised again in the caller's thread
                failed.append(exc)
                ready.set()
                return
            ready.set()
            self.server.io_loop.start()

        self._thread = threading.Thread(target=run, name="pamjoint-explore", daemon=True)
        self._thread.start()
        ready.wait(120)
        if failed:
            raise failed[0]
        return self.url

    def sessions(self, path: str = "/") -> int:
        """How many sessions (open tabs, or closed ones not yet freed) the page has."""
        return len(self.server.get_sessions(path))

    def stop(self):
        from .widgets import close_all

        if self.server is not None:
            loop = self.server.io_loop
            loop.add_callback(self.server.stop)
            loop.add_callback(loop.stop)
            self._thread.join(30)
        close_all()

    def __enter__(self) -> str:
        return self.start()

    def __exit__(self, *exc):
        self.stop()


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind((ADDRESS, 0))
        return s.getsockname()[1]
