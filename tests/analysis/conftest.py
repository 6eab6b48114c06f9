"""Fixtures of the analysis tests."""

from __future__ import annotations

import pytest

from flutter_gym.analysis import periodic_orbit
from tests.helpers import BASE


@pytest.fixture(scope="session")
def large():
    """The base case's large limit cycle (Newton shooting from the paper's state)."""
    return periodic_orbit(BASE)
