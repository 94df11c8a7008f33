"""Every relative link in README.md and docs/*.md points at a file that exists.

Markdown links and images ``[text](target)`` outside fenced code blocks are
checked; web addresses are skipped. A ``#fragment`` on a markdown target (or a
bare ``#fragment``) must name a heading of that file, by GitHub's rule: lower
case, punctuation other than ``-`` and ``_`` dropped, spaces to ``-``.
"""

import pathlib
import re

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
LINK = re.compile(r"!?\[[^\]]*\]\(([^)\s]+)(?:\s+\"[^\"]*\")?\)")
FENCE = re.compile(r"^```.*?^```", re.S | re.M)


def _text(path: pathlib.Path) -> str:
    """The page without its fenced code blocks and inline code spans."""
    return re.sub(r"`[^`\n]*`", "", FENCE.sub("", path.read_text(encoding="utf-8")))


def _anchors(path: pathlib.Path) -> set[str]:
    heads = re.findall(r"^#{1,6}\s+(.*?)\s*$", FENCE.sub("", path.read_text("utf-8")), re.M)
    return {re.sub(r"[^\w\- ]", "", h.lower().replace("`", "")).replace(" ", "-") for h in heads}


def _links(path: pathlib.Path) -> list[str]:
    return [t for t in LINK.findall(_text(path)) if not re.match(r"[a-z]+:", t)]


def test_pages_have_links():
    assert (ROOT / "README.md").is_file() and len(PAGES) >= 8
    assert len(_links(ROOT / "README.md")) >= 10


@pytest.mark.parametrize("page", PAGES, ids=lambda p: p.name)
def test_relative_links_resolve(page):
    broken = []
    for target in _links(page):
        file, _, frag = target.partition("#")
        dest = (page.parent / file).resolve() if file else page
        if not dest.exists():
            broken.append(target)
        elif frag and dest.suffix == ".md" and frag not in _anchors(dest):
            broken.append(target)
    assert not broken, f"{page.name}: broken links {broken}"
