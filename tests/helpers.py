"""Settings shared by the test files: the checkout's paths, the short episode, the task ids and
the flight conditions several files fly, and a skip mark for an optional dependency."""

from __future__ import annotations

import importlib.util
import math
from pathlib import Path
from types import MappingProxyType

import numpy as np
import pytest

import flutter_gym as fg

#: the source checkout and its package
ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "flutter_gym"

#: env kwargs of a short episode: 2 tau of maneuver and 1 tau of coast, 30 control steps
SHORT = MappingProxyType({"maneuver_window": 2.0, "coast_window": 1.0})

#: the randomized task's id
RID = "PanelFlutterPullUpRandomized-v1"

#: the paper's base case (lam = 150, Rx = -3 pi^2): the two coexisting limit cycles
BASE = fg.PanelParams(lam=150.0, rx=-3.0 * math.pi**2)
#: a start in the basin of the base case's small limit cycle
SMALL_X0 = np.r_[np.zeros(6), 0.05, np.zeros(5)]
#: the flat plate of the default parameters (flutter boundary lam = 342.2)
FLAT = fg.PanelParams()
#: below the flutter boundary with strong damping: the response decays to 1e-100 in about 200 tau
DECAY = fg.PanelParams(lam=300.0, damping="high_mach")


def needs(module: str) -> pytest.MarkDecorator:
    """Skip unless ``module`` (an optional dependency) is installed."""
    return pytest.mark.skipif(importlib.util.find_spec(module) is None, reason=f"needs {module}")
