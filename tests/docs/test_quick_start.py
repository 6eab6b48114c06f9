"""The README's quick start works as written: its Python block runs, its cheap ``flutter-gym``
lines run and write what they name, and every ``flutter-gym`` line parses with the CLI's parser.
The block and the lines are read from whatever sits under ``## Quick start``."""

from __future__ import annotations

import json
import os
import re
import shlex
import subprocess
import sys

import pytest

from flutter_gym.cli import build_parser
from tests.helpers import ROOT

#: the quick-start subcommands run here: seconds each
CHEAP = ("simulate", "sweep")
#: the others, not run, and why (each is still parsed by the CLI's parser)
NOT_RUN = {
    "train": "trains a policy for minutes (tests/training runs train with small numbers)",
    "benchmark": "the whole protocol: trains and tests every seed, an hour or more (tests/test_benchmark_protocol.py)",
    "evaluate": "the main job, minutes (scripts/check_wheel.sh runs it in CI, tests/evaluation with 2 episodes)",
    "reproduce": "paper figures, minutes (tests/paper/test_reproduce.py)",
    "bench": "speed benchmarks time themselves for minutes (flutter-gym bench)",
}


def quick_start() -> str:
    text = (ROOT / "README.md").read_text()
    m = re.search(r"^## Quick start[ \t]*\n(.*?)(?=^## |\Z)", text, re.S | re.M)
    assert m, "README.md has no '## Quick start' section"
    return m.group(1)


def blocks(section: str, lang: str) -> list[str]:
    return re.findall(rf"^```{lang}[ \t]*\n(.*?)^```", section, re.S | re.M)


def commands(section: str) -> list[list[str]]:
    """The ``flutter-gym`` command lines of the bash blocks (continuations joined, comments dropped)."""
    out = []
    for block in blocks(section, "(?:bash|sh|console|shell)"):
        for line in re.sub(r"\\\n", " ", block).splitlines():
            argv = shlex.split(line, comments=True)
            if argv and argv[0] == "flutter-gym":
                out.append(argv)
    return out


COMMANDS = commands(quick_start())


def _env() -> dict[str, str]:
    path = os.environ.get("PYTHONPATH", "")
    return {**os.environ, "PYTHONPATH": str(ROOT) + (os.pathsep + path if path else ""), "MPLBACKEND": "Agg"}


def _param(i: int, argv: list[str]):
    why = NOT_RUN.get(argv[1], f"not known to be cheap: add {argv[1]!r} to CHEAP in {__name__} to run it")
    marks = [] if argv[1] in CHEAP else [pytest.mark.skip(reason=why)]
    return pytest.param(argv, id=f"{i}-{argv[1]}", marks=marks)


def test_the_quick_start_has_a_python_block_and_commands():
    section = quick_start()
    assert len(blocks(section, "python")) == 1, "one ```python block under '## Quick start'"
    assert COMMANDS, "no flutter-gym line in the quick start's bash blocks"


def test_python_block_runs(tmp_path):
    (code,) = blocks(quick_start(), "python")
    run = subprocess.run(
        [sys.executable, "-c", code], cwd=tmp_path, env=_env(), capture_output=True, text=True, timeout=900
    )
    assert run.returncode == 0, run.stderr[-3000:]


def test_every_command_parses():
    parser = build_parser()
    for argv in COMMANDS:
        args = parser.parse_args(argv[1:])  # exits (SystemExit) on an unknown option or value
        assert args.command == argv[1]


@pytest.mark.parametrize("argv", [_param(i, a) for i, a in enumerate(COMMANDS)])
def test_command_runs(argv, tmp_path):
    run = subprocess.run(
        [sys.executable, "-m", "flutter_gym.cli", *argv[1:]],
        cwd=tmp_path,
        env=_env(),
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert run.returncode == 0, run.stderr[-3000:]
    if "--json" in argv:
        assert isinstance(json.loads(run.stdout), dict)
    for flag in ("--plot", "--out"):
        if flag in argv:
            written = tmp_path / argv[argv.index(flag) + 1]
            assert written.is_file() and written.stat().st_size > 1000, written
