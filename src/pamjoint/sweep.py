"""Maps of limit-cycle properties over grids of settings (the paper's Fig. 2), on all local
cores or on a Dask cluster, resumable from a store of finished chunks."""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import os
import shutil
from collections.abc import Callable, Mapping
from concurrent.futures import FIRST_COMPLETED, ThreadPoolExecutor, wait
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import _kernels as K
from .errors import ParameterError
from .joint import JOINT_FIELDS, JOINT_UNITS, Joint
from .limit_cycle import pulse_in_limits, slack_muscle

# status codes of a grid point; their names are in the dataset's attrs
STATUS_NAMES = (
    "ok",
    "outside-working-area",
    "slack-muscle",
    "no-cycle",
    "not-converged",
    "invalid-setting",
    "integration-error",
)
OK, OUTSIDE, SLACK, NO_CYCLE, NOT_CONVERGED, INVALID, INTEGRATION = range(len(STATUS_NAMES))
_FROM_KERNEL = {  # kernel status (negative) -> grid status
    K.ERR_OVER_TOP: NO_CYCLE,
    K.ERR_NOT_PEAK: NO_CYCLE,
    K.ERR_PULSE_TOO_LONG: NO_CYCLE,
    K.ERR_NO_RETURN: NO_CYCLE,
    K.ERR_NOT_CONVERGED: NOT_CONVERGED,
    K.ERR_BAD_FIXED_POINT: NOT_CONVERGED,
    K.ERR_SINGULAR: NOT_CONVERGED,
    K.ERR_INVALID_SETTING: INVALID,
    K.ERR_STEP: INTEGRATION,
    K.ERR_NONFINITE: INTEGRATION,
}

PULSE_SETTINGS = ("width", "p_nominal", "delta_p")  # their order as dimensions
_STATUS_OF = np.full(1 + max(-c for c in _FROM_KERNEL), INTEGRATION, dtype=np.int8)
for _code, _status in _FROM_KERNEL.items():
    _STATUS_OF[-_code] = _status
_STATUS_OF[0] = OK

_PULSE_UNITS = {"p_nominal": "Pa", "delta_p": "Pa", "width": "s"}
_LONG_NAMES = {
    "p_nominal": "nominal pressure P_N",
    "delta_p": "pressure rise dP",
    "width": "pulse width dt",
}

# dataset variables: name -> (unit, long name, function of the kernel results)
_VARIABLES = {
    "amplitude_deg": ("deg", "peak angle Theta_F", lambda r: np.degrees(r[:, K.R_THETA])),
    "period": ("s", "period T_F", lambda r: r[:, K.R_PERIOD]),
    "multiplier": ("1", "dominant multiplier of the return map", lambda r: r[:, K.R_M1RE]),
    "power_mW": ("mW", "power Q, eq. (10)", lambda r: 1e3 * r[:, K.R_POWER]),
    "dmap_dwidth": ("rad/s", "dTheta_{n+1}/d(dt)", lambda r: r[:, K.R_DWIDTH]),
    "deadbeat_gain": ("s/rad", "dead-beat gain G, eq. (16)", lambda r: r[:, K.R_GAIN]),
    "iterations": ("1", "Newton iterations", lambda r: r[:, K.R_ITER]),
}
_POINTS_PER_CHUNK = 256


def _as_values(name: str, value, unit: str) -> np.ndarray:
    """A setting or axis as a 1-D float array, checked: non-empty, finite, > 0."""
    arr = np.atleast_1d(np.asarray(value, dtype=float)) if value is not None else None
    if arr is None or arr.ndim != 1 or arr.size == 0:
        raise ParameterError(f"{name} must be a number or a non-empty 1-D array, got {value!r}")
    bad = ~np.isfinite(arr) | (arr < 0 if name in ("beta", "pre_elongation") else arr <= 0)
    if bad.any():
        low = ">= 0" if name in ("beta", "pre_elongation") else "> 0"
        raise ParameterError(f"{name} values must be finite and {low} {unit}, got {arr[bad][0]!r}")
    return arr


@dataclass
class _Grid:
    """The atlas grid: dimensions, their values, and the points of each chunk."""

    dims: list[str]
    coords: dict[str, np.ndarray]
    fixed: dict[str, float]
    joint: Joint
    joint_dims: list[str]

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
        pars = np.empty((flat.size, K.NPAR))
        valid = np.ones(flat.size, dtype=bool)
        # one Joint per distinct combination of joint-field values in the chunk
        jkeys = np.column_stack([s[n] for n in self.joint_dims]) if self.joint_dims else None
        combos = np.unique(jkeys, axis=0) if jkeys is not None else [None]
        for combo in combos:
            if combo is None:
                sel = np.ones(flat.size, dtype=bool)
                joint = self.joint
            else:
                sel = np.all(jkeys == combo, axis=1)
                joint = self.joint.replace(
                    **dict(zip(self.joint_dims, map(float, combo), strict=True))
                )
            pn, dp, w = s["p_nominal"][sel], s["delta_p"][sel], s["width"][sel]
            pars[sel] = K.pack_many(joint, pn, dp, w, rtol=rtol)
            valid[sel] = joint.settings_allowed(pn, dp, w)
        predict = np.ones(flat.size, dtype=np.int64)
        first_of_row = np.zeros(flat.size, dtype=bool)
        first_of_row[:: self.inner] = True
        second_of_row = np.roll(first_of_row, 1)
        predict[first_of_row] = 1
        predict[~first_of_row & ~second_of_row] = 2
        predict[0] = 0
        predict[~valid] = -1
        return pars, predict, flat


def _solve_chunk(pars, predict, xtol=1e-10, maxit=40):
    """Run the compiled path solver on one chunk (also the Dask task)."""
    results = np.empty((pars.shape[0], K.NRES))
    K.solve_path(pars, predict, K.NBASE + 3 * K.NQ_MAP, xtol, maxit, results)
    return results


def _build_grid(p_nominal, delta_p, width, joint, axes) -> _Grid:
    axes = dict(axes or {})
    given = {"p_nominal": p_nominal, "delta_p": delta_p, "width": width}
    for name in list(axes):
        if name in PULSE_SETTINGS:
            if given[name] is not None:
                raise ParameterError(
                    f"{name} is given both as an argument and in axes; give it once"
                )
            given[name] = axes.pop(name)
        elif name not in JOINT_FIELDS:
            import difflib

            close = difflib.get_close_matches(name, [*JOINT_FIELDS, *PULSE_SETTINGS], n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise ParameterError(
                f"unknown axis {name!r}{hint}; expected a Joint field "
                f"({', '.join(JOINT_FIELDS)}) or a pulse setting ({', '.join(PULSE_SETTINGS)})"
            )
    coords, fixed, dims, joint_dims = {}, {}, [], []
    for name, value in axes.items():
        coords[name] = _as_values(name, value, JOINT_UNITS[name])
        dims.append(name)
        joint_dims.append(name)
        if coords[name].size == 1:
            joint.replace(**{name: float(coords[name][0])})  # validate early
    for name in PULSE_SETTINGS:
        arr = _as_values(name, given[name], _PULSE_UNITS[name])
        if np.ndim(given[name]) == 0:
            fixed[name] = float(arr[0])
        else:
            coords[name] = arr
            dims.append(name)
    for name in joint_dims:  # every value must make a valid joint (clear error up front)
        for v in coords[name]:
            joint.replace(**{name: float(v)})
    return _Grid(dims=dims, coords=coords, fixed=fixed, joint=joint, joint_dims=joint_dims)


def _signature(grid: _Grid, rtol: float) -> str:
    from . import __version__

    h = hashlib.sha256()
    h.update(
        json.dumps(
            {
                "dims": grid.dims,
                "fixed": grid.fixed,
                "joint": grid.joint.to_dict(),
                "rtol": rtol,
                "version": __version__,
                "chunk": grid.rows_per_chunk(),
            },
            sort_keys=True,
        ).encode()
    )
    for d in grid.dims:
        h.update(grid.coords[d].tobytes())
    return h.hexdigest()[:32]


class _ChunkStore:
    """Finished chunks as ``.npy`` files in ``<store>.partial/`` (written atomically)."""

    def __init__(self, store: Path, signature: str):
        self.dir = Path(str(store) + ".partial")
        self.signature = signature
        manifest = self.dir / "manifest.json"
        if self.dir.exists():
            try:
                old = json.loads(manifest.read_text())["signature"]
            except (OSError, ValueError, KeyError):
                old = None
            if old != signature:
                raise ParameterError(
                    f"store {str(store)!r}: {str(self.dir)!r} holds chunks of a different "
                    f"atlas; remove it or choose another output"
                )
        else:
            self.dir.mkdir(parents=True)
            tmp = manifest.with_suffix(".tmp")
            tmp.write_text(json.dumps({"signature": signature}))
            os.replace(tmp, manifest)

    def path(self, k: int) -> Path:
        return self.dir / f"chunk_{k:06d}.npy"

    def load(self, k: int):
        p = self.path(k)
        if not p.exists():
            return None
        try:
            return np.load(p)
        except (OSError, ValueError):
            return None

    def save(self, k: int, results: np.ndarray) -> None:
        tmp = self.dir / f".chunk_{k:06d}.tmp.npy"
        np.save(tmp, results)
        os.replace(tmp, self.path(k))

    def remove(self) -> None:
        shutil.rmtree(self.dir, ignore_errors=True)


def _open_existing(store: Path, signature: str):
    import xarray as xr

    if not store.exists():
        return None
    try:
        ds = _read(store, xr)
    except Exception:  # noqa: BLE001 - a broken or foreign file is simply recomputed
        return None
    if ds.attrs.get("signature") == signature:
        return ds
    ds.close()
    return None


def _read(store: Path, xr):
    if store.suffix == ".zarr":
        return xr.open_zarr(store).load()
    with xr.open_dataset(store, engine="h5netcdf") as ds:
        return ds.load()


def _write(ds, store: Path) -> None:
    tmp = store.with_name(store.name + ".tmp")
    if store.suffix == ".zarr":
        ds.to_zarr(tmp, mode="w")
        shutil.rmtree(store, ignore_errors=True)
    else:
        ds.to_netcdf(tmp, engine="h5netcdf")
    os.replace(tmp, store)


def atlas(
    p_nominal,
    delta_p,
    width,
    joint: Joint | None = None,
    axes: Mapping[str, object] | None = None,
    client=None,
    progress: bool | Callable[[int, int], None] | None = None,
    store=None,
    *,
    workers: int | None = None,
    rtol: float = 1e-10,
):
    """Limit-cycle properties over a grid of settings, as an ``xarray.Dataset``.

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
        True prints a progress bar on stderr; a callable is called after each chunk.
    store : path, optional
        A ``.nc`` (or ``.zarr``) file. Finished chunks are kept next to it as they complete,
        so the same call after an interruption continues where it stopped; the finished
        dataset is written there.
    workers : int, optional
        Local threads (default: all cores).
    rtol : float
        Relative tolerance of the integrator.

    Returns
    -------
    xarray.Dataset
        Variables amplitude_deg, period, multiplier, power_mW, dmap_dwidth, deadbeat_gain,
        iterations, in_working_area and status (codes in ``attrs['status_meanings']``).
        Points without a valid cycle are NaN with their status.
    """
    joint = Joint.paper() if joint is None else joint
    if not isinstance(joint, Joint):
        raise ParameterError(f"joint must be a pamjoint.Joint, got {type(joint).__name__}")
    grid = _build_grid(p_nominal, delta_p, width, joint, axes)
    if workers is not None and (int(workers) != workers or workers < 1):
        raise ParameterError(f"workers must be an integer >= 1, got {workers!r}")
    workers = int(workers or os.cpu_count() or 1)
    signature = _signature(grid, rtol)
    cstore = None
    if store is not None:
        store = Path(store)
        if store.suffix not in (".nc", ".zarr"):
            raise ParameterError(f"store must end in .nc or .zarr, got {str(store)!r}")
        if store.suffix == ".zarr":
            try:
                import zarr  # noqa: F401
            except ImportError:
                raise ParameterError(
                    "a .zarr store needs the zarr package (pip install zarr); or use a .nc store"
                ) from None
        done = _open_existing(store, signature)
        if done is not None:
            return done
        cstore = _ChunkStore(store, signature)

    chunks = grid.chunks()
    out = {name: np.full(grid.size, np.nan) for name in _VARIABLES}
    status = np.full(grid.size, INVALID, dtype=np.int8)
    theta_lim = np.full((grid.size, 2), np.nan)

    def absorb(k: int, results: np.ndarray) -> None:
        flat = grid.path(chunks[k])
        for name, (_, _, f) in _VARIABLES.items():
            out[name][flat] = f(results)
        status[flat] = _STATUS_OF[-results[:, K.R_STATUS].astype(int)]
        theta_lim[flat, 0] = results[:, K.R_THMIN]
        theta_lim[flat, 1] = results[:, K.R_THMAX]

    pending = []
    for k in range(len(chunks)):
        res = cstore.load(k) if cstore else None
        if res is not None and res.shape == (len(grid.path(chunks[k])), K.NRES):
            absorb(k, res)
        else:
            pending.append(k)

    report = _progress(progress, len(chunks))
    report(len(chunks) - len(pending))

    def finish(k, res):
        if cstore:
            cstore.save(k, res)
        absorb(k, res)
        report(1)

    try:
        if client is not None:
            _run_dask(client, grid, chunks, pending, rtol, finish)
        else:
            _run_local(grid, chunks, pending, rtol, workers, finish)
    finally:
        report(None)

    ds = _dataset(grid, out, status, theta_lim, signature, rtol)
    if store is not None:
        _write(ds, store)
        cstore.remove()
    return ds


def _progress(progress, total):
    """A function report(n): n more chunks done (None closes the bar)."""
    if callable(progress):
        count = [0]

        def report(n):
            if n:
                count[0] += n
                progress(count[0], total)

        return report
    if progress:
        import click

        bar = click.progressbar(length=total, label="atlas", file=click.get_text_stream("stderr"))
        bar.__enter__()

        def report(n):
            if n is None:
                bar.__exit__(None, None, None)
            elif n:
                bar.update(n)

        return report
    return lambda n: None


def _run_local(grid, chunks, pending, rtol, workers, finish):
    """Chunks on local threads (the compiled solver releases the GIL), bounded in flight."""
    todo = iter(pending)
    with ThreadPoolExecutor(max_workers=workers) as pool:
        running = {}

        def submit():
            for k in itertools.islice(todo, 2 * workers - len(running)):
                pars, predict, _ = grid.chunk_inputs(chunks[k], rtol)
                running[pool.submit(_solve_chunk, pars, predict)] = k

        submit()
        try:
            while running:
                finished, _ = wait(running, return_when=FIRST_COMPLETED)
                for fut in finished:
                    finish(running.pop(fut), fut.result())
                submit()
        except BaseException:
            for fut in running:
                fut.cancel()
            raise


def _run_dask(client, grid, chunks, pending, rtol, finish):
    """Chunks as Dask tasks, a bounded number in flight; identical to the local run."""
    from distributed import as_completed

    try:
        nworkers = max(1, sum(client.nthreads().values()))
    except Exception as exc:  # noqa: BLE001
        raise ParameterError(f"the Dask cluster does not answer: {exc}") from None
    todo = iter(pending)
    keys = {}

    def submit(k):
        pars, predict, _ = grid.chunk_inputs(chunks[k], rtol)
        fut = client.submit(_solve_chunk, pars, predict, pure=False)
        keys[fut.key] = k
        return fut

    first = [submit(k) for k in itertools.islice(todo, 2 * nworkers)]
    seq = as_completed(first)
    for fut in seq:
        k = keys.pop(fut.key)
        finish(k, fut.result())
        fut.release()
        nxt = next(todo, None)
        if nxt is not None:
            seq.add(submit(nxt))


def _dataset(grid, out, status, theta_lim, signature, rtol):
    import xarray as xr

    from . import __version__

    shape = grid.shape
    dims = grid.dims
    s = grid.settings(np.arange(grid.size))
    period = out["period"]
    ok = status == OK
    # working area (SPEC 9): pulse within T_F/2 and no slack muscle
    slack_angle = np.full(grid.size, grid.joint.slack_angle)
    if "pre_elongation" in s or "radius" in s:
        slack_angle = s.get("pre_elongation", grid.joint.pre_elongation) / s.get(
            "radius", grid.joint.radius
        )
    slack = ok & slack_muscle(theta_lim[:, 0], theta_lim[:, 1], slack_angle)
    outside = ok & ~slack & ~pulse_in_limits(s["width"], np.where(ok, period, np.inf))
    status = status.copy()
    status[slack] = SLACK
    status[outside] = OUTSIDE
    data = {}
    for name, (unit, long_name, _) in _VARIABLES.items():
        data[name] = (dims, out[name].reshape(shape), {"units": unit, "long_name": long_name})
    data["in_working_area"] = (
        dims,
        (status == OK).reshape(shape),
        {"long_name": "inside the muscles' working area (SPEC 9)"},
    )
    data["status"] = (
        dims,
        status.reshape(shape),
        {
            "long_name": "status of the grid point",
            "flag_values": np.arange(len(STATUS_NAMES), dtype=np.int8),
            "flag_meanings": " ".join(n.replace("-", "_") for n in STATUS_NAMES),
        },
    )
    coords = {}
    for d in dims:
        unit = _PULSE_UNITS.get(d) or JOINT_UNITS[d]
        coords[d] = (d, grid.coords[d], {"units": unit, "long_name": _LONG_NAMES.get(d, d)})
    for name, v in grid.fixed.items():
        coords[name] = ((), v, {"units": _PULSE_UNITS[name], "long_name": _LONG_NAMES[name]})
    attrs = {f"joint_{k}": v for k, v in grid.joint.to_dict().items()}
    attrs.update(
        {
            "title": "pamjoint atlas: limit cycles of the phasic McKibben joint",
            "pamjoint_version": __version__,
            "status_meanings": ", ".join(f"{i}: {n}" for i, n in enumerate(STATUS_NAMES)),
            "rtol": rtol,
            "signature": signature,
            "joint_axes": ", ".join(grid.joint_dims),
        }
    )
    return xr.Dataset(data, coords=coords, attrs=attrs)
