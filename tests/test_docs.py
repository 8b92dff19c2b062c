"""The documentation's references resolve inside the repository (a clone has nothing beside it)."""

import re

import pytest

from tests.conftest import ROOT

DOCS = ["README.md", "data/README.md", "docs/paper.md"]
# made by running it
GENERATED = {"reports", "case_files", ".numba-cache", ".workbook-cache", ".venv", ".venv-pycrash"}


def references(text):
    """Repository paths a document names: markdown link targets and backticked paths with a '/'."""
    found = re.findall(r"\]\(([^)#\s]+)\)", text)
    found += [t for t in re.findall(r"`([^`\s]+)`", text) if "/" in t]
    return [r for r in found if not re.match(r"(/|[a-z]+://|\.venv/bin/)", r) and "<" not in r]


@pytest.mark.parametrize("doc", DOCS)
def test_every_reference_resolves_inside_the_repository(doc):
    path = ROOT / doc
    refs = references(path.read_text())
    assert refs, "no references found: the pattern is broken"
    for ref in refs:
        target = (path.parent / ref).resolve()
        if not target.exists():
            target = (ROOT / ref).resolve()  # the README's paths are from the repository root
        assert target.is_relative_to(ROOT), f"{doc}: {ref} is outside the repository"
        generated = target.relative_to(ROOT).parts[0] in GENERATED
        assert target.exists() or generated, f"{doc}: {ref} does not exist"
