"""The documentation in the repository says what the code does."""

import re
from pathlib import Path

from pamjoint import status as S

DOCS = Path(__file__).resolve().parent.parent / "docs"


def _table_rows(text, header):
    """Rows (lists of cells) of the markdown table that starts with ``header``."""
    lines = text[text.index(header) :].splitlines()[2:]
    rows = []
    for line in lines:
        if not line.startswith("|"):
            break
        cells = [c.strip().replace("\\|", "|") for c in re.split(r"(?<!\\)\|", line)[1:-1]]
        rows.append(cells)
    return rows


def test_status_table_of_the_model_page_is_the_code_table():
    rows = _table_rows((DOCS / "model.md").read_text(), "| code | name | meaning |")
    assert rows == [[str(s.code), s.name, s.sentence] for s in S.STATUSES]
