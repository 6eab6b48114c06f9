"""``flutter-gym bench``: every speed claim as ratios side by side (:mod:`flutter_gym.benchmarks`)."""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import sys
import time
from typing import TextIO

from ..benchmarks import bench

__all__ = ["add_parser", "run"]


class _Tee(io.TextIOBase):
    """A text stream that forwards to ``stream`` and keeps a copy of the text."""

    def __init__(self, stream: TextIO) -> None:
        self.stream = stream
        self.parts: list[str] = []

    def write(self, text: str) -> int:
        self.parts.append(text)
        return self.stream.write(text)

    def flush(self) -> None:
        self.stream.flush()


def run(args: argparse.Namespace) -> int:
    """Handler of ``flutter-gym bench``."""
    argv = (["--quick"] if args.quick else []) + sum((["--only", s] for s in args.only or []), [])
    if not args.json:
        return int(bench.main(argv) or 0)
    tee = _Tee(sys.stderr)  # the tables go to stderr as they are printed, and into the document
    t0 = time.perf_counter()
    with contextlib.redirect_stdout(tee):
        rc = int(bench.main(argv) or 0)
    print(
        json.dumps(
            {
                "returncode": rc,
                "quick": bool(args.quick),
                "sections": args.only or "all",
                "seconds": time.perf_counter() - t0,
                "output": "".join(tee.parts).splitlines(),
            },
            indent=2,
        )
    )
    return rc


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register ``flutter-gym bench``."""
    bench = subparsers.add_parser("bench", help="every speed claim as ratios side by side (flutter_gym/benchmarks)")
    bench.add_argument("--quick", action="store_true")
    bench.add_argument(
        "--only",
        action="append",
        help="a section: core, flutter, sweeps, env, randomized, render; and, only when named, "
        "continuation, subnormal, threads",
    )
    bench.add_argument(
        "--json",
        action="store_true",
        help="print one JSON document holding the printed tables (shown on stderr as they run)",
    )
    bench.set_defaults(func=run)
