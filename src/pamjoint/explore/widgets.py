"""The parts both pages are built of: a runner that keeps only the newest computation, an
input with its error beside it, and the page template that gives every part its id.

Bokeh draws each part inside a shadow root; the template wraps each in a ``<div>`` whose
id names it (``p_nominal``, ``amplitude``, ...), so a browser test finds it by id and
reads or types inside that element's shadow root.
"""

from __future__ import annotations

import logging
import threading
import weakref
from concurrent.futures import ThreadPoolExecutor

from bokeh.models import Column, Div, Slider, TextInput

from ..errors import PamjointError
from .compute import failure

GREY = "#9a9a9a"
ERROR_STYLE = {"color": "#b00020", "font-size": "12px", "min-height": "14px"}


_RUNNERS = weakref.WeakSet()  # every page's runner, closed when the server stops


class Latest:
    """Runs one job at a time per ``kind`` on a thread of its own and hands the result to
    ``apply`` on the page's thread. A newer request of the same kind replaces an older one
    still waiting, and the result of a job that a newer one superseded is dropped: the
    page shows only answers to its latest input."""

    def __init__(self, doc, kinds=("fast", "slow")):
        self.doc = doc
        self.closed = False
        self._lock = threading.Lock()
        self._serial = dict.fromkeys(kinds, 0)
        self._pool = {k: ThreadPoolExecutor(1, thread_name_prefix=f"explore-{k}") for k in kinds}
        _RUNNERS.add(self)

    def submit(self, kind, fn, apply):
        with self._lock:
            self._serial[kind] += 1
            serial = self._serial[kind]

        def job():
            if self._superseded(kind, serial):
                return  # a newer input came while this one waited
            result = fn()
            if not self._superseded(kind, serial):
                self.doc.add_next_tick_callback(lambda: self._apply(kind, serial, apply, result))

        self._pool[kind].submit(job)

    def _superseded(self, kind, serial):
        with self._lock:
            return self.closed or serial != self._serial[kind]

    def _apply(self, kind, serial, apply, result):
        if not self._superseded(kind, serial):
            apply(result)

    def close(self, wait=False):
        """Drop every waiting job and every pending result (the tab was closed); with
        ``wait``, until the running ones end."""
        with self._lock:
            self.closed = True
        for pool in self._pool.values():
            pool.shutdown(wait=wait, cancel_futures=True)


def close_all(wait=True):
    """Close every page's runner (the server stops); with ``wait``, until its running
    job ends."""
    for runner in list(_RUNNERS):
        runner.close(wait=wait)


class Entry:
    """A text input for one quantity, its error shown beside it, and optionally a slider
    that moves the same value. ``parse(text) -> value`` raises a pamjoint error for bad
    input; ``changed(value)`` is called with each good value."""

    def __init__(self, title, value, parse, changed, text=None, slider=None, width=240):
        self.parse = parse
        self.changed = changed
        self.value = value
        self.input = TextInput(title=title, value=text if text is not None else f"{value:g}")
        self.input.width = width
        self.error = Div(text="", styles=ERROR_STYLE, width=width)
        self.slider = None
        children = [self.input]
        if slider is not None:
            start, end, step = slider
            clipped = min(max(value, start), end)
            self.slider = Slider(
                start=start, end=end, step=step, value=clipped, show_value=False, width=width
            )
            self.slider.on_change("value", self._slid)
            children.append(self.slider)
        children.append(self.error)
        self.root = Column(*children)
        self.input.on_change("value", self._typed)
        self._quiet = False

    def _typed(self, attr, old, new):
        if self._quiet:
            return
        try:
            value = self.parse(new)
        except PamjointError as exc:
            self.error.text = escape(exc)
            return
        self.error.text = ""
        self.value = value
        if self.slider is not None:
            self._set_quietly(slider=value)
        self.changed(value)

    def _slid(self, attr, old, new):
        if self._quiet:
            return
        self.error.text = ""
        self.value = float(new)
        self._set_quietly(text=f"{self.value:g}")
        self.changed(self.value)

    def set(self, value, text=None):
        """Show ``value`` without calling ``changed``."""
        self.value = value
        self.error.text = ""
        self._set_quietly(text=text if text is not None else f"{value:g}", slider=value)

    def _set_quietly(self, text=None, slider=None):
        self._quiet = True
        try:
            if text is not None:
                self.input.value = text
            if slider is not None and self.slider is not None:
                self.slider.value = min(max(slider, self.slider.start), self.slider.end)
        finally:
            self._quiet = False


def escape(text) -> str:
    """Text shown as HTML, as typed."""
    return str(text).replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")


def safely(fn, *args):
    """``fn(*args)``, any exception turned into a status (a page never shows a traceback;
    the server's log keeps one that is not pamjoint's own)."""
    try:
        return fn(*args)
    except Exception as exc:  # noqa: BLE001 - shown on the page as one line
        if not isinstance(exc, PamjointError):
            logging.getLogger("pamjoint.explore").exception("computing the page failed")
        return failure(exc)


def number() -> Div:
    """A Div that shows one number of the page."""
    return Div(text="–", styles={"font-family": "monospace", "font-size": "15px"})


_CSS = """
<style>
  body { font-family: sans-serif; margin: 12px 18px; color: #222; }
  h1 { font-size: 20px; margin: 4px 0 2px 0; }
  nav a { margin-right: 14px; }
  .row { display: flex; flex-wrap: wrap; gap: 18px; align-items: flex-start; }
  .panel { border: 1px solid #ddd; border-radius: 6px; padding: 8px 10px; }
  .panel h2 { font-size: 14px; margin: 2px 0 6px 0; color: #444; }
  table.numbers td { padding: 2px 8px 2px 0; vertical-align: middle; }
  table.numbers td.unit { color: #666; font-size: 13px; }
  #status { min-height: 22px; }
</style>
"""


def template(title: str, nav: str, sections) -> str:
    """The page: a heading, links to the other pages and rows of panels; ``sections`` is
    a list of rows, each a list of (heading, body) where body is HTML in which
    ``{{ root('name') }}`` places the part of that name inside ``<div id="name">``."""
    rows = []
    for row in sections:
        panels = "".join(
            f'<div class="panel"><h2>{heading}</h2>{body}</div>' for heading, body in row
        )
        rows.append(f'<div class="row">{panels}</div>')
    body = "\n".join(rows)
    return (
        "{% block postamble %}" + _CSS + "{% endblock %}\n"
        "{% block contents %}\n"
        '{% macro root(name) %}<div id="{{ name }}">{{ embed(roots[name]) }}</div>{% endmacro %}\n'
        f"<h1>{title}</h1><nav>{nav}</nav>\n{body}\n"
        "{% endblock %}"
    )


def numbers_table(rows) -> str:
    """HTML of a table of (label, root name, unit) rows for :func:`template`."""
    cells = "".join(
        f"<tr><td>{label}</td><td>{{{{ root('{name}') }}}}</td><td class=\"unit\">{unit}</td></tr>"
        for label, name, unit in rows
    )
    return f'<table class="numbers">{cells}</table>'


def image_data(z, x, y) -> dict:
    """An image glyph's data for values z[j, i] at the cell centres x[i], y[j] (evenly
    spaced): the image spans the cells' edges."""
    dx, dy = x[1] - x[0], y[1] - y[0]
    return {
        "image": [z],
        "x": [x[0] - 0.5 * dx],
        "y": [y[0] - 0.5 * dy],
        "dw": [x[-1] - x[0] + dx],
        "dh": [y[-1] - y[0] + dy],
    }


def add_roots(doc, roots: dict):
    """Add each part as a root of the document under its name."""
    for name, model in roots.items():
        model.name = name
        doc.add_root(model)
