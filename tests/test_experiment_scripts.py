"""Every study script under experiments/ (and every Python script under scripts/) starts: its
``--help`` exits 0 with a usage line, run as a subprocess from an empty directory with the
checkout on PYTHONPATH."""

from __future__ import annotations

import ast
import os
import subprocess
import sys
from pathlib import Path

import pytest

from tests.helpers import ROOT


def _is_script(path: Path) -> bool:
    """A module with an ``if __name__ == "__main__":`` block."""
    for node in ast.parse(path.read_text()).body:
        if isinstance(node, ast.If) and "__main__" in ast.unparse(node.test) and "__name__" in ast.unparse(node.test):
            return True
    return False


STUDY_FILES = sorted(ROOT.glob("experiments/*/*.py"))
SCRIPTS = [p for p in STUDY_FILES + sorted(ROOT.glob("scripts/*.py")) if _is_script(p)]


def _env() -> dict[str, str]:
    path = os.environ.get("PYTHONPATH", "")
    return {**os.environ, "PYTHONPATH": str(ROOT) + (os.pathsep + path if path else ""), "MPLBACKEND": "Agg"}


def test_the_studies_have_scripts_and_every_other_module_is_imported_by_one():
    assert len([p for p in SCRIPTS if p.parts[-3] == "experiments"]) >= 5
    for path in STUDY_FILES:
        if path in SCRIPTS:
            continue
        siblings = [p.read_text() for p in SCRIPTS if p.parent == path.parent]
        assert any(f"from {path.stem} import" in s or f"import {path.stem}" in s for s in siblings), (
            f"{path.relative_to(ROOT)} is neither a script nor imported by a script of its study"
        )


@pytest.mark.parametrize("script", SCRIPTS, ids=[str(p.relative_to(ROOT)) for p in SCRIPTS])
def test_help_exits_0_with_usage(script, tmp_path):
    run = subprocess.run(
        [sys.executable, str(script), "--help"], cwd=tmp_path, env=_env(), capture_output=True, text=True, timeout=300
    )
    assert run.returncode == 0, run.stderr[-3000:]
    assert run.stdout.startswith("usage:") and script.name in run.stdout.splitlines()[0]
    assert list(tmp_path.iterdir()) == []  # --help writes nothing
