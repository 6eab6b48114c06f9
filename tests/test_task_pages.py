"""Each task's docs page is its env docstring, rendered (scripts/task_pages.py), and each
docstring carries Gymnasium's sections."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location("task_pages", ROOT / "scripts" / "task_pages.py")
task_pages = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(task_pages)


def test_every_task_is_found():
    assert {"PanelFlutterPullUp-v0"} <= set(task_pages.task_ids())


@pytest.mark.parametrize("env_id", task_pages.task_ids())
def test_the_docstring_has_gymnasiums_sections_in_order(env_id):
    doc = task_pages.env_class(env_id).__doc__ or ""
    assert tuple(task_pages.sections(doc)) == task_pages.SECTIONS


@pytest.mark.parametrize("env_id", task_pages.task_ids())
def test_the_page_is_the_rendered_docstring(env_id):
    page = ROOT / "docs" / "tasks" / f"{env_id}.md"
    assert page.is_file(), f"run python scripts/task_pages.py to write {page.name}"
    assert page.read_text() == task_pages.render(env_id), f"{page.name} is stale: run python scripts/task_pages.py"
