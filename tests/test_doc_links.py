"""Every relative link of the README, docs/ and the data READMEs points at a file that exists and,
where it names a section (``#anchor``), at a heading of that file (GitHub's anchors: lower case,
punctuation dropped, spaces as hyphens)."""
from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md")), *sorted((ROOT / "data").glob("*/README.md"))]
LINK = re.compile(r"\[[^\]]*\]\(([^)\s]+)\)")


def anchor(heading: str) -> str:
    text = re.sub(r"[^\w\- ]", "", heading.strip().lower().replace("`", ""))
    return text.replace(" ", "-")


def anchors(path: Path) -> set[str]:
    return {anchor(m.group(1)) for m in re.finditer(r"^#+ (.+)$", path.read_text(), re.M)}


@pytest.mark.parametrize("page", PAGES, ids=lambda p: str(p.relative_to(ROOT)))
def test_relative_links_resolve(page):
    broken = []
    for target in LINK.findall(page.read_text()):
        if re.match(r"[a-z]+:", target):          # http:, https:, mailto:
            continue
        file, _, section = target.partition("#")
        dest = (page.parent / file).resolve() if file else page
        if not dest.exists():
            broken.append(target)
        elif section and dest.suffix == ".md" and section not in anchors(dest):
            broken.append(target)
    assert broken == []


def test_the_anchor_rule():
    assert anchor("Faults, kills and soaks") == "faults-kills-and-soaks"
    assert anchor("The sampler's kernel in chunks") == "the-samplers-kernel-in-chunks"
