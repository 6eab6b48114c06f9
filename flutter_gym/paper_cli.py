"""``flutter-gym reproduce``: run ``scripts/paper/reproduce.py`` of the source checkout.

The script regenerates the paper's Figs. 2-10 (PNGs under ``scripts/paper/``), writes
``scripts/paper/results.json`` and renders ``scripts/paper/REPORT.md``. It runs in a child
process (the script uses a process pool of its own).
"""

from __future__ import annotations

import argparse
import subprocess
import sys
from pathlib import Path

__all__ = ["add_reproduce_parser", "reproduce_script"]

FIGURES = ("2", "3", "4", "5", "6", "7", "8", "9", "10", "beyond")


def reproduce_script() -> Path:
    """Path of ``scripts/paper/reproduce.py`` next to the package (a source checkout)."""
    from .paths import source_checkout

    root = source_checkout()
    return (root if root is not None else Path("scripts/paper/missing")) / "scripts" / "paper" / "reproduce.py"


def _cmd_reproduce(args: argparse.Namespace) -> int:
    script = reproduce_script()
    if not script.exists():
        print("flutter-gym reproduce: scripts/paper/reproduce.py is part of the source checkout; run from a clone",
              file=sys.stderr)
        return 2
    cmd = [sys.executable, str(script)]
    for f in args.figure or []:
        cmd += ["--figure", f]
    if args.no_report:
        cmd.append("--no-report")
    return subprocess.call(cmd)


def add_reproduce_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Register ``reproduce [--figure N] [--no-report]`` on the ``flutter-gym`` subparsers."""
    ap = subparsers.add_parser("reproduce", help="regenerate the paper's Figs. 2-10 and scripts/paper/REPORT.md")
    ap.add_argument("--figure", action="append", choices=FIGURES,
                    help="only this figure (repeatable; 'beyond': class map and basin maps); default all")
    ap.add_argument("--no-report", action="store_true", help="do not regenerate REPORT.md")
    ap.set_defaults(func=_cmd_reproduce)
    return ap
