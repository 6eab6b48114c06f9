"""Reproduction of Sipcic & Morino (1991), Figs. 2-10 (``flutter-gym reproduce``).

:mod:`~flutter_gym.paper.reproduce` computes every figure and number into an output
directory (default ``./out/paper``); :mod:`~flutter_gym.paper.report` renders ``REPORT.md``
from its ``results.json``. The committed report of a source checkout (``docs/paper/``)
changes only with ``--update-report``. This module stays light (no numerics imported), so the
CLI can build its parser from it.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from ..paths import PAPER_OUT_DIR, paper_report_dir

__all__ = ["FIGURES", "add_arguments", "output_dir"]

#: The steps of a run: the paper's figures, "beyond" (class map and basin maps) and
#: "continuation" (periodic orbits and their branches).
FIGURES = ("2", "3", "4", "5", "6", "7", "8", "9", "10", "beyond", "continuation")


def add_arguments(ap: argparse.ArgumentParser) -> None:
    """The options of ``reproduce`` (shared by ``flutter-gym reproduce`` and
    ``python -m flutter_gym.paper.reproduce``)."""
    ap.add_argument(
        "--figure",
        action="append",
        choices=FIGURES,
        help="only this figure (repeatable; 'beyond': class map and basin maps; 'continuation': "
        "periodic-orbit branches); default all",
    )
    ap.add_argument("--no-report", action="store_true", help="do not render REPORT.md")
    where = ap.add_mutually_exclusive_group()
    where.add_argument(
        "--out",
        type=str,
        default=None,
        help=f"output directory (default ./{PAPER_OUT_DIR}); a partial run (--figure) merges into its results.json",
    )
    where.add_argument(
        "--update-report",
        action="store_true",
        help="write into the committed docs/paper/ of the source checkout instead",
    )


def output_dir(out: str | Path | None, update_report: bool) -> Path:
    """``out``; with ``update_report`` the committed report's directory; else ``./out/paper``."""
    if update_report:
        return paper_report_dir()
    return Path(out) if out is not None else PAPER_OUT_DIR
