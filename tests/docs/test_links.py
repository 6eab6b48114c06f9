"""The repository documents itself: every relative link of its Markdown files resolves to a
committed file (and its ``#fragment`` to a heading there), the documents and docstrings speak
about the project as it is (no development history, no measured study numbers in
docstrings), and LICENSE / CITATION.cff agree with the package."""

from __future__ import annotations

import ast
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


def relative_links(text: str, fragments: bool = False) -> list:
    """The relative link targets of a Markdown text (code spans and blocks excluded), without
    their ``#fragment`` (with ``fragments``: ``(path, fragment)`` pairs, path ``""`` for a link
    within the page, fragment ``""`` when there is none)."""
    targets = []
    for m in _LINK.finditer(_CODE.sub("", text)):
        target = m.group(1) or m.group(2)
        if re.match(r"^[a-z][a-z0-9+.-]*:", target, re.I):
            continue  # http:, mailto:, ...
        path, _, frag = target.partition("#")
        if fragments:
            targets.append((path, frag))
        elif path:
            targets.append(path)
    return targets


def heading_anchors(text: str) -> set[str]:
    """GitHub's anchors of a Markdown text's headings: lower case, punctuation other than
    ``-`` and ``_`` dropped, spaces to ``-``; a repeated heading gets ``-1``, ``-2``, ..."""
    anchors: set[str] = set()
    for line in re.sub(r"```.*?```", "", text, flags=re.S).splitlines():
        m = re.match(r"^#{1,6}\s+(.*?)\s*#*\s*$", line)
        if not m:
            continue
        slug = re.sub(r"[^\w\- ]", "", m.group(1).lower()).replace(" ", "-")
        anchor, k = slug, 0
        while anchor in anchors:
            k += 1
            anchor = f"{slug}-{k}"
        anchors.add(anchor)
    return anchors


def test_link_parser():
    text = (
        'see [the model](docs/model.md#damping) and ![fig](a/b.png "t"), [web](https://x.org), '
        "[here](#top), `[not](code.md)`\n```\n[no](block.md)\n```\n[ref]: ../up.md\n"
    )
    assert relative_links(text) == ["docs/model.md", "a/b.png", "../up.md"]
    assert relative_links(text, fragments=True) == [
        ("docs/model.md", "damping"),
        ("a/b.png", ""),
        ("", "top"),
        ("../up.md", ""),
    ]


def test_heading_anchors_follow_github():
    text = (
        "# Top\n## The environment: observation, action, reward\n## Speed (`bench --only env`)\n"
        "## Top\n```\n# not a heading\n```\n"
    )
    assert heading_anchors(text) == {
        "top",
        "the-environment-observation-action-reward",
        "speed-bench---only-env",
        "top-1",
    }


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


def test_every_link_fragment_names_a_heading():
    """``file.md#fragment`` and ``#fragment`` links point to a heading of that page."""
    committed = _committed()
    broken = []
    for md in sorted(p for p in committed if p.endswith(".md")):
        base = (ROOT / md).parent
        for path, frag in relative_links((ROOT / md).read_text(), fragments=True):
            if not frag or (path and not path.endswith(".md")):
                continue
            target = (base / path).resolve() if path else (ROOT / md)
            if target.is_file() and frag not in heading_anchors(target.read_text()):
                broken.append(f"{md}: {path}#{frag}")
    assert broken == []


#: Phrases of a development diary: rounds of work, working periods, scratch experiments, past machines.
_HISTORY = re.compile(
    r"scratch|previous (vm|machine|session)|\bround [0-9]|\bsession\b|not committed"
    r"|\bthe issue\b|\bissue [0-9]+|earlier versions?\b|of their day",
    re.I,
)
#: Measured numbers that belong in docs/ next to their script, not in a docstring
#: (targets, e.g. "target <= 10 ms", are allowed).
_STUDY = re.compile(
    r"\b[0-9][0-9.]* ?(ns|us|ms)\b|measured on|\bmedian [0-9]|\(best [0-9]"
    r"|[0-9.]+ ?x (faster|slower)",
    re.I,
)


def _docstrings(path: Path):
    tree = ast.parse(path.read_text())
    for node in ast.walk(tree):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)):
            doc = ast.get_docstring(node, clean=False)
            if doc:
                yield node.body[0].lineno, doc


def test_documents_and_docstrings_do_not_narrate_history():
    offenders = []
    for rel in sorted(_committed()):
        if rel.endswith(".md"):
            texts = [(1, (ROOT / rel).read_text())]
        elif rel.startswith("flutter_gym/") and rel.endswith(".py"):
            texts = list(_docstrings(ROOT / rel))
        else:
            continue
        for line0, text in texts:
            for i, line in enumerate(text.splitlines()):
                if _HISTORY.search(line):
                    offenders.append(f"{rel}:{line0 + i}: {line.strip()}")
    assert offenders == []


def test_docstrings_carry_no_measured_numbers():
    offenders = []
    for rel in sorted(p for p in _committed() if p.startswith("flutter_gym/") and p.endswith(".py")):
        for line0, doc in _docstrings(ROOT / rel):
            for i, line in enumerate(doc.splitlines()):
                if _STUDY.search(line) and "target" not in line:
                    offenders.append(f"{rel}:{line0 + i}: {line.strip()}")
    assert offenders == []


def test_history_and_study_patterns_catch_what_they_should():
    assert _HISTORY.search("scratch variants, not committed") and _HISTORY.search("on the previous VM")
    assert not _HISTORY.search("two DAgger rounds of 256 episodes")
    assert _STUDY.search("measured on a 2-core VM: 300-500 us") and _STUDY.search("a median 11 % (best 27 %)")
    assert not _STUDY.search("one tau is 0.0243 s; 15 % of the 65.8 the window allows")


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


def readme_layout() -> tuple[list[str], list[str]]:
    """The README's layout block: (names listed under ``flutter_gym/``, top-level entries)."""
    text = (ROOT / "README.md").read_text()
    block = re.search(r"^## Layout\s*\n+```\n(.*?)```", text, re.S | re.M)
    assert block, "README.md has no ## Layout code block"
    inner, top = [], []
    for line in block.group(1).splitlines():
        if re.match(r"^\S", line):
            top.append(line.split()[0])
        elif re.match(r"^  \S", line):  # an entry under flutter_gym/ (deeper lines continue one)
            head = re.split(r"\s{2,}", line.strip())[0]
            inner += [name.strip() for name in head.split(",")]
    return inner, top


def test_readme_layout_matches_the_tree():
    inner, top = readme_layout()
    assert top[0] == "flutter_gym/"
    for entry in top:
        assert (ROOT / entry).is_dir(), entry
    pkg = ROOT / "flutter_gym"
    missing = [n for n in inner if not ((pkg / n[:-1]).is_dir() if n.endswith("/") else (pkg / f"{n}.py").is_file())]
    assert missing == []
    packages = sorted(
        p.name for p in pkg.iterdir() if p.is_dir() and not p.name.startswith(("_", ".")) and p.name != "__pycache__"
    )
    listed = {n.rstrip("/") for n in inner}
    assert [p for p in packages if p not in listed] == []
