"""The README is a front page and every link in the docs leads somewhere.

Every relative link of ``README.md``, ``docs/*.md``, ``benchmarks/*.md`` and the model card
must name a file of the repository and, with ``#anchor``, a heading of that file (GitHub's
anchor rules). The README stays a front page: at most about 12 KB, with its picture a real
PNG in the repository.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PAGES = sorted([ROOT / "README.md", *(ROOT / "docs").glob("*.md"), *(ROOT / "benchmarks").glob("*.md"),
                ROOT / "components" / "policies" / "MODEL_CARD.md", ROOT / "studies" / "README.md"])
LINK = re.compile(r"!?\[[^\]]*\]\(([^)\s]+)\)")
FENCE = re.compile(r"```.*?```", re.S)


def anchor(heading: str) -> str:
    """GitHub's anchor of a heading: lower case, punctuation dropped, spaces to hyphens."""
    text = re.sub(r"[`*]", "", heading.strip().lower())  # rendered first: code and emphasis marks go
    text = re.sub(r"[^\w\- ]", "", text)
    return text.replace(" ", "-")


def anchors(page: Path) -> set[str]:
    seen: dict[str, int] = {}
    out = set()
    for line in FENCE.sub("", page.read_text()).splitlines():
        if line.startswith("#"):
            base = anchor(line.lstrip("#"))
            n = seen.get(base, 0)
            out.add(base if n == 0 else f"{base}-{n}")
            seen[base] = n + 1
    return out


def links(page: Path) -> list[str]:
    return [m.group(1) for m in LINK.finditer(FENCE.sub("", page.read_text()))
            if not m.group(1).startswith(("http://", "https://", "mailto:"))]


def test_docs__anchor_follows_github_rules():
    assert anchor("Table I: the headline, reproduced") == "table-i-the-headline-reproduced"
    assert anchor("The learned cleaner: `eval.planners=[cleaner]`") == "the-learned-cleaner-evalplannerscleaner"


@pytest.mark.parametrize("page", PAGES, ids=lambda p: str(p.relative_to(ROOT)))
def test_docs__every_relative_link_resolves(page):
    broken = []
    for target in links(page):
        path, _, frag = target.partition("#")
        file = page if not path else (page.parent / path).resolve()
        if not file.exists():
            broken.append(f"{target}: no such file")
        elif frag and file.suffix == ".md" and frag not in anchors(file):
            broken.append(f"{target}: no heading #{frag} in {file.relative_to(ROOT)}")
    assert not broken, f"{page.relative_to(ROOT)}: " + "; ".join(broken)


def test_docs__readme_is_a_front_page_with_a_picture():
    text = (ROOT / "README.md").read_text()
    assert len(text.encode()) <= 12 * 1024, f"README.md is {len(text.encode())} bytes (a front page: about 12 KB)"
    pictures = [t for t in re.findall(r"!\[[^\]]*\]\(([^)\s]+)\)", text)]
    assert pictures, "README.md shows no picture"
    head = (ROOT / pictures[0]).read_bytes()[:8]
    assert head == b"\x89PNG\r\n\x1a\n", f"{pictures[0]} is not a PNG"
    for command in ("./setup.sh && .venv/bin/python -m pipeline.run", "./setup.sh && .venv/bin/python -m pytest"):
        assert command in text, f"README.md lost its command {command!r}"
