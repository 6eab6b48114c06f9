"""The repository documents itself: every relative link of its Markdown files resolves to a
committed file, and LICENSE / CITATION.cff agree with the package."""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

import pytest

import flutter_gym
from flutter_gym.paths import source_checkout

ROOT = source_checkout()
pytestmark = pytest.mark.skipif(ROOT is None, reason="needs the source checkout")

#: Inline links and images ``[text](target)``, and reference definitions ``[id]: target``.
_LINK = re.compile(r"!?\[[^\]]*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)|^\s*\[[^\]]+\]:\s*(\S+)", re.M)
_CODE = re.compile(r"```.*?```|`[^`\n]*`", re.S)


def _committed() -> set[str]:
    out = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, capture_output=True, text=True, check=True).stdout
    return {p for p in out.split("\0") if p}


def relative_links(text: str) -> list[str]:
    """The relative link targets of a Markdown text (code spans and blocks excluded), without
    their ``#fragment``."""
    targets = []
    for m in _LINK.finditer(_CODE.sub("", text)):
        target = m.group(1) or m.group(2)
        if re.match(r"^[a-z][a-z0-9+.-]*:", target, re.I) or target.startswith("#"):
            continue  # http:, mailto:, ... and links within the page
        targets.append(target.split("#", 1)[0])
    return targets


def test_link_parser():
    text = ("see [the model](docs/model.md#damping) and ![fig](a/b.png \"t\"), [web](https://x.org), "
            "[here](#top), `[not](code.md)`\n```\n[no](block.md)\n```\n[ref]: ../up.md\n")
    assert relative_links(text) == ["docs/model.md", "a/b.png", "../up.md"]


def test_every_relative_link_resolves_to_a_committed_file():
    committed = _committed()
    dirs = {str(Path(p).parent) for p in committed}
    broken = []
    for md in sorted(p for p in committed if p.endswith(".md")):
        base = (ROOT / md).parent
        for target in relative_links((ROOT / md).read_text()):
            resolved = (base / target).resolve()
            try:
                rel = str(resolved.relative_to(ROOT.resolve()))
            except ValueError:
                broken.append(f"{md}: {target} (outside the repository)")
                continue
            if rel not in committed and rel not in dirs:
                broken.append(f"{md}: {target}")
    assert broken == []


def test_license_and_citation_match_the_package():
    import yaml

    pyproject = (ROOT / "pyproject.toml").read_text()
    assert re.search(r'^license = "MIT"$', pyproject, re.M)
    assert (ROOT / "LICENSE").read_text().startswith("MIT License")
    cff = yaml.safe_load((ROOT / "CITATION.cff").read_text())
    assert cff["version"] == flutter_gym.__version__ and cff["license"] == "MIT"
    paper = cff["references"][0]
    assert (paper["journal"], paper["year"], paper["volume"]) == ("AIAA Journal", 1991, 29)


def test_no_reference_to_documents_outside_the_repository():
    """The model is documented in docs/model.md; no committed text points to a design file
    that is not part of the repository."""
    offenders = []
    for rel in sorted(_committed()):
        if rel.endswith((".py", ".md", ".yml", ".toml", ".sh", ".cff", ".txt")):
            if "DESIGN" + ".md" in (ROOT / rel).read_text(errors="replace"):
                offenders.append(rel)
    assert offenders == []
