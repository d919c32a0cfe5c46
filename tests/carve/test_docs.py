import ast
import re
from dataclasses import fields
from pathlib import Path

from carve import CarveParams

DOC = Path(__file__).resolve().parents[2] / "docs" / "carve.md"


def test_docs_table_quotes_the_carve_params_defaults():
    rows = re.findall(r"^\| `(\w+)` \| `([^`]+)` \|", DOC.read_text(), flags=re.M)
    documented = {name: ast.literal_eval(value) for name, value in rows}
    defaults = {f.name: f.default for f in fields(CarveParams)}
    assert documented == defaults
