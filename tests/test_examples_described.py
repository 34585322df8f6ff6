"""What a reader is told about each example is what the example file holds: its one-line
description lives in the file (``[meta] description``), quotes only numbers the file gives,
and the tables of the README and docs/ (docs/usage.md has one) and docs/examples.md repeat it unchanged."""

from __future__ import annotations

import math
import re
from pathlib import Path

import pytest

from gearcore.app import example_docs
from gearcore.stiffness.spec import load_spec, read_toml

ROOT = Path(__file__).resolve().parents[1]
FILES = example_docs.example_files()


def _numbers(tree) -> list:
    """Every number of a parsed TOML file, lists included."""
    if isinstance(tree, dict):
        return [x for v in tree.values() for x in _numbers(v)]
    if isinstance(tree, list):
        return [x for v in tree for x in _numbers(v)]
    if isinstance(tree, (int, float)) and not isinstance(tree, bool):
        return [float(tree)]
    return []


def _quoted_numbers(text: str) -> list:
    # references to the literature (seed 004, Table 1, sec. 3.3.1, stage 2) are not values
    text = re.sub(r"\b(seed|Table|Tables|sec\.|stage)\s*[\d.\-]+", "", text)
    return [float(m) for m in re.findall(r"(?<![\w.])\d+(?:\.\d+)?", text)]


def test_there_are_examples():
    assert len(FILES) == 6


@pytest.mark.parametrize("path", FILES, ids=lambda p: p.name)
def test_description_is_in_the_file_and_true_to_its_values(path):
    text = example_docs.description(path)
    assert text, f"{path.name}: [meta] description missing"
    assert "\n" not in text
    spec = load_spec(path)
    pair, sep, fault = text.partition("; ")
    # "<pair>; <fault>" for a faulty pair, the pair alone for a healthy one
    assert bool(sep) == bool(spec.faults), text
    for f in spec.faults:
        assert f.gear in fault, text
    values = _numbers(read_toml(path, "EXAMPLE"))
    for x in _quoted_numbers(text):
        assert any(math.isclose(x, v, rel_tol=1e-9) for v in values), \
            f"{path.name}: the description quotes {x:g}, which the file does not hold"


def test_docs_examples_page_is_up_to_date():
    assert example_docs.DOC.read_text(encoding="utf-8") == example_docs.render(), \
        "docs/examples.md is out of date: run python -m gearcore.app.example_docs"


def test_readme_and_docs_tables_repeat_the_files_descriptions():
    """Every table row of an example in the README or a docs page is its file's description;
    the usage manual keeps the table, so the check is never vacuous."""
    seen = {}
    for page in [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]:
        text = page.read_text(encoding="utf-8")
        rows = {m.group(1): (m.group(2).strip(), m.group(3).strip())
                for m in re.finditer(r"^\| `(\w+\.toml)` \|([^|]*)\|([^|]*)\|\s*$", text, re.M)}
        seen[page.name] = rows
        for path in FILES:
            if path.name not in rows:
                continue
            pair, fault = rows[path.name]
            expected_pair, _, expected_fault = example_docs.description(path).partition("; ")
            assert (pair, fault) == (expected_pair, expected_fault or "—"), (page.name, path.name)
    assert {p.name for p in FILES} <= set(seen["usage.md"]), "docs/usage.md lost its examples table"


def test_a_wrong_number_is_caught():
    """The number check is not vacuous: a third (0.333) of the height is not in the chipped file."""
    path = ROOT / "examples" / "seed004_stage2_chipped.toml"
    values = _numbers(read_toml(path, "EXAMPLE"))
    assert not any(math.isclose(x, v, rel_tol=1e-9) for x in _quoted_numbers("0.333 of the tooth height")
                   for v in values)
