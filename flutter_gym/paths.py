"""Where flutter_gym's files are: the data shipped inside the package, the default output
directories of the CLI, and the reserved seed ranges.

Shipped data (read through :mod:`importlib.resources`, so it works from a wheel):

- ``data/policies/``: the learned policies and their ``manifest.json``;
- ``data/scripted/``: the grid search of the scripted pull-ups (``best.json``, ``grid_*.json``);
- ``data/hyperparams/``: RL-Zoo hyperparameter files, one per algorithm or variant.

The CLI writes only below directories the user names; the defaults are relative to the
current directory (``./runs`` for training and evaluation plots, ``./out`` for the rest),
never inside the installed package.
"""

from __future__ import annotations

import os
from importlib.resources import files
from pathlib import Path

from .validation import InputError

__all__ = [
    "EVAL_SEED_BASE",
    "GRID_SEED_BASE",
    "HELDOUT_SEED_BASE",
    "OUT_DIR",
    "PAPER_OUT_DIR",
    "RUNS_DIR",
    "data_dir",
    "default_ship_dir",
    "hyperparams_dir",
    "hyperparams_file",
    "is_installed",
    "package_dir",
    "paper_report_dir",
    "policies_dir",
    "scripted_best_file",
    "scripted_randomized_file",
    "scripted_dir",
    "source_checkout",
]

#: First seed of the scripted grid search (training seeds of the scripted families).
GRID_SEED_BASE = 20_000
#: First seed of the EvalCallback's episodes during training.
EVAL_SEED_BASE = 50_000
#: Default first seed of ``flutter-gym evaluate`` (held out from all of the above).
HELDOUT_SEED_BASE = 1_000_000

#: Default parent of training runs and evaluation plots (relative to the current directory).
RUNS_DIR = Path("runs")
#: Default parent of every other output (relative to the current directory).
OUT_DIR = Path("out")
#: Default output directory of ``flutter-gym reproduce``.
PAPER_OUT_DIR = OUT_DIR / "paper"


def package_dir() -> Path:
    """The directory of the imported ``flutter_gym`` package."""
    root = files("flutter_gym")
    if not isinstance(root, Path):  # pragma: no cover - zip imports are not supported
        raise RuntimeError(f"flutter_gym must be installed as files on disk, not imported from {root!r}")
    return root


def data_dir() -> Path:
    """The package's shipped data directory."""
    return package_dir() / "data"


def policies_dir() -> Path:
    """The shipped learned policies (``manifest.json`` and the files it names)."""
    return data_dir() / "policies"


def scripted_dir() -> Path:
    """The scripted pull-ups' grid-search results."""
    return data_dir() / "scripted"


def scripted_best_file() -> Path:
    """The best member of every scripted family (``best.json``)."""
    return scripted_dir() / "best.json"


def scripted_randomized_file() -> Path:
    """The randomized task's grid search, every run of every family (``randomized.json``)."""
    return scripted_dir() / "randomized.json"


def hyperparams_dir() -> Path:
    """The shipped RL-Zoo hyperparameter files."""
    return data_dir() / "hyperparams"


def hyperparams_file(name: str) -> Path:
    """The shipped hyperparameter file ``{name}.yml`` (e.g. ``ppo``, ``ppo_expert``)."""
    path = hyperparams_dir() / f"{name}.yml"
    if not path.is_file():
        have = sorted(p.stem for p in hyperparams_dir().glob("*.yml"))
        raise InputError(f"hyperparams: no shipped file {name!r}; the package ships {have}")
    return path


def is_installed(path: Path | None = None) -> bool:
    """Whether ``path`` (default: the package) lies inside a site-packages directory."""
    parts = (path or package_dir()).resolve().parts
    return "site-packages" in parts or "dist-packages" in parts


def source_checkout() -> Path | None:
    """The repository root when the package is imported from a source checkout (a
    ``pyproject.toml`` beside the package, outside site-packages), else None."""
    pkg = package_dir()
    root = pkg.parent
    if is_installed(pkg) or not (root / "pyproject.toml").is_file():
        return None
    return root


def default_ship_dir() -> Path:
    """Where ``flutter-gym train --ship`` copies a policy when no directory is named: the
    package's own policies directory, only in a writable source checkout."""
    if source_checkout() is None or not os.access(policies_dir(), os.W_OK):
        raise InputError(
            "train: --ship needs --ship-dir DIR here: the installed package's data is not "
            "written to (only a source checkout's flutter_gym/data/policies is the default)"
        )
    return policies_dir()


def paper_report_dir() -> Path:
    """The committed paper report (``docs/paper/`` of a source checkout)."""
    root = source_checkout()
    if root is None:
        raise InputError(
            "reproduce: --update-report rewrites docs/paper/ of a source checkout; "
            "this flutter_gym is installed (use --out DIR)"
        )
    return root / "docs" / "paper"
