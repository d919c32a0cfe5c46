"""docs/segment.md's parameter table is the output of `eigenbody config --format markdown`: it cannot go stale."""

import re
from pathlib import Path

from eigenbody.config import params_table
from segment import SegmentParams

DOCS = Path(__file__).resolve().parents[2] / "docs"


def _table_after(text: str, heading: str) -> str:
    """The first Markdown table after ``heading`` (its lines, header included)."""
    rest = text[text.index(heading):]
    m = re.search(r"^\|.*?(?=^[^|]|\Z)", rest, flags=re.M | re.S)
    assert m, f"no table after {heading!r}"
    return m.group(0)


def test_segment_docs_table_is_the_generated_one():
    # regenerate with: eigenbody config --format markdown --section segment (the lines of the table)
    documented = _table_after((DOCS / "segment.md").read_text(), "## Parameters (`SegmentParams`)")
    assert documented == params_table(SegmentParams)


def test_params_table_escapes_pipes_and_lists_every_field():
    table = params_table(SegmentParams)
    rows = table.splitlines()[2:]
    assert len(rows) == len(SegmentParams.__dataclass_fields__)
    assert all(r.count(" | ") == 2 for r in rows), [r for r in rows if r.count(" | ") != 2][:3]
