"""The ``flutter-gym`` command: simulate, sweep, reproduce, evaluate, train, benchmark and bench.

One module per command, each with ``add_parser(subparsers)`` and its handler ``run(args)``;
``--json`` prints one machine-readable document on stdout (logs and progress on stderr).
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
import traceback
from collections.abc import Sequence

from .. import __version__
from ..validation import InputError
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


def _fail(args: argparse.Namespace, message: str) -> None:
    print(f"flutter-gym {args.command}: {message}", file=sys.stderr)
    if getattr(args, "json", False):  # the caller still gets one document
        print(json.dumps({"error": message}))


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``flutter-gym`` with ``argv`` (default ``sys.argv[1:]``); returns the exit code.

    Bad input (:class:`~flutter_gym.validation.InputError`, and argparse's own errors) is one
    line on stderr and exit 2; a system error (``OSError``: a missing directory, a full disk)
    one line and exit 1; anything else is a bug: its traceback, a line asking to report it,
    exit 1."""
    args = build_parser().parse_args(argv)
    configure_logging()
    try:
        tail = getattr(args, "tail", None)
        if tail is not None and not 0.0 < tail <= 1.0:
            raise InputError(f"--tail must be in (0, 1], got {tail!r}")
        return int(args.func(args) or 0)
    except InputError as err:
        _fail(args, str(err))
        return 2
    except OSError as err:
        _fail(args, f"{type(err).__name__}: {err}")
        return 1
    except Exception as err:
        traceback.print_exc()
        _fail(
            args,
            f"internal error ({type(err).__name__}: {err}); this is a bug in flutter_gym {__version__}: "
            "please report it to the maintainers with the traceback above and the command line",
        )
        return 1
