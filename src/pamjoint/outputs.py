"""Output files: checked before any work is done, and nothing a user wrote is replaced
unasked.

A file that pamjoint recognisably wrote (its joint TOML, its CSV files, its figures, its
report folder) may be written again; anything else at the path is refused unless
``overwrite``. What marks a file is what a user's own file does not carry by accident: the
TOML's first line, a CSV's first line ``# written by pamjoint ...`` (a comment that the
readers skip; the column header alone is the documented input format, so a user's
record with it is not pamjoint's), a figure's metadata. Atlas stores have their own,
stricter check (:mod:`pamjoint.store`).
"""

from __future__ import annotations

from pathlib import Path

from .errors import ParameterError

__all__ = [
    "CSV_MARK",
    "TOML_HEADER",
    "check_animation_path",
    "check_figure_path",
    "check_output",
    "csv_header",
    "FIGURE_METADATA",
]

TOML_HEADER = "# pamjoint joint parameters"
FIGURE_METADATA = {"Software": "pamjoint"}
REPORT_MARKER = ".pamjoint-reproduction"
CSV_MARK = "# written by pamjoint"


def csv_header(columns, what: str) -> str:
    """The first lines of a CSV pamjoint writes: its mark (with the version and what the
    file holds), then the column names."""
    from . import __version__

    return f"{CSV_MARK} {__version__}: {what}\n{','.join(columns)}"


def _written_by_pamjoint(path: Path, kind: str) -> bool:
    try:
        with open(path, "rb") as fh:
            head = fh.read(8192 if kind != "figure" else 20_000_000)
    except OSError:
        return False
    if kind == "toml":
        return head.startswith(TOML_HEADER.encode())
    if kind == "csv":
        return head.startswith(CSV_MARK.encode())
    if kind in ("figure", "firmware"):
        return b"pamjoint" in head
    return False


def check_output(path, kind: str, *, overwrite: bool = False, option: str = "output") -> Path:
    """The path of an output of ``kind`` (``"toml"``, ``"csv"``, ``"figure"``,
    ``"folder"``), after checking that it may be written: its folder exists, and what is
    there now was written by pamjoint (or ``overwrite``)."""
    path = Path(path)
    if kind == "folder":
        if path.exists() and not path.is_dir():
            raise ParameterError(f"{option} {str(path)!r} is a file, not a folder")
        if path.is_dir() and any(path.iterdir()) and not (path / REPORT_MARKER).exists():
            if not overwrite:
                raise ParameterError(
                    f"{option} {str(path)!r} is a folder with files pamjoint did not write; "
                    f"use --overwrite to write into it, or choose another folder"
                )
        return path
    if not path.parent.is_dir():
        raise ParameterError(
            f"{option} {str(path)!r}: the folder {str(path.parent)!r} does not exist"
        )
    if path.is_dir():
        raise ParameterError(f"{option} {str(path)!r} is a folder")
    if path.exists() and not overwrite and not _written_by_pamjoint(path, kind):
        raise ParameterError(
            f"{option} {str(path)!r} exists and was not written by pamjoint; use --overwrite "
            f"to replace it, or choose another file"
        )
    return path


_IMAGE_FORMATS = ("png", "pdf", "svg", "jpg", "jpeg", "eps", "ps", "tif", "tiff", "webp")


def check_figure_path(path, *, overwrite: bool = False, option: str = "plot file") -> Path:
    """The path of an image file to write, checked before any work is done: a known image
    format, a folder that exists, nothing there that pamjoint did not write."""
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
    return check_output(path, "figure", overwrite=overwrite, option=option)
