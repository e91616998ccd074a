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
"""

from __future__ import annotations

import contextlib
import hashlib
import io
import json
import os
import shutil
import tempfile
import warnings
from pathlib import Path

import numpy as np

from .errors import ParameterError

__all__ = ["AtlasStore", "StoreWarning"]

_SUFFIXES = (".nc", ".zarr")


class StoreWarning(UserWarning):
    """A stored chunk did not verify and is computed again."""


def _fsync_dir(path: Path) -> None:
    with contextlib.suppress(OSError):  # not every file system syncs folders
        fd = os.open(path, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


def _write_atomically(path: Path, data: bytes) -> None:
    tmp = path.with_name(f".{path.name}.tmp")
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
    """

    def __init__(self, path, signature: str, *, overwrite: bool = False):
        self.path = Path(path)
        self.signature = signature
        self.overwrite = bool(overwrite)
        self.partial = Path(str(self.path) + ".partial")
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
        if self.path.exists() or self.path.is_symlink():
            ds, what = self._inspect()
            if ds is not None:
                return ds
            if not self.overwrite:
                raise ParameterError(
                    f"store {str(self.path)!r} already holds {what}; use --overwrite "
                    f"(overwrite=True) to replace it, or choose another output"
                )
        self._open_partial()
        return None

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
            ds.encoding["pamjoint_store"] = "read"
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
        """Write the dataset (atomically) and remove the chunks."""
        tmp = self.path.with_name(f".{self.path.name}.tmp")
        if self.path.suffix == ".zarr":
            shutil.rmtree(tmp, ignore_errors=True)
            ds.to_zarr(tmp, mode="w")
            if self.path.is_dir():
                shutil.rmtree(self.path)
            elif self.path.exists():
                self.path.unlink()
        else:
            ds.to_netcdf(tmp, engine="h5netcdf")
            with open(tmp, "rb") as fh:
                os.fsync(fh.fileno())
            if self.path.is_dir():
                shutil.rmtree(self.path)
        os.replace(tmp, self.path)
        _fsync_dir(self.path.parent)
        shutil.rmtree(self.partial, ignore_errors=True)
        ds.encoding["pamjoint_store"] = "written"
