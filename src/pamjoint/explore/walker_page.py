"""The walker page: the pneumatic biped's gait for its pulse settings, the stick figure
walking, and the gait map (speed over ΔP and Δt) with the current point."""

from __future__ import annotations

import numpy as np
from bokeh.models import Button, ColumnDataSource, LinearColorMapper
from bokeh.plotting import figure

from ..errors import ParameterError
from ..joint import Pulse
from . import compute as C
from .widgets import (
    GREY,
    Entry,
    Latest,
    add_roots,
    escape,
    image_data,
    number,
    numbers_table,
    safely,
    template,
)

_NUMBERS = (
    ("speed", "speed", "m/s"),
    ("step length", "step_length", "m"),
    ("step period", "step_period", "s"),
    ("|largest multiplier|", "multiplier_modulus", ""),
    ("cost of transport", "cost_of_transport", ""),
    ("free air", "free_air", "NL/min"),
)
_SLIDERS = {
    "p_nominal": (5e4, 3e5, 1e3),
    "delta_p": (1e4, 2.5e5, 1e3),
    "width": (0.01, 0.25, 0.001),
}


class WalkerPage:
    """One browser tab's walker page."""

    def __init__(self, doc, walker, pulse: Pulse):
        self.doc = doc
        self.walker = walker
        self.pulse = pulse
        self.guess = None
        self.map_key = None
        self.frames = None
        self.frame = 0
        self.runner = Latest(doc)
        self._build()
        doc.add_periodic_callback(self._tick, int(1000 / C.FPS))
        doc.on_session_destroyed(lambda ctx: self.runner.close())
        self.request()

    def _build(self):
        self.settings = {
            name: Entry(
                C.label(name, getattr(self.pulse, name)),
                getattr(self.pulse, name),
                lambda text, n=name: C.parse_setting(n, text),
                lambda v, n=name: self._setting(n, v),
                slider=_SLIDERS[name],
            )
            for name in C.SETTINGS
        }
        from bokeh.models import Div

        self.status = Div(text="", styles={"font-size": "14px"})
        self.numbers = {name: number() for _, name, _ in _NUMBERS}
        self.play = Button(label="pause", width=80)
        self.play.on_click(self._toggle)
        ell = self.walker.leg_length
        self.fig_walk = figure(
            height=260,
            width=620,
            match_aspect=True,
            toolbar_location=None,
            x_range=(-1.6 * ell, 1.6 * ell),
            y_range=(-0.1 * ell, 1.2 * ell),
        )
        self.fig_walk.yaxis.axis_label = "height [m]"
        self.src_legs = ColumnDataSource({"x": [], "y": []})
        self.src_hip = ColumnDataSource({"x": [], "y": []})
        self.legs = self.fig_walk.line("x", "y", source=self.src_legs, color="black", width=3)
        self.fig_walk.scatter("x", "y", source=self.src_hip, size=12, color="#d62728")
        self.fig_walk.line([-100.0, 100.0], [0.0, 0.0], color="#555555")
        self.colours = LinearColorMapper(palette="Viridis256", nan_color=(0, 0, 0, 0))
        self.fig_map = figure(
            title="speed [m/s] (blank: no stable gait)",
            x_axis_label="ΔP [kPa]",
            y_axis_label="Δt [ms]",
            height=340,
            width=420,
            toolbar_location=None,
        )
        self.src_map = ColumnDataSource({"image": [], "x": [], "y": [], "dw": [], "dh": []})
        self.fig_map.image(
            "image",
            x="x",
            y="y",
            dw="dw",
            dh="dh",
            source=self.src_map,
            color_mapper=self.colours,
        )
        self.src_point = ColumnDataSource({"x": [], "y": []})
        self.fig_map.scatter(
            "x",
            "y",
            source=self.src_point,
            marker="cross",
            size=16,
            color="#e63946",
            line_width=3,
        )
        roots = {name: e.root for name, e in self.settings.items()}
        roots |= {"status": self.status, "play": self.play, "walk": self.fig_walk}
        roots |= {"gait_map": self.fig_map} | self.numbers
        add_roots(self.doc, roots)
        self.doc.title = "pamjoint explore: the pneumatic walker"
        self.doc.template = template(
            "pamjoint explore: the pneumatic walker on level ground",
            '<a href="/">the joint</a><a href="/walker">the pneumatic walker</a>',
            [
                [
                    (
                        "pulse settings",
                        "{{ root('p_nominal') }}{{ root('delta_p') }}{{ root('width') }}",
                    ),
                    ("the gait", "{{ root('status') }}" + numbers_table(_NUMBERS)),
                    ("gait map at this P_N", "{{ root('gait_map') }}"),
                ],
                [("the walk", "{{ root('walk') }}{{ root('play') }}")],
            ],
        )

    def _setting(self, name, value):
        self.settings[name].input.title = C.label(name, value)
        self.request()

    def request(self):
        s = {name: e.value for name, e in self.settings.items()}
        try:
            pulse = Pulse(s["p_nominal"], s["delta_p"], s["width"])
        except ParameterError as exc:
            self._show_failure(C.failure(exc))
            return
        self.pulse = pulse
        walker, guess = self.walker, self.guess
        self.runner.submit("fast", lambda: safely(C.walker_view, walker, pulse, guess), self._show)
        if pulse.p_nominal != self.map_key:
            self.map_key = pulse.p_nominal
            self.fig_map.title.text = "gait map: computing ..."
            self.runner.submit(
                "slow", lambda: safely(C.gait_map, walker, pulse.p_nominal), self._show_map
            )
        self.src_point.data = {"x": [pulse.delta_p / 1e3], "y": [pulse.width * 1e3]}

    def _show(self, view):
        if "numbers" not in view:
            self._show_failure(view)
            return
        self.guess = view["guess"]
        for name, div in self.numbers.items():
            div.text = view["numbers"][name]
        self.status.text = f"<b>{view['status']}</b>: {view['numbers']['sentence']}"
        self.frames = view["frames"]
        self.frame = 0
        self.legs.glyph.line_color = "black"
        self._tick()

    def _show_failure(self, view):
        sentence = f" ({view['sentence']})" if view.get("sentence") else ""
        self.status.text = (
            f"<b style='color:#b00020'>{view['status']}</b>{sentence}: "
            f"{escape(view['message'])}<br><i>the walk shows the last setting with a gait</i>"
        )
        for div in self.numbers.values():
            div.text = "–"
        self.legs.glyph.line_color = GREY

    def _show_map(self, view):
        if "speed" not in view:
            self.fig_map.title.text = f"gait map: {view['message']}"
            return
        v = view["speed"]
        x, y = view["delta_p_kpa"], view["width_ms"]
        finite = v[np.isfinite(v)]
        if finite.size:
            self.colours.low, self.colours.high = float(finite.min()), float(finite.max())
        self.src_map.data = image_data(v, x, y)
        self.fig_map.title.text = (
            f"speed [m/s] at P_N = {self.map_key / 1e3:g} kPa (blank: no stable gait)"
        )

    def _toggle(self):
        self.play.label = "play" if self.play.label == "pause" else "pause"

    def _tick(self):
        f = self.frames
        if f is None or (self.play.label == "play" and self.frame > 0):
            return
        i = self.frame % len(f["t"])
        self.frame = i + 1
        xs, ys = f["xs"][i], f["ys"][i]
        self.src_legs.data = {"x": list(xs), "y": list(ys)}
        self.src_hip.data = {"x": [xs[1]], "y": [ys[1]]}
        ell = f["leg"]
        self.fig_walk.x_range.start = xs[1] - 1.6 * ell
        self.fig_walk.x_range.end = xs[1] + 1.6 * ell


def make_document():
    """The Bokeh application's function for the walker page: the documented level-ground
    walker (docs/walking.md) at its pulse settings."""
    from ..walking import LEVEL_GROUND_PULSE, PneumaticWalker

    def build(doc):
        WalkerPage(doc, PneumaticWalker(), LEVEL_GROUND_PULSE)

    return build
