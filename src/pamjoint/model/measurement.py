"""Measurement files: what a rig records, read and checked line by line.

Measurement files are CSV with a header; the unit is part of each column's name:

- free swing (unactuated, both muscles at P_N): ``time_s`` and ``theta_rad`` and/or
  ``omega_rad_s`` (a ``p_activation_pa`` column, as a rig session logs it, is ignored);
- stretch test (quasi-static): ``length_m`` (the muscle's absolute length) or
  ``contraction`` (with the muscle's nominal length), ``pressure_pa``, ``force_n``;
- pulsed run: ``time_s``, ``theta_rad`` and/or ``omega_rad_s``, optionally
  ``p_activation_pa`` and ``p_supply_pa`` (what :meth:`Trajectory.to_csv` writes).

Every error names the file, the line and the column. :mod:`pamjoint.analysis.identify` fits the
models to them.
"""

from __future__ import annotations

import csv
import difflib
import math
from dataclasses import dataclass

import numpy as np

from ..errors import ParameterError
from ..validate import check_path, format_value

__all__ = ["COLUMNS", "KINDS", "Measurement", "MeasurementError", "load"]

KINDS = {
    "free_swing": {
        "required": ("time_s",),
        "one_of": ("theta_rad", "omega_rad_s"),
        "optional": ("p_activation_pa",),  # a rig's log has it (constant: not used)
        "min_rows": 20,
    },
    "stretch_test": {
        "required": ("pressure_pa", "force_n"),
        "one_of": ("length_m", "contraction"),  # contraction: with the nominal length
        "optional": (),
        "min_rows": 5,
    },
    "pulsed_run": {
        "required": ("time_s",),
        "one_of": ("theta_rad", "omega_rad_s"),
        "optional": ("p_activation_pa", "p_supply_pa"),
        "min_rows": 20,
    },
}


class MeasurementError(ParameterError):
    """A measurement file that cannot be used; the message names file, column and line."""


@dataclass(frozen=True)
class Measurement:
    """Columns of a measurement by name (SI units, as in the file's header): what
    :func:`load` reads and :mod:`pamjoint.analysis.synthetic` makes.

    Parameters
    ----------
    kind : str
        ``free_swing``, ``stretch_test`` or ``pulsed_run``.
    columns : dict
        Column name -> 1-D array, each a column of the documented formats
        (``docs/files.md``).
    source : str
        Where it came from (a file's path, ``<synthetic>``), named in messages.

    Examples
    --------
    >>> import pamjoint as pj
    >>> m = pj.synthetic.free_swing(seed=1)
    >>> m.kind, sorted(m.columns), len(m)
    ('free_swing', ['theta_rad', 'time_s'], 1600)
    """

    kind: str
    columns: dict
    source: str = "<memory>"

    def __getitem__(self, name):
        return self.columns[name]

    def __contains__(self, name):
        return name in self.columns

    def __len__(self):
        return len(next(iter(self.columns.values())))

    def to_csv(self, path, *, overwrite: bool = False) -> None:
        """Write in the file format :func:`load` reads; an existing file pamjoint did not
        write is replaced only with ``overwrite``."""
        from ..outputs import csv_header, writing

        path = check_path("path", path)
        names = list(self.columns)
        data = np.column_stack([self.columns[n] for n in names])
        header = csv_header(names, f"a {self.kind} measurement")
        with writing(path, "csv", overwrite=overwrite, option="csv") as tmp:
            np.savetxt(tmp, data, delimiter=",", header=header, comments="", fmt="%.12g")


# column -> (lower bound, upper bound, lower bound open?): what a rig can measure
COLUMNS = {
    "time_s": (-1e7, 1e7, False),
    "theta_rad": (-math.pi, math.pi, False),
    "omega_rad_s": (-1e3, 1e3, False),
    "p_activation_pa": (-1.2e5, 1e8, False),
    "p_supply_pa": (-1.2e5, 1e8, False),
    "length_m": (0.0, 10.0, True),
    "contraction": (-1.0, 1.0, False),  # (l_N - L)/l_N, negative stretched
    "pressure_pa": (0.0, 1e8, False),  # gauge: 0 is the rubber's own force
    "force_n": (-1e6, 1e6, False),
}


# a column whose values say it is in another unit: (test, what it looks like)
_PLAUSIBLE_SAMPLE_INTERVAL = 0.5  # s: a joint that swings in about a second is sampled faster
_PLAUSIBLE_LENGTH = 2.0  # m: no McKibben muscle of a joint is longer
_PLAUSIBLE_PRESSURE = 1000.0  # Pa: a pressure column whose largest value is below is not Pa
# force per pascal over the length squared, F/(P L^2): a McKibben muscle's pulls with a few
# times its cross-section, 2e-3 .. 0.1 of L^2 for muscles 1 % .. 10 % as wide as long
_PLAUSIBLE_FORCE_AREA = 1e-4
_UNIT_HINTS = {  # column -> a unit its values may be in, and how to convert
    "theta_rad": "deg (multiply by pi/180)",
    "omega_rad_s": "deg/s (multiply by pi/180)",
    "time_s": "ms (divide by 1000)",
    "length_m": "mm (divide by 1000)",
    "contraction": "% (divide by 100)",
}


def _check_units(name, columns):
    """Refuse a record whose values say they are in another unit than the column's name,
    naming the column and the likely unit (each check a bound no real record of a joint
    crosses)."""
    t = columns.get("time_s")
    if t is not None and t.size > 1:
        dt = float(np.median(np.diff(t)))
        if dt > _PLAUSIBLE_SAMPLE_INTERVAL:
            raise MeasurementError(
                f"{name}, column time_s: the samples are {format_value(dt)} s apart (a joint "
                f"is sampled at least every {_PLAUSIBLE_SAMPLE_INTERVAL:g} s): is the time in "
                f"ms? time_s holds seconds (divide by 1000)"
            )
    for col in ("pressure_pa", "p_activation_pa", "p_supply_pa"):
        p = columns.get(col)
        if p is not None and p.size and 0.0 < np.max(np.abs(p)) < _PLAUSIBLE_PRESSURE:
            raise MeasurementError(
                f"{name}, column {col}: the largest pressure is {format_value(np.max(np.abs(p)))}"
                f" Pa (a muscle works at 1e4-1e6 Pa): is it in bar or kPa? {col} holds pascals "
                f"(1 bar = 1e5 Pa)"
            )
    length = columns.get("length_m")
    if length is not None and np.max(length) > _PLAUSIBLE_LENGTH:
        raise MeasurementError(
            f"{name}, column length_m: a muscle {format_value(float(np.max(length)))} m long "
            f"(no joint's muscle is over {_PLAUSIBLE_LENGTH:g} m): is it in mm? length_m holds "
            f"metres (divide by 1000)"
        )


def _check_header(name, header, kind, spec):
    known = (*spec["required"], *spec["one_of"], *spec["optional"])
    for h in header:
        if h not in known:
            close = difflib.get_close_matches(h, known, n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise MeasurementError(
                f"{name}, line 1: unknown column {h!r}{hint}; a {kind} file has columns "
                f"{', '.join(known)}"
            )
    for r in spec["required"]:
        if r not in header:
            raise MeasurementError(
                f"{name}, line 1: missing column {r!r} (a {kind} needs "
                f"{', '.join(spec['required'])})"
            )
    if spec["one_of"] and not any(c in header for c in spec["one_of"]):
        raise MeasurementError(
            f"{name}, line 1: a {kind} needs a column {' or '.join(spec['one_of'])}"
        )
    if len(set(header)) != len(header):
        raise MeasurementError(f"{name}, line 1: a column name appears twice")


def _value(name, lineno, col, cell):
    text = cell.strip()
    try:
        v = float(text)
    except ValueError:
        raise MeasurementError(
            f"{name}, line {lineno}, column {col}: not a number: {text!r}"
        ) from None
    lo, hi, lo_open = COLUMNS[col]
    if not math.isfinite(v) or v > hi or (v <= lo if lo_open else v < lo):
        rng = f"{'>' if lo_open else '>='} {lo:g} and <= {hi:g}"
        hint = f" (in {_UNIT_HINTS[col]}?)" if col in _UNIT_HINTS and math.isfinite(v) else ""
        raise MeasurementError(
            f"{name}, line {lineno}, column {col}: must be {rng}, got {text}{hint}"
        )
    return v


def load(path, kind: str) -> Measurement:
    """Read and check a measurement file of the given kind (see the module docstring).

    The file is read line by line into compact columns (a few times the file's size in
    memory at most); every error names the file, the line and the column."""
    from array import array

    if kind not in KINDS:
        raise ParameterError(f"kind must be one of {', '.join(KINDS)}, got {kind!r}")
    spec = KINDS[kind]
    path = check_path("measurement file", path)
    name = str(path)
    try:
        fh = open(path, newline="", encoding="utf-8-sig")  # a BOM is allowed
    except FileNotFoundError:
        raise MeasurementError(f"{name}: file does not exist") from None
    except IsADirectoryError:
        raise MeasurementError(f"{name}: is a folder, not a file") from None
    except OSError as exc:
        raise MeasurementError(f"{name}: cannot be read: {exc.strerror}") from None
    with fh:
        reader = csv.reader(_past_comments(fh))
        try:
            header = [h.strip() for h in next((r for r in reader if r), [])]
            if not header:
                raise MeasurementError(f"{name}: empty file (expected a header line)")
            _check_header(name, header, kind, spec)
            cols = {h: array("d") for h in header}
            lines = array("q")
            for row in reader:
                lineno = reader.line_num
                if not row or all(not c.strip() for c in row):
                    continue
                if len(row) != len(header):
                    raise MeasurementError(
                        f"{name}, line {lineno}: {len(row)} values for {len(header)} columns"
                    )
                for col, cell in zip(header, row, strict=True):
                    cols[col].append(_value(name, lineno, col, cell))
                lines.append(lineno)
        except (UnicodeDecodeError, csv.Error) as exc:
            raise MeasurementError(f"{name}: not a CSV text file ({exc})") from None
    columns = {h: np.frombuffer(v, dtype=float).copy() for h, v in cols.items()}
    if "time_s" in columns:
        t = columns["time_s"]
        bad = np.flatnonzero(np.diff(t) <= 0)
        if bad.size:
            k = int(bad[0])
            raise MeasurementError(
                f"{name}, line {lines[k + 1]}, column time_s: time does not increase "
                f"({format_value(t[k + 1])} after {format_value(t[k])})"
            )
    n = len(lines)
    if n < spec["min_rows"]:
        raise MeasurementError(f"{name}: {n} samples, a {kind} needs at least {spec['min_rows']}")
    _check_units(name, columns)
    return Measurement(kind, columns, name)


def _past_comments(fh):
    """The file's lines from the first that is no ``#`` comment (pamjoint's mark, a
    logger's notes) on; line numbers stay the file's."""
    for line in fh:
        if not line.startswith("#"):
            yield line
            break
        yield "\n"  # an empty row keeps csv's line count; the reader skips it
    yield from fh


def as_measurement(data, kind) -> Measurement:
    if isinstance(data, Measurement):
        if data.kind != kind:
            raise ParameterError(f"expected a {kind} measurement, got a {data.kind}")
        return data
    return load(data, kind)


VALVE_SPREAD = 5e3  # Pa: a steadier activation pressure than this is a free swing's (noise)


def free_stretch(m: Measurement, between=None) -> Measurement:
    """The stretch of a record that is a free swing: all of it, or the samples with
    ``between[0] <= time_s <= between[1]``; refused (one line) where the activation
    pressure shows the valve opening (a pulsed run's pulses are no free swing)."""
    t = m["time_s"]
    keep = slice(None)
    where = f"{m.source}"
    if between is not None:
        t0 = t[0] if between[0] is None else between[0]
        t1 = t[-1] if between[1] is None else between[1]
        if not t0 < t1:
            raise ParameterError(
                f"the free stretch must start before it ends, got {t0:g} s .. {t1:g} s"
            )
        keep = (t >= t0) & (t <= t1)
        where = f"{m.source} between {t0:g} s and {t1:g} s"
        if int(np.count_nonzero(keep)) < KINDS[m.kind]["min_rows"]:
            raise MeasurementError(
                f"{where}: {int(np.count_nonzero(keep))} samples, fewer than "
                f"{KINDS[m.kind]['min_rows']} (the record runs from {t[0]:g} s to {t[-1]:g} s)"
            )
        m = Measurement(m.kind, {k: v[keep] for k, v in m.columns.items()}, where)
    if "p_activation_pa" in m:
        p = m["p_activation_pa"]
        low, high = np.percentile(p, [0.5, 99.5])
        if high - low > VALVE_SPREAD:
            opened = m["time_s"][p > low + 0.5 * (high - low)]
            raise MeasurementError(
                f"{where}: a pulsed run, not a free swing: p_activation_pa varies by "
                f"{high - low:.4g} Pa (the valve opened, first at t = {opened[0]:g} s); give "
                f"the stretch that swings free with --free-from and --free-to (free=(t0, "
                f"t1)), or compare the run with the model (pamjoint compare)"
            )
    return m


def check_force_unit(source, L, P, F):
    """Refuse forces that are too small for the muscle's size to be newtons (kN, say)."""
    pressed = P > 0.0
    area = float(np.max(F[pressed] / P[pressed])) if pressed.any() else math.inf
    share = area / float(np.max(L)) ** 2
    if share < _PLAUSIBLE_FORCE_AREA:
        raise MeasurementError(
            f"{source}, column force_n: the muscle pulls at most {area:.3g} N/Pa, "
            f"{share:.2g} of its length squared (a McKibben muscle's is "
            f"{_PLAUSIBLE_FORCE_AREA:g} or more): is the force in kN? force_n holds newtons "
            f"(multiply by 1000)"
        )


# --- what a record's samples say ----------------------------------------------------------
def angle_from_rate(t, omega):
    """theta up to the constant that makes its mean zero (a swing about theta = 0)."""
    theta = np.concatenate([[0.0], np.cumsum(0.5 * (omega[1:] + omega[:-1]) * np.diff(t))])
    return theta - theta.mean()


def peaks_of(t, y, floor=0.2):
    """Times and values of the positive peaks of noisy samples y(t): one per positive
    lobe higher than ``floor`` times the largest |y|, located by a least-squares parabola
    through the lobe's top (samples above 90 % of its maximum)."""
    pos = np.concatenate([[False], y > 0, [False]])
    edges = np.flatnonzero(np.diff(pos.astype(int)))
    starts, stops = edges[::2], edges[1::2]
    limit = floor * np.max(np.abs(y))
    tp, yp = [], []
    for a, b in zip(starts, stops, strict=True):
        seg = slice(a, b)
        k = a + int(np.argmax(y[seg]))
        if y[k] < limit or b - a < 3 or a == 0 or b == y.size:  # a lobe cut by the record
            continue
        top = np.flatnonzero(y[seg] >= 0.9 * y[k]) + a
        if top.size < 3:
            top = np.arange(max(k - 1, a), min(k + 2, b))
        tc = t[top] - t[k]
        c2, c1, c0 = np.polyfit(tc, y[top], 2)
        if c2 >= 0:
            tp.append(t[k])
            yp.append(y[k])
            continue
        s = -c1 / (2 * c2)
        tp.append(t[k] + s)
        yp.append(c0 - c1 * c1 / (4 * c2))
    return np.array(tp), np.array(yp)
