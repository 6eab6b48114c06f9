"""Flight-condition contexts of ``PanelFlutterPullUpRandomized-v1``.

A context is the triple ``(lam, rx_over_pi2, pressure)``: dynamic pressure, in-plane load
in units of pi^2 and static pressure differential. Each feature is drawn independently and
uniformly from its bounds (CARL-style context features with defaults and bounds); the
default box is chosen from the response-class map of ``experiments/randomized/context_map.py``, where
level flight from a random state reaches a fixed point, the small limit cycle, the large
limit cycle and chaos each in at least 10 % of the draws (``experiments/randomized/README.md``).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..params import PanelParams
from ..validation import InputError

__all__ = ["CONTEXT_FEATURES", "ContextBox", "ContextFeature"]


@dataclass(frozen=True)
class ContextFeature:
    """One context feature: its name, nominal value, default bounds and meaning."""

    name: str
    default: float
    low: float
    high: float
    doc: str


#: The context features, in the order of ``info["context"]`` and of the appended observation.
CONTEXT_FEATURES = (
    ContextFeature("lam", 150.0, 150.0, 230.0, "dynamic pressure lambda = 2 q a^3/(beta D)"),
    ContextFeature("rx_over_pi2", -3.0, -4.2, -1.5, "in-plane load Rx = Nx a^2/D, in units of pi^2"),
    ContextFeature("pressure", 0.0, 0.0, 25.0, "static pressure differential P = dp a^4/(D h)"),
)
NAMES = tuple(f.name for f in CONTEXT_FEATURES)


def _bounds(owner: str, name: str, value: Any, default: tuple[float, float]) -> tuple[float, float]:
    if value is None:
        return default
    try:
        lo, hi = (float(v) for v in value)
    except (TypeError, ValueError):
        raise InputError(f"{owner}: {name} must be a pair [low, high] of numbers, got {value!r}") from None
    if not (math.isfinite(lo) and math.isfinite(hi)) or lo > hi:
        raise InputError(f"{owner}: {name} must be finite with low <= high, got {value!r}")
    return lo, hi


@dataclass(frozen=True)
class ContextBox:
    """Independent uniform bounds per feature; ``draw`` takes one value of each, in order."""

    lam: tuple[float, float] = (CONTEXT_FEATURES[0].low, CONTEXT_FEATURES[0].high)
    rx_over_pi2: tuple[float, float] = (CONTEXT_FEATURES[1].low, CONTEXT_FEATURES[1].high)
    pressure: tuple[float, float] = (CONTEXT_FEATURES[2].low, CONTEXT_FEATURES[2].high)

    @classmethod
    def from_ranges(
        cls, owner: str, lam_range: Any = None, rx_over_pi2_range: Any = None, pressure_range: Any = None
    ) -> ContextBox:
        """A box from ``[low, high]`` pairs (None: the default bounds); ValueError on bad pairs."""
        box = cls(
            lam=_bounds(owner, "lam_range", lam_range, cls.lam),
            rx_over_pi2=_bounds(owner, "rx_over_pi2_range", rx_over_pi2_range, cls.rx_over_pi2),
            pressure=_bounds(owner, "pressure_range", pressure_range, cls.pressure),
        )
        if box.lam[0] < 0.0:
            raise InputError(f"{owner}: lam_range must lie in [0, inf), got {list(box.lam)}")
        return box

    @property
    def low(self) -> np.ndarray:
        return np.array([self.lam[0], self.rx_over_pi2[0], self.pressure[0]])

    @property
    def high(self) -> np.ndarray:
        return np.array([self.lam[1], self.rx_over_pi2[1], self.pressure[1]])

    @property
    def nominal(self) -> np.ndarray:
        """The features' nominal values, clipped into the box."""
        return np.clip([f.default for f in CONTEXT_FEATURES], self.low, self.high)

    def draw(self, rng: np.random.Generator) -> np.ndarray:
        """One context ``(lam, rx_over_pi2, pressure)`` from ``rng`` (three uniforms)."""
        return rng.uniform(self.low, self.high)

    def normalized(self, values: np.ndarray) -> np.ndarray:
        """Each feature mapped to [-1, 1] over its bounds (0 for a fixed feature)."""
        lo, hi = self.low, self.high
        span = np.where(hi > lo, hi - lo, 1.0)
        return np.where(hi > lo, 2.0 * (np.asarray(values) - lo) / span - 1.0, 0.0)

    def corner_params(self, base: PanelParams) -> PanelParams:
        """The stiffest corner (largest lam and rx): the one that bounds RK4's stable dt."""
        return params_of(base, np.array([self.lam[1], self.rx_over_pi2[1], self.pressure[1]]))


def params_of(base: PanelParams, values: np.ndarray, lam_scale: float = 1.0) -> PanelParams:
    """``base`` with the context's lam (times ``lam_scale``), Rx and P."""
    lam, rxp, pr = (float(v) for v in values)
    return dataclasses.replace(base, lam=lam * lam_scale, rx=rxp * math.pi**2, pressure=pr)


def context_dict(values: np.ndarray, lam_scale: float = 1.0) -> dict[str, float]:
    """``info["context"]``: the flown lam (drawn value times ``lam_scale``), Rx (and Rx/pi^2), P."""
    lam, rxp, pr = (float(v) for v in values)
    return {"lam": lam * lam_scale, "rx": rxp * math.pi**2, "rx_over_pi2": rxp, "pressure": pr}
