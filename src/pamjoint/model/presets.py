"""Presets of real parts: commercial muscles and two valves, each from its data sheet,
put on the paper's pendulum (or any joint) with :meth:`pamjoint.Joint.preset`.

Muscles are given by what a data sheet states: the inside diameter, the nominal length,
the theoretical force at zero contraction at one pressure, and the largest contraction
(where the force falls to zero). The Tondu-Lopez law (see :mod:`pamjoint.model.muscle`) meets
all four with a braid of radius ``r_0 = D/2`` at the nominal length:

- the force at zero contraction is ``pi r_0^2 p (3 cos^2 a_0 - 1)/sin^2 a_0``, so with
  ``q = F/(pi r_0^2 p)``: ``cos^2 a_0 = (q + 1)/(q + 3)``;
- the force vanishes at the contraction ``(1 - 1/(sqrt(3) cos a_0))/k``, which gives the
  end-effect factor ``k``;
- thread length ``b = L_N/cos a_0``, turns ``n = b sin a_0/(2 pi r_0)``, the muscle mounted
  at its nominal length (pre-elongation ``L_N - b/sqrt(3)``), volume ``pi r_0^2 L_N``, and
  ``p_max`` the data sheet's highest operating pressure.

Muscles known by their data sheet's force-contraction curves (``pamjoint/model/data/
festo-dmsp-*.csv``, each with its source) take the tabulated law of those curves
(:mod:`pamjoint.model.muscle_table`; contraction from the nominal length, so one sheet serves
every length of a size), keeping the braid geometry above for the volume and the
mounting: ``festo-dmsp-10-100``, ``festo-dmsp-10-200``, ``festo-dmsp-20-300``,
``festo-dmsp-40-400``. The older four-number preset ``festo-dmsp-10`` (the 100 mm
DMSP-10 under Tondu-Lopez, :func:`muscle_from_datasheet`) is retired: it missed its own
sheet's curves by a fifth of the largest force, and a name without a length cannot say
which muscle it is. Asked for, it is refused with a pointer to the presets by length
(:data:`RETIRED`).

Valves whose data sheets give only the standard nominal flow (6 bar in, 5 bar out) get
their sonic conductance from the ISO 6358 subsonic law with an assumed critical ratio of
0.3 (:func:`pamjoint.model.valve.sonic_conductance_from_nominal_flow`); where a data sheet gives
C and b, those are used as they are.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import ParameterError
from .valve import sonic_conductance_from_nominal_flow

__all__ = [
    "PRESETS",
    "Preset",
    "RETIRED",
    "muscle_from_curves",
    "muscle_from_datasheet",
    "names",
    "preset_fields",
    "valve_from_nominal_flow",
]


def muscle_from_datasheet(
    inner_diameter, nominal_length, force, at_pressure, max_contraction, max_pressure
) -> dict:
    """The Joint fields of a muscle from its data sheet (SI units; see the module text)."""
    r0 = 0.5 * inner_diameter
    q = force / (math.pi * r0 * r0 * at_pressure)
    cos_a = math.sqrt((q + 1.0) / (q + 3.0))
    sin_a = math.sqrt(1.0 - cos_a * cos_a)
    k = (1.0 - 1.0 / (math.sqrt(3.0) * cos_a)) / max_contraction
    b = nominal_length / cos_a
    return {
        "muscle_model": "tondu-lopez",
        "end_effect": k,
        "thread_length": b,
        "turns": b * sin_a / (2.0 * math.pi * r0),
        "pre_elongation": nominal_length - b / math.sqrt(3.0),
        "muscle_volume": math.pi * r0 * r0 * nominal_length,
        "p_max": max_pressure,
    }


DATA = Path(__file__).resolve().parent / "data"


def curves_file(size_mm: int) -> Path:
    """The force-contraction curves of the Festo DMSP of this inside diameter."""
    return DATA / f"festo-dmsp-{size_mm}.csv"


def muscle_from_curves(size_mm, nominal_length, force, max_contraction, max_pressure) -> dict:
    """The Joint fields of a Festo DMSP from its data sheet's curves: the tabulated law of
    :func:`curves_file` at this nominal length, the geometry of
    :func:`muscle_from_datasheet` (theoretical ``force`` at 6 bar) for the volume."""
    fields = muscle_from_datasheet(
        size_mm / 1000.0, nominal_length, force, 6e5, max_contraction, max_pressure
    )
    del fields["end_effect"]
    fields.update(
        muscle_model="tabulated",
        muscle_table=str(curves_file(size_mm)),
        nominal_length=nominal_length,
    )
    return fields


def valve_from_nominal_flow(nominal_flow_l_min, critical_ratio=0.3) -> dict:
    """The Joint fields of an ISO 6358 valve from its standard nominal flow [l/min]."""
    return {
        "valve": "iso6358",
        "sonic_conductance": sonic_conductance_from_nominal_flow(
            nominal_flow_l_min / 60e3, critical_ratio
        ),
        "critical_ratio": critical_ratio,
    }


@dataclass(frozen=True)
class Preset:
    """A real part: what it is, where its numbers come from, and the Joint fields."""

    name: str
    kind: str  # "muscle" or "valve"
    description: str
    source: str
    fields: dict = field(repr=False)


PRESETS = {
    p.name: p
    for p in (
        *(
            Preset(
                f"festo-dmsp-{size}-{round(1e3 * length)}",
                "muscle",
                f"Festo fluidic muscle DMSP-{size}, nominal length {1e3 * length:g} mm, from "
                f"its force-contraction curves",
                f"Festo data sheet 'Fluidic muscle DMSP': the force-contraction diagram at "
                f"0-{high / 1e5:g} bar (pamjoint/model/data/festo-dmsp-{size}.csv, digitised "
                f"points and their origin in its header), inside diameter {size} mm, "
                f"theoretical force {force:g} N at 6 bar, largest contraction 25 %",
                muscle_from_curves(size, length, force, 0.25, high),
            )
            for size, length, force, high in (
                (10, 0.100, 630.0, 8e5),
                (10, 0.200, 630.0, 8e5),
                (20, 0.300, 1500.0, 6e5),
                (40, 0.400, 6000.0, 6e5),
            )
        ),
        Preset(
            "festo-mha2",
            "valve",
            "Festo fast-switching 3/2-way solenoid valve MHA2-MS1H-3/2G-2",
            "Festo data sheet: standard nominal flow 100 l/min; critical ratio assumed 0.3",
            valve_from_nominal_flow(100.0),
        ),
        Preset(
            "festo-mh1",
            "valve",
            "Festo miniature 3/2-way solenoid valve MH1",
            "Festo data sheet 'Solenoid valves MH1, miniature': 10 l/min in the 3/2-way "
            "version; critical ratio assumed 0.3",
            valve_from_nominal_flow(10.0),
        ),
    )
}


# names no longer given, each with what to use instead
RETIRED = {
    "festo-dmsp-10": (
        "the four-number DMSP-10 preset is retired (it missed the data sheet's force-"
        "contraction curves by about a fifth of the largest force); use 'festo-dmsp-10-100' "
        "(the 100 mm muscle it stood for, from its curves) or 'festo-dmsp-10-200'"
    ),
}


def names() -> list[str]:
    """The preset names."""
    return list(PRESETS)


def preset_fields(*parts: str) -> dict:
    """The Joint fields the named parts set, e.g. ``preset_fields("festo-dmsp-10-200",
    "festo-mha2")``; at most one part of each kind (:meth:`pamjoint.Joint.preset` puts them
    on a joint).

    Examples
    --------
    >>> from pamjoint.model.presets import preset_fields
    >>> sorted(preset_fields("festo-mha2"))
    ['critical_ratio', 'sonic_conductance', 'valve']
    """
    import difflib

    if not parts:
        raise ParameterError(f"name at least one preset: {', '.join(PRESETS)}")
    seen = {}
    changes = {}
    for name in parts:
        if name in RETIRED:
            raise ParameterError(f"preset {name!r}: {RETIRED[name]}")
        if name not in PRESETS:
            close = difflib.get_close_matches(str(name), list(PRESETS), n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise ParameterError(f"preset must be one of {', '.join(PRESETS)}, got {name!r}{hint}")
        kind = PRESETS[name].kind
        if kind in seen:
            raise ParameterError(f"presets {seen[kind]!r} and {name!r} are both a {kind}")
        seen[kind] = name
        changes.update(PRESETS[name].fields)
    return changes
