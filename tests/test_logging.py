"""Library messages go through ``logging``; only the CLI front ends print."""

from __future__ import annotations

import logging
import re

from flutter_gym.cli import configure_logging
from tests.helpers import PACKAGE

#: Front ends that print: the CLI, the benchmark tables, the paper run (a ``python -m`` script).
PRINTING = ("cli/", "benchmarks/", "paper/")


def test_the_cli_shows_library_messages_on_stderr(capsys):
    configure_logging()
    configure_logging()  # idempotent: one handler
    logging.getLogger("flutter_gym.training.train").info("train: algo=ppo")
    logging.getLogger("flutter_gym.evaluation.harness").debug("not shown")
    out = capsys.readouterr()
    assert out.err == "flutter-gym train: algo=ppo\n" and out.out == ""


def test_no_print_in_library_modules():
    found = []
    for path in sorted(PACKAGE.rglob("*.py")):
        rel = path.relative_to(PACKAGE).as_posix()
        if rel.startswith(PRINTING):
            continue
        found += [
            f"{rel}:{i}"
            for i, line in enumerate(path.read_text().splitlines(), 1)
            if re.search(r"(?<![\w.])print\(", line)
        ]
    assert not found, "library modules log (logging.getLogger(__name__)), they do not print: " + ", ".join(found)
