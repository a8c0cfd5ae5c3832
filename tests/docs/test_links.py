"""Links between the project's Markdown files resolve: the file exists, and an anchor names one of its headings.

Anchors follow GitHub's heading slugs (github-slugger: lower case; letters, marks, decimal and letter numbers,
connector punctuation such as ``_``, spaces and ``-`` kept, the rest dropped; each space becomes ``-``; a slug that a
heading above already has gets ``-1``, ``-2``, ...), which is how docs/results.md's one-line table points into
docs/tuning.md.
"""

from __future__ import annotations

import functools
import re
import unicodedata
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
DOCS = sorted([ROOT / "README.md", *(ROOT / "docs").rglob("*.md")])
LINK = re.compile(r"\]\(([^)\s]+)\)")
CODE_BLOCK = re.compile(r"^```.*?^```", re.M | re.S)


KEPT_CATEGORIES = ("L", "M", "Nd", "Nl", "Pc")


def slug(heading: str) -> str:
    kept = (ch for ch in heading.strip().lower() if unicodedata.category(ch).startswith(KEPT_CATEGORIES) or ch in " -")
    return "".join(kept).replace(" ", "-")


def unique_slugs(headings: list[str]) -> list[str]:
    """Each heading's anchor in order, numbered as github-slugger numbers a repeated slug."""
    occurrences: dict[str, int] = {}
    out = []
    for heading in headings:
        base = result = slug(heading)
        while result in occurrences:
            occurrences[base] += 1
            result = f"{base}-{occurrences[base]}"
        occurrences[result] = 0
        out.append(result)
    return out


@functools.cache
def anchors(path: Path) -> set[str]:
    text = CODE_BLOCK.sub("", path.read_text())
    return set(unique_slugs([m.group(1) for m in re.finditer(r"^#{1,6} (.+)$", text, re.M)]))


def local_links(path: Path) -> list[str]:
    text = CODE_BLOCK.sub("", path.read_text())
    return [t for t in LINK.findall(text) if not re.match(r"[a-z]+:", t)]


def test_slug_follows_github() -> None:
    assert slug("54. π_lo's GAE λ: advantages that lean less on its critic") == \
        "54-π_los-gae-λ-advantages-that-lean-less-on-its-critic"
    assert slug("14. A third half: 1,350 iterations, seed 0") == "14-a-third-half-1350-iterations-seed-0"


def test_repeated_headings_are_numbered_as_github_does() -> None:
    # github-slugger: the second "Reading" is reading-1; a later literal "Reading 1" then takes reading-1-1
    assert unique_slugs(["Reading", "Reading", "Reading 1", "Reading"]) == ["reading", "reading-1", "reading-1-1",
                                                                             "reading-2"]


@pytest.mark.parametrize("doc", DOCS, ids=lambda p: str(p.relative_to(ROOT)))
def test_local_links_resolve(doc: Path) -> None:
    broken = []
    for target in local_links(doc):
        file_part, _, anchor = target.partition("#")
        dest = (doc.parent / file_part).resolve() if file_part else doc
        if not dest.exists():
            broken.append(f"{target}: no file {dest.relative_to(ROOT) if dest.is_relative_to(ROOT) else dest}")
        elif anchor and dest.suffix == ".md" and anchor not in anchors(dest):
            broken.append(f"{target}: no heading with that anchor in {dest.relative_to(ROOT)}")
    assert not broken, f"{doc.relative_to(ROOT)}: " + "; ".join(broken)


def test_results_table_links_every_tuning_item() -> None:
    """Each row of docs/results.md's one-line table links to its own item in docs/tuning.md, and no item is missing."""
    results = (ROOT / "docs" / "results.md").read_text()
    rows = re.findall(r"^\| \[(\d+)\]\(tuning\.md#(\d+)-", results, re.M)
    items = re.findall(r"^### (\d+)\. ", (ROOT / "docs" / "tuning.md").read_text(), re.M)
    assert rows and all(a == b for a, b in rows)
    assert [int(a) for a, _ in rows] == [int(i) for i in items] == list(range(1, len(items) + 1))
