"""Every pointer from the package into the documentation names a page and a section that exist.

The package's docstrings say what a module does and leave the method, its
formulas and the measured figures to ``docs/`` (each in one place); they point
there as ``(docs/method.md, 'The sun pass')`` or with several sections,
``(docs/method.md, 'The continuous density', 'The billboards')``. A section
that is renamed or removed would leave such a pointer stale.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

import cavis

ROOT = Path(cavis.__file__).parent
DOCS = ROOT.parent / "docs"
#: ``docs/PAGE.md`` (or the checkout's BENCHMARKS.md and README.md) and the quoted section titles that follow it
POINTER = re.compile(r"((?:docs/[\w/]+|BENCHMARKS|README)\.md)((?:,\s*(?:'[^']+'|\"[^\"]+\"))+)")
TITLE = re.compile(r"'([^']+)'|\"([^\"]+)\"")


def _pointers():
    out = []
    for path in sorted(ROOT.rglob("*.py")):
        text = " ".join(path.read_text().split())  # a pointer may be wrapped over lines
        for match in POINTER.finditer(text):
            for single, double in TITLE.findall(match.group(2)):
                out.append((path.relative_to(ROOT.parent).as_posix(), match.group(1), single or double))
    return out


def _headings(page):
    lines = (DOCS.parent / page).read_text().splitlines()
    # a heading's code spans count as plain text ('"auto"' names the heading ``"auto"``), and one may be
    # named without the command that ends it in BENCHMARKS.md ('Cloud statistics (`cavis bench stats`)')
    titles = {re.sub(r"^#+\s*", "", line).replace("`", "").strip() for line in lines if line.startswith("#")}
    return titles | {re.sub(r"\s*\([^()]*\)$", "", title) for title in titles}


POINTERS = _pointers()


def test_the_package_points_into_the_docs():
    # the pattern finds them: a change of the pointers' form would otherwise leave nothing checked
    assert len(POINTERS) >= 40
    assert {page for _, page, _ in POINTERS} >= {"docs/method.md", "docs/analysis.md", "docs/explore.md"}


@pytest.mark.parametrize(("module", "page", "section"), POINTERS, ids=[f"{m}:{s}" for m, _, s in POINTERS])
def test_a_pointer_names_a_section_of_its_page(module, page, section):
    assert (DOCS.parent / page).is_file(), f"{module} points to {page}, which does not exist"
    assert section in _headings(page), f"{module} points to {page}, '{section}': no such heading"


def test_a_renamed_section_is_caught():
    text = "the rules (docs/method.md, 'The transition rules', \"No such section\")"
    found = [(page, single or double) for page, titles in POINTER.findall(text)
             for single, double in TITLE.findall(titles)]
    assert found == [("docs/method.md", "The transition rules"), ("docs/method.md", "No such section")]
    assert found[0][1] in _headings("docs/method.md")
    assert found[1][1] not in _headings("docs/method.md")
