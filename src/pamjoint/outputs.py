"""Output files: one set of rules for everything pamjoint writes (figures, animations,
CSVs, TOML, firmware, a rig's logs, the reproduction report; atlas stores add their own
on top, :mod:`pamjoint.atlas.store`).

1. Checked before any work: the folder exists and can be written, the path is no folder.
2. Nothing a user wrote is replaced unasked. A file at the path is replaced only if
   pamjoint wrote it and it is unchanged since, or with ``overwrite``. What proves it is
   the folder's manifest, ``.pamjoint-written.json``: each file pamjoint wrote there, with
   the size and SHA-256 of what it wrote. A file edited since, or one that merely looks
   like pamjoint's (a mark in a CSV, the word in an SVG), is the user's. A measurement (a
   rig's log) is never replaced without ``overwrite``, whoever wrote it.
3. No folder is ever removed or replaced by an output (only an atlas store of pamjoint's
   own, by :mod:`pamjoint.atlas.store`).
4. Written whole or not at all: into a temporary file beside the target, flushed to the
   disk and renamed over it (:func:`writing`); a failed or interrupted write leaves what
   was there as it was.
"""

from __future__ import annotations

import contextlib
import fcntl
import hashlib
import json
import os
import tempfile
from pathlib import Path

from .errors import ParameterError

__all__ = [
    "CSV_MARK",
    "MANIFEST",
    "TOML_HEADER",
    "Output",
    "check_animation_path",
    "check_figure_path",
    "check_folder",
    "check_output",
    "check_writable",
    "csv_header",
    "fsync_folder",
    "replace_file",
    "written_by_pamjoint",
    "writing",
]

TOML_HEADER = "# pamjoint joint parameters"
CSV_MARK = "# written by pamjoint"
MANIFEST = ".pamjoint-written.json"
KINDS = ("toml", "csv", "figure", "animation", "firmware", "data", "measurement")


def csv_header(columns, what: str) -> str:
    """The first lines of a CSV pamjoint writes: its mark (with the version and what the
    file holds), then the column names (the readers skip the mark)."""
    from . import __version__

    return f"{CSV_MARK} {__version__}: {what}\n{','.join(columns)}"


# --- the manifest ----------------------------------------------------------------------
def _digest(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _read_manifest(folder: Path) -> dict:
    try:
        files = json.loads((folder / MANIFEST).read_text())["files"]
        return files if isinstance(files, dict) else {}
    except (OSError, ValueError, KeyError, TypeError):
        return {}


@contextlib.contextmanager
def _manifest_locked(folder: Path):
    """The folder's manifest to change, under an OS lock on the folder (two processes
    writing outputs into one folder never lose each other's entries)."""
    fd = os.open(folder, os.O_RDONLY)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        files = _read_manifest(folder)
        yield files
        for name in [n for n in files if not (folder / n).is_file()]:
            del files[name]  # forget what is gone
        data = json.dumps({"written_by": "pamjoint", "files": files}, indent=1, sort_keys=True)
        replace_file(folder / MANIFEST, data.encode())
    finally:
        os.close(fd)  # and the lock with it


def written_by_pamjoint(path) -> bool:
    """Whether the file at ``path`` is one pamjoint wrote and nobody changed since."""
    path = Path(path)
    entry = _read_manifest(path.parent).get(path.name)
    if not isinstance(entry, dict) or not path.is_file():
        return False
    try:
        return path.stat().st_size == entry.get("size") and _digest(path) == entry.get("sha256")
    except OSError:
        return False


def _remember(path: Path) -> None:
    entry = {"size": path.stat().st_size, "sha256": _digest(path)}
    with _manifest_locked(path.parent) as files:
        files[path.name] = entry


# --- checks before any work --------------------------------------------------------------
def check_writable(folder: Path, what: str) -> None:
    """Refuse (naming ``what``) a folder nothing can be written in."""
    try:
        with tempfile.TemporaryFile(dir=folder):
            pass
    except OSError as exc:
        raise ParameterError(
            f"{what}: cannot write in the folder {str(folder)!r} ({exc.strerror})"
        ) from None


def check_output(path, kind: str, *, overwrite: bool = False, option: str = "output") -> Path:
    """The path of an output of ``kind`` (one of ``KINDS``) after checking, before any work,
    that it may be written: its folder exists and can be written, it is not a folder, and
    what is there now is pamjoint's, unchanged (a measurement: nothing is there), or
    ``overwrite``. ``option`` names the output in the message (as the user typed it)."""
    if kind == "folder":
        return check_folder(path, option=option)
    if kind not in KINDS:
        raise ValueError(f"unknown output kind {kind!r}")
    path = Path(path)
    what = f"{option} {str(path)!r}"
    if not path.parent.is_dir():
        raise ParameterError(f"{what}: the folder {str(path.parent)!r} does not exist")
    if path.is_dir():
        raise ParameterError(f"{what} is a folder; pamjoint never replaces a folder")
    check_writable(path.parent, what)
    if overwrite or not (path.exists() or path.is_symlink()):
        return path
    if kind == "measurement":
        raise ParameterError(
            f"{what} exists: a measurement is never replaced unasked; use --overwrite "
            f"(overwrite=True) to replace it, or choose another file"
        )
    if written_by_pamjoint(path):
        return path
    if path.name in _read_manifest(path.parent):
        said = "was changed since pamjoint wrote it"
    else:
        said = "was not written by pamjoint"
    raise ParameterError(
        f"{what} exists and {said}; use --overwrite (overwrite=True) to replace it, or "
        f"choose another file"
    )


def check_folder(path, *, option: str = "output folder") -> Path:
    """A folder to write outputs into: a folder (made if missing, with its parent there)
    whose files are checked one by one as they are written (:func:`check_output`)."""
    path = Path(path)
    what = f"{option} {str(path)!r}"
    if path.exists() and not path.is_dir():
        raise ParameterError(f"{what} is a file, not a folder")
    if not path.exists() and not path.parent.is_dir():
        raise ParameterError(f"{what}: the folder {str(path.parent)!r} does not exist")
    check_writable(path if path.is_dir() else path.parent, what)
    return path


_IMAGE_FORMATS = ("png", "pdf", "svg", "jpg", "jpeg", "eps", "ps", "tif", "tiff", "webp")


def check_figure_path(path, *, overwrite: bool = False, option: str = "plot file") -> Path:
    """The path of an image file to write, checked before any work is done: a known image
    format, and a file that may be written (:func:`check_output`)."""
    path = Path(path)
    ext = path.suffix.lower().lstrip(".")
    if ext not in _IMAGE_FORMATS:
        raise ParameterError(
            f"{option} must end in one of {', '.join('.' + e for e in _IMAGE_FORMATS)}, "
            f"got {str(path)!r}"
        )
    return check_output(path, "figure", overwrite=overwrite, option=option)


def check_animation_path(path, *, overwrite=False, option="animation") -> Path:
    """The path of an animation to write: .gif or .mp4, and a file that may be written."""
    path = Path(path)
    if path.suffix.lower() not in (".gif", ".mp4"):
        raise ParameterError(f"{option} must end in .gif or .mp4, got {str(path)!r}")
    return check_output(path, "animation", overwrite=overwrite, option=option)


# --- writing -----------------------------------------------------------------------------
def fsync_folder(folder: Path) -> None:
    """Flush a folder's entries (a rename in it) to the disk, where the system can."""
    with contextlib.suppress(OSError):  # not every file system syncs folders
        fd = os.open(folder, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


def replace_file(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` whole or not at all (rule 4), without the manifest."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        with open(tmp, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    finally:
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()
    fsync_folder(path.parent)


class Output:
    """One output being written: ``tmp`` (beside the target, with its suffix, so that
    writers that go by it choose the right format) is written by the caller, then
    ``commit()`` puts it in place and records it as pamjoint's, or ``discard()`` drops it
    and leaves the target as it was."""

    def __init__(self, path, kind: str = "data", *, overwrite=False, option="output"):
        self.path = check_output(path, kind, overwrite=overwrite, option=option)
        self.kind = kind
        self.tmp = self.path.with_name(f".{self.path.stem}.{os.getpid()}.tmp{self.path.suffix}")

    def commit(self) -> Path:
        with open(self.tmp, "rb+") as fh:
            os.fsync(fh.fileno())
        os.replace(self.tmp, self.path)
        fsync_folder(self.path.parent)
        if self.kind != "measurement":  # a measurement is never pamjoint's to replace
            _remember(self.path)
        return self.path

    def discard(self) -> None:
        with contextlib.suppress(FileNotFoundError):
            self.tmp.unlink()


@contextlib.contextmanager
def writing(path, kind: str = "data", *, overwrite: bool = False, option: str = "output"):
    """``with writing(path, kind) as tmp:`` write the output to ``tmp``; at the end of the
    block it is put in place whole (and recorded as pamjoint's); if the block fails, the
    target is left as it was. The checks of :func:`check_output` are made first."""
    out = Output(path, kind, overwrite=overwrite, option=option)
    try:
        yield out.tmp
    except BaseException:
        out.discard()
        raise
    out.commit()
