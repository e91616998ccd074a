"""HTML representations for notebooks: a title and a table of (quantity, value, unit)."""

from __future__ import annotations

import html

__all__ = ["html_table"]


def html_table(title: str, rows) -> str:
    """``<b>title</b>`` over a three-column table; every cell is escaped."""
    body = "".join(
        "<tr>" + "".join(f"<td>{html.escape(str(c))}</td>" for c in row) + "</tr>" for row in rows
    )
    return f"<b>{html.escape(title)}</b><table>{body}</table>"
