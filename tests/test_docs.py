"""The README is a front page and the manual lives in docs/: the README stays within 150
lines, every relative link of the README and of the docs pages points at a file that exists,
and the documentation site (MkDocs, API reference from the numpydoc docstrings by
mkdocstrings) builds with warnings as errors."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
FRONT_PAGE_LINES = 150
LINK = re.compile(r"!?\[[^\]]*\]\(([^)\s]+)(?:\s+\"[^\"]*\")?\)")


def relative_links(page: Path) -> list:
    """(line, target) of every link of ``page`` that is not a web address or an anchor,
    outside code blocks and code spans."""
    found, fenced = [], False
    for number, line in enumerate(page.read_text().splitlines(), 1):
        if line.lstrip().startswith("```"):
            fenced = not fenced
            continue
        if fenced:
            continue
        for target in LINK.findall(re.sub(r"`[^`]*`", "", line)):
            if not re.match(r"[a-z][a-z0-9+.-]*:", target) and not target.startswith("#"):
                found.append((number, target.split("#", 1)[0]))
    return found


def broken_links(pages) -> list:
    return [f"{page.relative_to(REPO)}:{number}: {target}"
            for page in pages for number, target in relative_links(page)
            if not (page.parent / target).exists()]


def test_the_readme_is_a_front_page():
    lines = (REPO / "README.md").read_text().splitlines()
    assert len(lines) <= FRONT_PAGE_LINES, \
        f"README.md has {len(lines)} lines, at most {FRONT_PAGE_LINES}: move the detail into docs/"


def test_every_relative_link_resolves():
    pages = [REPO / "README.md", *sorted((REPO / "docs").rglob("*.md"))]
    bad = broken_links(pages)
    assert not bad, "links to nothing:\n" + "\n".join(bad)


def test_the_link_check_finds_a_broken_link(tmp_path):
    page = tmp_path / "page.md"
    (tmp_path / "there.md").write_text("")
    page.write_text("[ok](there.md#a) [web](https://example.org/x.md) [gone](missing.md)\n"
                    "`[code](nothing.md)`\n```\n[fenced](nothing.md)\n```\n")
    assert relative_links(page) == [(1, "there.md"), (1, "missing.md")]


def test_the_site_builds_with_warnings_as_errors(tmp_path):
    res = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", str(tmp_path / "site")],
                         cwd=REPO, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, (res.stdout + res.stderr)[-4000:]
    assert (tmp_path / "site" / "api" / "index.html").is_file()
