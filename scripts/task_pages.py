"""Write docs/tasks/<env id>.md for every registered flutter_gym task from its env class's
docstring (the single source of a task's reference).

    python scripts/task_pages.py           # (re)write the pages
    python scripts/task_pages.py --check   # exit 1 if a page differs from its docstring
"""

from __future__ import annotations

import argparse
import importlib
import inspect
import re
import sys
from pathlib import Path

import gymnasium as gym

import flutter_gym  # noqa: F401  (registers the tasks)

ROOT = Path(__file__).resolve().parents[1]
PAGES = ROOT / "docs" / "tasks"
#: The sections every task docstring carries, in this order (Gymnasium's, plus the vector env).
SECTIONS = (
    "Description",
    "Action Space",
    "Observation Space",
    "Rewards",
    "Starting State",
    "Episode End",
    "Arguments",
    "Vectorized environment",
    "Version History",
)


def task_ids() -> list[str]:
    """Every registered env id whose entry point lies in flutter_gym."""
    return sorted(
        i
        for i, spec in gym.registry.items()
        if isinstance(spec.entry_point, str) and spec.entry_point.startswith("flutter_gym.")
    )


def env_class(env_id: str) -> type:
    module, name = str(gym.registry[env_id].entry_point).split(":")
    return getattr(importlib.import_module(module), name)


def sections(doc: str) -> list[str]:
    """The ``## `` headings of a docstring, in order."""
    return re.findall(r"^## (.+?)\s*$", inspect.cleandoc(doc), re.M)


def render(env_id: str) -> str:
    """The Markdown page of one task."""
    cls = env_class(env_id)
    doc = inspect.cleandoc(cls.__doc__ or "")
    doc = re.sub(r":(?:func|class|data|mod|meth|attr):`~?([^`]+)`", r"``\1``", doc)
    summary, _, body = doc.partition("\n")
    source = f"{cls.__module__}.{cls.__qualname__}"
    kwargs = gym.registry[env_id].kwargs
    registered = (
        f"\nRegistered with `{', '.join(f'{k}={v!r}' for k, v in sorted(kwargs.items()))}`, which the "
        "defaults below give way to.\n"
        if kwargs
        else ""
    )
    return (
        f"# `{env_id}`\n\n{summary}\n{registered}\n"
        f"<!-- generated from the docstring of {source} by `python scripts/task_pages.py`; edit the docstring -->\n"
        f"{body.rstrip()}\n"
    )


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="only compare; exit 1 on a difference")
    args = ap.parse_args()
    PAGES.mkdir(parents=True, exist_ok=True)
    stale = []
    for env_id in task_ids():
        path, text = PAGES / f"{env_id}.md", render(env_id)
        if not path.is_file() or path.read_text() != text:
            stale.append(path)
            if not args.check:
                path.write_text(text)
    for path in stale:
        print(("differs: " if args.check else "wrote ") + str(path.relative_to(ROOT)))
    return 1 if args.check and stale else 0


if __name__ == "__main__":
    sys.exit(main())
