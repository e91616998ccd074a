"""Maps of limit-cycle properties over grids of settings (the paper's Fig. 2), on all local
cores or on a Dask cluster, resumable from a store of finished chunks."""

from __future__ import annotations

import functools
import hashlib
import itertools
import json
import math
from collections.abc import Callable, Mapping
from concurrent.futures import FIRST_COMPLETED, ThreadPoolExecutor, wait
from dataclasses import dataclass

import numpy as np

from .. import status as S
from .._numerics import pack as _pack
from .._numerics.pack import (
    RESULT_SIZE,
    Summary,
    empty_parameters,
)
from ..errors import ParameterError
from ..interrupts import POLL_S, deferred
from ..model.joint import FIELDS, PULSE_FIELDS, Joint
from ..model.plant import describe, fields_of, figures_of, fingerprint, lacking, pars_for
from ..validate import check_instance, check_rtol, check_workers, format_value
from . import engine

__all__ = [
    "MAX_POINTS",
    "STATUS_NAMES",
    "atlas",
    "grid_points",
    "summary",
]

STATUS_NAMES = tuple(st.name for st in S.STATUSES)
OK, OUTSIDE, SLACK, INVALID = S.OK, S.OUTSIDE, S.SLACK, S.INVALID

PULSE_SETTINGS = ("width", "p_nominal", "delta_p")  # their order as dimensions
_PULSE_UNITS = {k: v.unit for k, v in PULSE_FIELDS.items()}
_LONG_NAMES = {k: v.description for k, v in PULSE_FIELDS.items()}


def _cycle_variables(r, s, plant):
    """Dataset variables from kernel results r (rows, see Summary) at settings s (which
    hold the plant fields that are axes; the others come from ``plant``): the map's own,
    then the plant's figures (the joint's swing, power and air)."""
    r = Summary(r)
    out = {
        "period": r.period,
        "multiplier": r.leading_multiplier(),
        "dmap_dwidth": r.map_slopes()[:, 0],
        "deadbeat_gain": r.deadbeat_gain,
        "iterations": r.iterations,
        "evaluations": r.evaluations,
    }
    return out | {name: v[0] for name, v in figures_of(plant, r, s).items()}


# the map's dataset variables, every plant's: name -> (unit, long name); a plant's
# figures follow (Joint.FIGURES)
_VARIABLES = {
    "period": ("s", "period T_F"),
    "multiplier": ("1", "dominant multiplier of the return map"),
    "dmap_dwidth": ("rad/s", "dTheta_{n+1}/d(dt)"),
    "deadbeat_gain": ("s/rad", "dead-beat gain G, eq. (16)"),
    "iterations": ("1", "Newton iterations"),
    "evaluations": ("1", "return-map evaluations"),
}
_POINTS_PER_CHUNK = 256


def _as_values(name: str, value, fields=FIELDS) -> np.ndarray:
    """A setting or axis as a 1-D array, each value checked like the field itself,
    strictly increasing (numbers) and without repeats."""
    spec = PULSE_FIELDS.get(name) or fields[name]
    vals = [value] if np.ndim(value) == 0 else list(np.asarray(value, dtype=object).ravel())
    if np.ndim(value) > 1 or not vals:
        raise ParameterError(f"{name} must be a value or a non-empty 1-D sequence, got {value!r}")
    checked = [spec.check(v.item() if isinstance(v, np.generic) else v) for v in vals]
    if spec.is_choice:
        if len(set(checked)) != len(checked):
            raise ParameterError(f"{name} values must not repeat, got {checked}")
        return np.array(checked, dtype=object)
    arr = np.array(checked, dtype=float)
    if arr.size > 1 and not np.all(np.diff(arr) > 0):
        k = int(np.flatnonzero(np.diff(arr) <= 0)[0])
        raise ParameterError(
            f"{name} values must be strictly increasing, got {format_value(arr[k + 1])} after "
            f"{format_value(arr[k])}"
        )
    return arr


@dataclass
class _Grid:
    """The atlas grid: dimensions, their values, and the points of each chunk."""

    dims: list[str]
    coords: dict[str, np.ndarray]
    fixed: dict[str, float]
    plant: object  # the Joint, or a model of another plant (see atlas)
    plant_dims: list[str]

    @property
    def variables(self) -> dict[str, tuple[str, str]]:
        """The dataset's variables: name -> (unit, long name), the plant's figures first."""
        return dict(getattr(self.plant, "FIGURES", {})) | _VARIABLES

    @property
    def shape(self) -> tuple[int, ...]:
        return tuple(self.coords[d].size for d in self.dims)

    @property
    def size(self) -> int:
        return int(np.prod(self.shape)) if self.dims else 1

    @property
    def inner(self) -> int:
        return self.shape[-1] if self.dims else 1

    @property
    def outer(self) -> int:
        return self.size // self.inner

    def rows_per_chunk(self) -> int:
        return max(1, math.ceil(_POINTS_PER_CHUNK / self.inner))

    def chunks(self) -> list[range]:
        r = self.rows_per_chunk()
        return [range(a, min(a + r, self.outer)) for a in range(0, self.outer, r)]

    def path(self, rows: range) -> np.ndarray:
        """Flat indices of a chunk's points in continuation order (serpentine rows)."""
        parts = []
        for k, row in enumerate(rows):
            idx = np.arange(row * self.inner, (row + 1) * self.inner)
            parts.append(idx[::-1] if k % 2 else idx)
        return np.concatenate(parts)

    def settings(self, flat: np.ndarray) -> dict[str, np.ndarray]:
        """Values of every varied or fixed quantity at the flat indices."""
        out = {name: np.full(flat.size, v) for name, v in self.fixed.items()}
        if self.dims:
            for d, ix in zip(self.dims, np.unravel_index(flat, self.shape), strict=True):
                out[d] = self.coords[d][ix]
        return out

    def chunk_inputs(self, rows: range, rtol: float):
        """(pars, predict, flat) of one chunk for the path kernel."""
        flat = self.path(rows)
        s = self.settings(flat)
        pars = empty_parameters(flat.size)
        valid = np.ones(flat.size, dtype=bool)
        # one plant per distinct combination of its field values in the chunk
        keys = [tuple(s[n][i] for n in self.plant_dims) for i in range(flat.size)]
        for combo in dict.fromkeys(keys):
            sel = np.flatnonzero([k == combo for k in keys])
            plant = self.plant.replace(
                **{
                    n: (v if isinstance(v, str) else float(v))
                    for n, v in zip(self.plant_dims, combo, strict=True)
                }
            )
            pn, dp, w = s["p_nominal"][sel], s["delta_p"][sel], s["width"][sel]
            pars[sel], valid[sel] = pars_for(plant, pn, dp, w, rtol)
        # along a row: extrapolate from up to three previous points; a new row starts from
        # the end of the previous one (the serpentine path)
        pos = np.arange(flat.size) % self.inner
        start = _pack.Start
        predict = np.minimum(pos, start.PARABOLA).astype(np.int64)
        predict[pos == 0] = start.PREVIOUS
        predict[0] = start.COLD
        predict[~valid] = start.SKIP
        return pars, predict, flat


# the most points an atlas runs interpreted while its kernels compile (a cycle takes
# about half a second interpreted: a few seconds in all); a larger one waits for them
INTERPRETED_POINTS = 16


def _solve_chunk(pars, predict, stop=None, interpret=True):
    """Run the path solver on one chunk (also the Dask task). ``stop``: a one-element
    array another thread sets to stop it between two points. ``interpret``: a chunk may
    run interpreted while its kernels are compiled in the background (the only chunk of
    an atlas, of at most INTERPRETED_POINTS points); otherwise it waits for them (a
    larger atlas takes longer interpreted than the compilation)."""
    wait = not (interpret and pars.shape[0] <= INTERPRETED_POINTS)
    return _pack.solve_path(pars, predict, stop, wait)


MAX_POINTS = 50_000_000  # about 5 GB of results: more is refused before any work


def grid_points(p_nominal, delta_p, width, axes=None) -> int:
    """The number of points of a grid, refused beyond MAX_POINTS."""
    n = 1
    for v in (p_nominal, delta_p, width, *(axes or {}).values()):
        n *= max(1, int(np.size(v)))
    if n > MAX_POINTS:
        raise ParameterError(
            f"the atlas must have at most {MAX_POINTS:g} points, got {n:g}: use coarser "
            f"ranges, or several atlases"
        )
    return n


def _build_grid(p_nominal, delta_p, width, plant, axes) -> _Grid:
    axes = dict(axes or {})
    grid_points(p_nominal, delta_p, width, axes)
    given = {"p_nominal": p_nominal, "delta_p": delta_p, "width": width}
    fields = fields_of(plant)
    for name in list(axes):
        if name in PULSE_SETTINGS:
            if given[name] is not None:
                raise ParameterError(
                    f"{name} is given both as an argument and in axes; give it once"
                )
            given[name] = axes.pop(name)
        elif name not in fields:
            import difflib

            close = difflib.get_close_matches(name, [*fields, *PULSE_SETTINGS], n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise ParameterError(
                f"unknown axis {name!r}{hint}; expected a {type(plant).__name__} field "
                f"({', '.join(fields)}) or a pulse setting ({', '.join(PULSE_SETTINGS)})"
            )
    coords, fixed, dims = {}, {}, []
    for name, value in axes.items():
        coords[name] = _as_values(name, value, fields)
        dims.append(name)
    plant_dims = list(dims)
    for name in PULSE_SETTINGS:
        arr = _as_values(name, given[name])
        if np.ndim(given[name]) == 0:
            fixed[name] = float(arr[0])
        else:
            coords[name] = arr
            dims.append(name)
    for name in plant_dims:  # every value must make a valid plant (clear error up front)
        for v in coords[name]:
            plant.replace(**{name: v})
    return _Grid(dims=dims, coords=coords, fixed=fixed, plant=plant, plant_dims=plant_dims)


def _signature(grid: _Grid, rtol: float) -> str:
    from .. import __version__

    h = hashlib.sha256()
    plant = fingerprint(grid.plant)
    h.update(
        json.dumps(
            {
                "dims": grid.dims,
                "fixed": grid.fixed,
                **plant,
                "rtol": rtol,
                "version": __version__,
                "chunk": grid.rows_per_chunk(),
            },
            sort_keys=True,
            default=repr,  # a model's field that is not a JSON number (its repr names it)
        ).encode()
    )
    for d in grid.dims:  # every coordinate with its name, length and type
        c = grid.coords[d]
        h.update(f"{d}:{c.size}:{c.dtype}:".encode())
        h.update(json.dumps(list(c)).encode() if c.dtype == object else c.tobytes())
    return h.hexdigest()[:32]


def atlas(
    p_nominal,
    delta_p,
    width,
    *,
    joint: Joint | None = None,
    axes: Mapping[str, object] | None = None,
    client=None,
    progress: bool | Callable[[int, int], None] | None = None,
    store=None,
    workers: int | None = None,
    rtol: float = 1e-10,
    overwrite: bool = False,
    walker=None,
    model=None,
    wait: bool = False,
):
    """Limit-cycle properties over a grid of settings, as an ``xarray.Dataset``.

    With ``walker`` (a :mod:`pamjoint.model.walkers` walker) the grid is of gaits instead: the
    pulse settings and the walker's fields in ``axes`` (see
    :func:`pamjoint.atlas.gaits.gait_atlas`). With ``model`` (a plant added through the model
    protocol, ``docs/internals.md``) the grid is of that plant's cycles, solved, stored
    and distributed as a joint's.

    Parameters
    ----------
    p_nominal, delta_p, width : float or 1-D array
        Nominal pressure [Pa], pressure rise [Pa] and pulse width [s]. An array makes the
        setting a dimension; a number fixes it.
    joint : Joint, optional
        The joint; the paper's Table I when omitted.
    axes : dict, optional
        Further dimensions: any ``Joint`` field (``{"beta": [...], "radius": [...]}``).
    client : dask.distributed.Client, optional
        Run the chunks as Dask tasks on this cluster instead of local threads.
    progress : bool or callable(done, total), optional
        True shows progress on stderr once the atlas has run for two seconds (a bar on a
        terminal, else a line at each tenth of the chunks), as every long run does
        (:class:`pamjoint.progress.Progress`); a callable ``progress(chunks done,
        chunks)`` is called after each chunk.
    store : path, optional
        A ``.nc`` (or ``.zarr``) file. Finished chunks are kept next to it as they complete,
        so the same call after an interruption continues where it stopped; the finished
        dataset is written there. A finished atlas of the same grid is read back; anything
        else at that path is refused before any computing unless ``overwrite``.
    workers : int, optional
        Local threads (default: all cores).
    rtol : float
        Relative tolerance of the integrator.
    overwrite : bool
        Replace what ``store`` holds (another atlas, another file).
    walker : SimplestWalker or PneumaticWalker, optional
        Map gaits of this walker instead (:func:`pamjoint.atlas.gaits.gait_atlas`, with
        ``store``, ``client`` and ``progress`` as here; no ``joint``).
    model : dataclass, optional
        A registered plant's model (a frozen dataclass of numbers with ``replace`` and
        ``par_for(pulse, rtol, mass_flows)``, ``docs/internals.md``): map its cycles instead
        of a joint's; ``axes`` may name its fields. Its dataset has no muscle power or
        air (those are a joint's).
    wait : bool
        When another process is writing ``store``, wait for it (and then read back what
        it wrote) instead of refusing.

    Returns
    -------
    xarray.Dataset
        Variables amplitude_deg, period, multiplier, power_mW, dmap_dwidth, deadbeat_gain,
        iterations, in_working_area and status (codes in ``attrs['status_meanings']``).
        Points without a valid cycle are NaN with their status.

    Examples
    --------
    >>> import numpy as np
    >>> import pamjoint as pj
    >>> ds = pj.atlas(np.linspace(1e5, 3e5, 5), np.linspace(2e4, 1e5, 5), 0.1)
    >>> dict(ds.sizes), int((ds.status == 0).sum())
    ({'p_nominal': 5, 'delta_p': 5}, 22)
    >>> round(float(ds.amplitude_deg.sel(p_nominal=1.5e5, delta_p=4e4)), 4)
    7.3784
    """
    if walker is not None:
        if joint is not None:
            raise ParameterError("a gait atlas takes no joint (the walker's hip has its own)")
        from .gaits import gait_atlas

        return gait_atlas(
            walker,
            p_nominal,
            delta_p,
            width,
            axes=axes,
            client=client,
            progress=progress,
            store=store,
            overwrite=overwrite,
            wait=wait,
        )
    if model is not None:
        if joint is not None:
            raise ParameterError("give a joint or a model, not both")
        plant = _check_model(model)
    else:
        plant = Joint.paper() if joint is None else check_instance("joint", joint, Joint)
    if axes is not None and not isinstance(axes, Mapping):
        raise ParameterError(f"axes must be a dict of field name -> values, got {axes!r}")
    grid = _build_grid(p_nominal, delta_p, width, plant, axes)
    run = _CycleAtlas(grid, check_rtol(rtol), check_workers(workers))
    return engine.run(
        run, store=store, overwrite=overwrite, wait=wait, client=client, progress=progress
    )


def _check_model(model):
    """``model`` if it keeps the model protocol the atlas uses, else a ParameterError."""
    if hasattr(model, "pulse_for"):  # a walker's orbits are gaits: the gait atlas's
        raise ParameterError(f"model: give a {type(model).__name__} as walker=, not model=")
    if isinstance(model, type):
        raise ParameterError(f"model must be an instance, got the class {model.__name__}")
    missing = lacking(model)
    if missing:
        raise ParameterError(
            f"model must be a plant's model (a dataclass instance with par_for, orbit_from "
            f"and replace: pamjoint.model.plant), got {type(model).__name__} without "
            f"{', '.join(missing)}"
        )
    return model


class _CycleAtlas(engine.GridRun):
    """An atlas of cycles being computed: chunks of rows of the grid, each solved by the
    path kernel, on local threads or as Dask tasks."""

    def __init__(self, grid: _Grid, rtol: float, workers: int):
        self.grid, self.rtol, self.workers = grid, rtol, workers
        self.chunks = grid.chunks()

    # the results, made when the first chunk comes in (a store read back needs none)
    @functools.cached_property
    def out(self) -> dict[str, np.ndarray]:
        return {name: np.full(self.grid.size, np.nan) for name in self.grid.variables}

    @functools.cached_property
    def status(self) -> np.ndarray:
        return np.full(self.grid.size, INVALID, dtype=np.int8)

    def signature(self) -> str:
        return _signature(self.grid, self.rtol)

    def chunk_shapes(self) -> list[tuple[int, int]]:
        return [(len(self.grid.path(rows)), RESULT_SIZE) for rows in self.chunks]

    def absorb(self, k: int, rows: np.ndarray) -> None:
        flat = self.grid.path(self.chunks[k])
        for name, v in _cycle_variables(rows, self.grid.settings(flat), self.grid.plant).items():
            self.out[name][flat] = v
        self.status[flat] = Summary(rows).status.astype(np.int8)

    def task(self, k: int, pending: list[int]) -> tuple:
        pars, predict, _ = self.grid.chunk_inputs(self.chunks[k], self.rtol)
        return _solve_chunk, (pars, predict, None, len(pending) <= 1)

    def solve_here(self, pending, finish, report) -> None:
        """The chunks on local threads (the compiled solver releases the GIL), a bounded
        number in flight. On Ctrl-C the running chunks stop at their next point and are
        discarded (the interrupt is raised between two waits: :mod:`pamjoint.interrupts`)."""
        todo, workers = iter(pending), self.workers
        stop = np.zeros(1)
        interpret = len(pending) <= 1
        pool = ThreadPoolExecutor(max_workers=workers)
        running = {}

        def submit():
            for k in itertools.islice(todo, 2 * workers - len(running)):
                pars, predict, _ = self.grid.chunk_inputs(self.chunks[k], self.rtol)
                try:
                    running[pool.submit(_solve_chunk, pars, predict, stop, interpret)] = k
                except RuntimeError:  # a thread's atlas as Python ends: no new work
                    from .._numerics.tiers import PythonEnding, python_ending

                    if python_ending():
                        raise PythonEnding from None
                    raise

        with deferred(lambda: stop.__setitem__(0, 1.0)) as interrupts:
            try:
                submit()
                while running:
                    finished, _ = wait(running, timeout=POLL_S, return_when=FIRST_COMPLETED)
                    interrupts.check()
                    for fut in finished:
                        finish(running.pop(fut), fut.result())
                    submit()
            except BaseException:
                stop[0] = 1.0
                for fut in running:
                    fut.cancel()
                raise
            finally:
                pool.shutdown(wait=True, cancel_futures=True)

    def dataset(self):
        import xarray as xr

        from .. import __version__

        grid, status, rtol, out = self.grid, self.status, self.rtol, self.out
        signature = self.signature()
        shape = grid.shape
        dims = grid.dims
        cycle = np.isin(status, S.CYCLE_CODES)
        for name in out:  # values only where a cycle was found
            out[name] = np.where(cycle | (name in ("iterations", "evaluations")), out[name], np.nan)
        data = {}
        for name, (unit, long_name) in grid.variables.items():
            data[name] = (dims, out[name].reshape(shape), {"units": unit, "long_name": long_name})
        data["in_working_area"] = (
            dims,
            (status == OK).reshape(shape),
            {"long_name": "a stable cycle inside the muscles' working area"},
        )
        data["stable"] = (
            dims,
            np.isin(status, (S.OK, S.OUTSIDE, S.SLACK)).reshape(shape),
            {"long_name": "a stable cycle (every multiplier inside the unit circle)"},
        )
        data["status"] = (
            dims,
            status.reshape(shape),
            {
                "long_name": "status of the grid point",
                "flag_values": np.array([st.code for st in S.STATUSES], dtype=np.int8),
                "flag_meanings": " ".join(st.name.replace("-", "_") for st in S.STATUSES),
            },
        )
        coords = {}
        fields = fields_of(grid.plant)
        for d in dims:
            unit = _PULSE_UNITS.get(d) or fields[d].unit
            coords[d] = (d, grid.coords[d], {"units": unit, "long_name": _LONG_NAMES.get(d, d)})
        for name, v in grid.fixed.items():
            coords[name] = ((), v, {"units": _PULSE_UNITS[name], "long_name": _LONG_NAMES[name]})
        kind, title, described = describe(grid.plant)
        attrs = {f"{kind}_{k}": v for k, v in described.items()}
        attrs.update(
            {
                "title": f"pamjoint atlas: limit cycles of {title}",
                "pamjoint_version": __version__,
                "status_meanings": S.meanings(),
                "rtol": rtol,
                "signature": signature,
                f"{kind}_axes": ", ".join(grid.plant_dims),
            }
        )
        return xr.Dataset(data, coords=coords, attrs=attrs)


_SUMMARY_UNITS = {
    "amplitude_deg": "deg",
    "period": "s",
    "multiplier": "",
    "power_mW": "mW",
    "deadbeat_gain": "s/rad",
}


_GAIT_SUMMARY = ("speed", "step_length", "step_period", "multiplier_modulus",
                 "cost_of_transport", "free_air_nl_min")  # fmt: skip


def summary(ds) -> dict:
    """What an atlas holds, for a report: its dimensions, fixed settings, counts of the
    statuses that occur (in the order of the status table), and the range of the main
    variables where the status is ok (plain types): over the working area for an atlas of
    cycles (``ranges_in_working_area``), over the stable gaits for a gait atlas
    (``ranges_of_stable_gaits``); ``pamjoint.atlas_summary``.

    Parameters
    ----------
    ds : xarray.Dataset
        An atlas, as :func:`atlas` returns it (of cycles or of gaits).

    Returns
    -------
    dict
        ``dims``, ``fixed``, ``points``, ``status_counts``, the ranges named above and
        their ``units``.

    Examples
    --------
    >>> import numpy as np, pamjoint as pj
    >>> ds = pj.atlas(np.linspace(1.4e5, 1.6e5, 3), np.linspace(3e4, 5e4, 3), 0.1)
    >>> pj.atlas_summary(ds)["status_counts"]
    {'ok': 9}
    """
    status = ds["status"]  # reduced as it is read: a store opened lazily stays on disk
    ok = status == OK
    gaits = "speed" in ds
    units = (  # a dimensionless "1" said as the cycles' are: nothing
        {n: _no_one(ds[n].attrs.get("units", "")) for n in _GAIT_SUMMARY}
        if gaits
        else _SUMMARY_UNITS
    )
    units = {n: u for n, u in units.items() if n in ds}  # another plant's: what it has
    ranges = {}
    for name in units:
        v = ds[name].where(ok & np.isfinite(ds[name]))
        found = int(v.count()) > 0
        ranges[name] = [float(v.min()), float(v.max())] if found else [None, None]
    counts = {st.name: int((status == st.code).sum()) for st in S.STATUSES}
    return {
        "dims": {d: int(n) for d, n in ds.sizes.items()},
        "fixed": {k: _plain(ds[k].item()) for k in ds.coords if ds[k].ndim == 0},
        "points": int(status.size),
        "status_counts": {name: n for name, n in counts.items() if n},
        "ranges_of_stable_gaits" if gaits else "ranges_in_working_area": ranges,
        "units": dict(units),
    }


def _no_one(unit: str) -> str:
    return "" if unit == "1" else unit


def _plain(v):
    return v if isinstance(v, str) else float(v)
