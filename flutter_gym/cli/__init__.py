"""The ``flutter-gym`` command: simulate, sweep, reproduce, evaluate, train, benchmark and bench.

One module per command, each with ``add_parser(subparsers)`` and its handler ``run(args)``;
``--json`` prints one machine-readable document on stdout (logs and progress on stderr).
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
from collections.abc import Sequence

from .. import __version__
from . import bench, benchmark, evaluate, reproduce, simulate, sweep, train
from .common import add_params_arguments, maneuver_from_args, params_from_args

__all__ = ["add_params_arguments", "build_parser", "main", "maneuver_from_args", "params_from_args"]

#: The command modules, in the order of ``flutter-gym --help``.
COMMANDS = (simulate, sweep, reproduce, evaluate, train, benchmark, bench)


class _StderrHandler(logging.Handler):
    """Writes each record to the current ``sys.stderr`` (which tests and callers may swap)."""

    def emit(self, record: logging.LogRecord) -> None:
        try:
            sys.stderr.write(self.format(record) + "\n")
            sys.stderr.flush()
        except Exception:  # pragma: no cover - logging must not raise
            self.handleError(record)


def configure_logging(level: int = logging.INFO) -> None:
    """Show the library's messages (``flutter_gym.*`` loggers) on stderr as
    ``flutter-gym <message>``; idempotent."""
    log = logging.getLogger("flutter_gym")
    if not any(isinstance(h, _StderrHandler) for h in log.handlers):
        handler = _StderrHandler()
        handler.setFormatter(logging.Formatter("flutter-gym %(message)s"))
        log.addHandler(handler)
    log.setLevel(level)


def build_parser() -> argparse.ArgumentParser:
    """The parser of every ``flutter-gym`` command."""
    ap = argparse.ArgumentParser(prog="flutter-gym", description=__doc__.split("\n")[0])
    ap.add_argument("--version", action="version", version=f"flutter-gym {__version__}")
    sub = ap.add_subparsers(dest="command", required=True)
    for command in COMMANDS:
        command.add_parser(sub)
    return ap


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``flutter-gym`` with ``argv`` (default ``sys.argv[1:]``); returns the exit code."""
    args = build_parser().parse_args(argv)
    configure_logging()
    try:
        tail = getattr(args, "tail", None)
        if tail is not None and not 0.0 < tail <= 1.0:
            raise ValueError(f"--tail must be in (0, 1], got {tail!r}")
        return int(args.func(args) or 0)
    except (ValueError, TypeError) as err:
        print(f"flutter-gym {args.command}: {err}", file=sys.stderr)
        if getattr(args, "json", False):  # the caller still gets one document
            print(json.dumps({"error": str(err)}))
        return 2
