"""``flutter-gym reproduce``: the paper's Figs. 2-10 through :mod:`flutter_gym.paper.reproduce`.

The run writes its PNGs, ``results.json`` and ``REPORT.md`` into ``--out`` (default
``./out/paper``); ``--update-report`` rewrites the committed ``docs/paper/`` of a source
checkout instead. It runs in a child process (the run uses a process pool of its own); with
``--json`` the child's log goes to stderr and stdout carries one JSON document.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

from ..paper import FIGURES, add_arguments, output_dir

__all__ = ["add_parser", "reproduce_command", "run"]


def reproduce_command(args: argparse.Namespace) -> list[str]:
    """The child process's command line for the parsed ``reproduce`` options."""
    cmd = [sys.executable, "-m", "flutter_gym.paper.reproduce"]
    for f in args.figure or []:
        cmd += ["--figure", f]
    if args.no_report:
        cmd.append("--no-report")
    if args.update_report:
        cmd.append("--update-report")
    elif args.out is not None:
        cmd += ["--out", str(args.out)]
    return cmd


def run(args: argparse.Namespace) -> int:
    """Handler of ``flutter-gym reproduce``."""
    out = output_dir(args.out, args.update_report)  # ValueError (installed package) before the run
    started = time.time()
    rc = subprocess.call(reproduce_command(args), stdout=sys.stderr if args.json else None)
    if args.json:

        def written(p: Path) -> str | None:
            return str(p) if p.is_file() and p.stat().st_mtime >= started - 1.0 else None

        results = out / "results.json"
        timings = json.loads(results.read_text()).get("timings_s", {}) if written(results) else {}
        print(
            json.dumps(
                {
                    "returncode": rc,
                    "out": str(out),
                    "figures": list(args.figure or FIGURES),
                    "results": written(results),
                    "report": written(out / "REPORT.md"),
                    "timings_s": timings,
                },
                indent=2,
            )
        )
    return rc


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Register ``reproduce [--figure N] [--no-report] [--out DIR | --update-report] [--json]``."""
    ap = subparsers.add_parser("reproduce", help="regenerate the paper's Figs. 2-10 and their report (./out/paper)")
    add_arguments(ap)
    ap.add_argument("--json", action="store_true", help="print one JSON document (the run's log goes to stderr)")
    ap.set_defaults(func=run)
    return ap
