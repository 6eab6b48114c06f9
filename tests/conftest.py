"""Shared test set-up: a non-interactive matplotlib backend (as scripts/test.sh sets it) and the
fixtures more than one file uses; constants live in tests/helpers.py."""

from __future__ import annotations

import os

import pytest

os.environ.setdefault("MPLBACKEND", "Agg")  # before any test imports matplotlib


@pytest.fixture(scope="module")
def expert():
    """The phase-timed demonstrator on the default task."""
    from flutter_gym.controllers.phase_timed import PhaseTimedPullUp
    from flutter_gym.envs.config import EnvConfig

    return PhaseTimedPullUp(EnvConfig())
