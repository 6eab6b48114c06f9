"""``flutter-gym evaluate`` and ``flutter-gym train`` parsers (registered by ``flutter_gym.cli``)."""

from __future__ import annotations

from typing import Any

from .train import add_train_parser

__all__ = ["add_evaluate_parser", "add_train_parser"]


def add_evaluate_parser(subparsers: Any) -> None:
    """Register ``flutter-gym evaluate``."""
    from .harness import add_evaluate_arguments

    add_evaluate_arguments(subparsers)
