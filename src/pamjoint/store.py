"""Where an atlas is kept, so that nothing is lost and nothing is replaced unasked.

A store is a netCDF file (``.nc``, through h5netcdf) or a zarr folder (``.zarr``). While an
atlas is computed, its finished chunks are kept beside it in ``<store>.partial/``: each is
written to a temporary file, flushed to the disk, and renamed, with its checksum in its
name, so that a power cut leaves either a whole, verifiable chunk or none. The same call
after an interruption continues from there; a chunk that does not verify is recomputed
(with a :class:`StoreWarning`).

Before any computing the target is checked: a finished atlas of the same grid, joint,
tolerances and version is read back; anything else that is there (another atlas, a file
that is not an atlas, a folder) is refused unless ``overwrite`` is given; the folder must
exist and be writable.

One writer at a time: ``<store>.lock`` holds the writer's process id and host while it
works; a second writer is refused in one line (or, with ``wait``, waits for the first and
then reads back what it wrote); the lock of a process that died is taken over. Temporary
files are named per process. A finished store's file carries the SHA-256 of its data
(``attrs["data_sha256"]``), checked when it is read back (and left out of the dataset
returned, which is the one computed): a damaged store is refused.
"""

from __future__ import annotations

import contextlib
import hashlib
import io
import json
import os
import shutil
import socket
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

from .errors import ParameterError

__all__ = ["AtlasStore", "StoreBusy", "StoreWarning", "data_digest"]

_SUFFIXES = (".nc", ".zarr")


class StoreWarning(UserWarning):
    """A stored chunk did not verify and is computed again."""


class StoreBusy(ParameterError):
    """Another process is writing this store."""


def data_digest(ds) -> str:
    """SHA-256 over every variable's name, dtype, shape and values (NaNs made canonical,
    text as text): what a finished store's checksum covers."""
    h = hashlib.sha256()
    for name in sorted(ds.variables, key=str):
        v = np.asarray(ds.variables[name].values)
        h.update(f"{name}|{v.dtype.kind}|{v.shape}".encode())
        if v.dtype.kind in "OUS":
            h.update("\x00".join(map(str, v.ravel())).encode())
        else:
            if v.dtype.kind == "f":
                v = np.where(np.isnan(v), np.nan, v)
            h.update(np.ascontiguousarray(v).tobytes())
    return h.hexdigest()


def _alive(pid: int) -> bool:
    """Whether process ``pid`` runs (a zombie, dead but not yet reaped, does not)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    with contextlib.suppress(OSError, IndexError):
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    return True


class _Lock:
    """``<store>.lock``: created exclusively, holding the owner's pid and host."""

    def __init__(self, path: Path):
        self.path = path
        self.held = False

    def _owner(self):
        try:
            return json.loads(self.path.read_text())
        except (OSError, ValueError):
            return None

    def acquire(self, store: Path, wait: bool) -> None:
        said = False
        while True:
            try:
                fd = os.open(self.path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
            except FileExistsError:
                owner = self._owner()
                if owner is None:  # being written this instant, or unreadable: look again
                    time.sleep(0.05)
                    owner = self._owner()
                mine = owner and owner.get("host") == socket.gethostname()
                if owner is None or (mine and not _alive(int(owner.get("pid", -1)))):
                    with contextlib.suppress(OSError):  # a dead writer's lock: taken over
                        self.path.unlink()
                    continue
                if not wait:
                    raise StoreBusy(
                        f"store {str(store)!r} is being written by process {owner['pid']} on "
                        f"{owner['host']} (since {owner.get('since', '?')}); wait for it "
                        f"(--wait, wait=True) or choose another output (if no such process "
                        f"runs there, remove {str(self.path)!r})"
                    ) from None
                if not said:
                    print(
                        f"pamjoint: waiting for process {owner['pid']} to finish {store}",
                        file=sys.stderr,
                        flush=True,
                    )
                    said = True
                time.sleep(0.5)
                continue
            since = time.strftime("%Y-%m-%d %H:%M:%S")
            with os.fdopen(fd, "w") as fh:
                json.dump({"pid": os.getpid(), "host": socket.gethostname(), "since": since}, fh)
            self.held = True
            return

    def release(self) -> None:
        if self.held:
            self.held = False
            with contextlib.suppress(OSError):
                self.path.unlink()


def _fsync_dir(path: Path) -> None:
    with contextlib.suppress(OSError):  # not every file system syncs folders
        fd = os.open(path, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


def _tmp(path: Path) -> Path:
    """A temporary name beside ``path`` that no other process uses."""
    return path.with_name(f".{path.name}.{os.getpid()}.tmp")


def _write_atomically(path: Path, data: bytes) -> None:
    tmp = _tmp(path)
    with open(tmp, "wb") as fh:
        fh.write(data)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)
    _fsync_dir(path.parent)


class AtlasStore:
    """The store of one atlas: its target path, its signature and its chunks.

    Parameters
    ----------
    path : path
        ``.nc`` file or ``.zarr`` folder.
    signature : str
        What the atlas holds (grid, joint, tolerances, version): a hash.
    overwrite : bool
        Replace whatever is at ``path`` (and an unfinished store of another atlas).
    wait : bool
        When another process is writing this store, wait for it instead of refusing.
    """

    def __init__(self, path, signature: str, *, overwrite: bool = False, wait: bool = False):
        self.path = Path(path)
        self.signature = signature
        self.overwrite = bool(overwrite)
        self.wait = bool(wait)
        self.partial = Path(str(self.path) + ".partial")
        self._lock = _Lock(Path(str(self.path) + ".lock"))
        if self.path.suffix not in _SUFFIXES:
            raise ParameterError(f"store must end in .nc or .zarr, got {str(self.path)!r}")
        if self.path.suffix == ".zarr":
            try:
                import zarr  # noqa: F401
            except ImportError:
                raise ParameterError(
                    "a .zarr store needs the zarr package (pip install zarr); or use a .nc store"
                ) from None

    # --- before computing --------------------------------------------------------------
    def open(self):
        """Check the target: return the finished dataset of this atlas if it is there;
        else make sure the target may be written and prepare the chunk folder (None)."""
        folder = self.path.parent
        if not folder.is_dir():
            raise ParameterError(
                f"store {str(self.path)!r}: the folder {str(folder)!r} does not exist"
            )
        try:
            with tempfile.TemporaryFile(dir=folder):
                pass
        except OSError as exc:
            raise ParameterError(
                f"store {str(self.path)!r}: cannot write in {str(folder)!r} ({exc.strerror})"
            ) from None
        self._lock.acquire(self.path, self.wait)
        try:
            if self.path.exists() or self.path.is_symlink():
                ds, what = self._inspect()
                if ds is not None:
                    self.close()
                    return ds
                if not self.overwrite:
                    raise ParameterError(
                        f"store {str(self.path)!r} already holds {what}; use --overwrite "
                        f"(overwrite=True) to replace it, or choose another output"
                    )
            self._open_partial()
        except BaseException:
            self.close()
            raise
        return None

    def close(self) -> None:
        """Let go of the store (its lock): after ``finish``, or when the work stops."""
        self._lock.release()

    def _inspect(self):
        """(the dataset, if it is this atlas; else a description of what is there)."""
        p = self.path
        if p.is_dir() and p.suffix != ".zarr":
            return None, "a folder"
        try:
            ds = self._read()
        except Exception:  # noqa: BLE001 - whatever it is, it is not an atlas we can read
            size = p.stat().st_size if p.is_file() else 0
            return None, f"a file that is not a pamjoint atlas ({size} bytes)"
        if ds.attrs.get("signature") == self.signature:
            if ds.attrs.pop("data_sha256", None) != data_digest(ds):
                return None, "a damaged copy of this atlas (its data do not match its checksum)"
            ds.encoding["pamjoint_store"] = "read"  # the same dataset as computed
            return ds, ""
        sizes = " x ".join(f"{d} ({n})" for d, n in ds.sizes.items()) or "one point"
        version = ds.attrs.get("pamjoint_version", "unknown")
        return None, f"another atlas (over {sizes}, pamjoint {version})"

    def _open_partial(self):
        manifest = self.partial / "manifest.json"
        if self.partial.exists():
            try:
                old = json.loads(manifest.read_text())["signature"]
            except (OSError, ValueError, KeyError, TypeError):
                old = None
            if old == self.signature:
                return
            if not self.overwrite:
                raise ParameterError(
                    f"store {str(self.path)!r}: {str(self.partial)!r} holds the chunks of "
                    f"another atlas; use --overwrite (overwrite=True) to discard them, or "
                    f"choose another output"
                )
            shutil.rmtree(self.partial)
        self.partial.mkdir()
        _write_atomically(manifest, json.dumps({"signature": self.signature}).encode())

    # --- chunks -------------------------------------------------------------------------
    def _chunk_files(self, k: int):
        return sorted(self.partial.glob(f"chunk_{k:06d}_*.npy"))

    def load_chunk(self, k: int, shape: tuple):
        """Chunk k's results if a whole, verified chunk of that shape is stored; else None
        (a corrupt one is removed, with a warning)."""
        for f in self._chunk_files(k):
            want = f.stem.rsplit("_", 1)[-1]
            try:
                data = f.read_bytes()
                ok = hashlib.sha256(data).hexdigest()[:16] == want
                arr = np.load(io.BytesIO(data), allow_pickle=False) if ok else None
                ok = ok and arr.shape == shape and arr.dtype == np.float64
            except (OSError, ValueError, EOFError):
                ok = False
            if ok:
                return arr
            warnings.warn(
                f"store {str(self.path)!r}: chunk {k} ({f.name}) does not verify and is "
                f"computed again",
                StoreWarning,
                stacklevel=3,
            )
            with contextlib.suppress(OSError):
                f.unlink()
        return None

    def save_chunk(self, k: int, results: np.ndarray) -> None:
        buf = io.BytesIO()
        np.save(buf, np.ascontiguousarray(results, dtype=np.float64), allow_pickle=False)
        data = buf.getvalue()
        name = f"chunk_{k:06d}_{hashlib.sha256(data).hexdigest()[:16]}.npy"
        old = self._chunk_files(k)
        _write_atomically(self.partial / name, data)
        for f in old:
            if f.name != name:
                with contextlib.suppress(OSError):
                    f.unlink()

    # --- the finished atlas -------------------------------------------------------------
    def _read(self):
        import xarray as xr

        if self.path.suffix == ".zarr":
            return xr.open_zarr(self.path).load()
        with xr.open_dataset(self.path, engine="h5netcdf") as ds:
            return ds.load()

    def finish(self, ds) -> None:
        """Write the dataset (atomically, with the checksum of its data), remove the
        chunks and let go of the store."""
        stored = ds.assign_attrs(data_sha256=data_digest(ds))  # the file's checksum
        tmp = _tmp(self.path)
        if self.path.suffix == ".zarr":
            shutil.rmtree(tmp, ignore_errors=True)
            stored.to_zarr(tmp, mode="w")
            if self.path.is_dir():
                shutil.rmtree(self.path)
            elif self.path.exists():
                self.path.unlink()
        else:
            stored.to_netcdf(tmp, engine="h5netcdf")
            with open(tmp, "rb") as fh:
                os.fsync(fh.fileno())
            if self.path.is_dir():
                shutil.rmtree(self.path)
        os.replace(tmp, self.path)
        _fsync_dir(self.path.parent)
        shutil.rmtree(self.partial, ignore_errors=True)
        ds.encoding["pamjoint_store"] = "written"
        self.close()
