"""Code, comments and docs explain the code as it is: they cite no tracker numbers and no
commit hashes of this project (a reader of the source cannot open either; history belongs in
the commit log).  An upstream reference is written as its address."""

from __future__ import annotations

import re
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
SUFFIXES = {".py", ".md", ".toml", ".c", ".h", ".txt", ".cfg", ".ini", ".yml", ".yaml", ".sh"}
SKIP_DIRS = {".git", ".venv", "venv", "build", "dist", "__pycache__", ".pytest_cache", "node_modules"}

TRACKER = re.compile(r"\b(?:issues?|tickets?|bugs?)\s+#?\d+|\bPR\s*#?\d+|(?<![\w:\"'&/=#-])#\d+\b",
                     re.IGNORECASE)
# 7 to 40 hex digits with at least one letter and one digit, not part of a word or a number
# (1.407381e-09 and 1e-3 are numbers, not hashes)
HASH = re.compile(r"(?<![\w.+-])(?=[0-9a-f]*[a-f])(?=[0-9a-f]*[0-9])[0-9a-f]{7,40}(?![\w+-])")
# revisions of other projects that a recipe needs to be reproducible
UPSTREAM = {"1168b8e": "OMSimulator's 3rdParty submodule revision in docs/fmus.md's build recipe"}


def source_files(root: Path = REPO):
    for path in sorted(root.rglob("*")):
        rel = path.relative_to(root).parts
        if any(p in SKIP_DIRS or p.endswith(".egg-info") for p in rel):
            continue
        if rel and rel[0].startswith(".") and rel[0] != ".ci":
            continue
        if path.is_file() and (path.suffix in SUFFIXES or (rel[0] == ".ci" and not path.suffix)):
            yield path


def history_refs(root: Path = REPO) -> list:
    found = []
    for path in source_files(root):
        try:
            text = path.read_text()
        except UnicodeDecodeError:
            continue
        for number, line in enumerate(text.splitlines(), 1):
            hits = [m.group(0) for m in TRACKER.finditer(line)]
            hits += [h for h in HASH.findall(line) if h not in UPSTREAM]
            found += [f"{path.relative_to(root)}:{number}: {h!r} in {line.strip()[:100]}" for h in hits]
    return found


def test_no_tracker_numbers_or_commit_hashes():
    found = history_refs()
    assert not found, "cite the code, not its history:\n" + "\n".join(found)


def test_the_check_finds_each_kind(tmp_path):
    # the samples are assembled here so that this file itself stays clean
    commit, issue, ref = "0d6b" + "2bf", "issue" + " 21", "#" + "42"
    (tmp_path / "m.py").write_text(
        f"# the guard since commit {commit}\n"
        f"x = 1  # see {issue}\n"
        f"y = 2  # fixed in {ref}\n"
        'style = "color:#222; background:#3498db"  # colours are not references\n'
        "z = 1.407381e-09  # a number, not a hash\n")
    (tmp_path / "notes.md").write_text("Fixed upstream in [pull request 1552](https://example.org/pull/1552).\n")
    found = history_refs(tmp_path)
    assert [f.split(": ")[1].split(" in ")[0] for f in found] == [repr(commit), repr(issue), repr(ref)], found
