"""Prescribed pull-up maneuvers: load factor n(tau) and the dimensionless Omega, Omega'.

``Omega = omega a/v0 = (n - 1) a g/v0^2`` (paper Sec. III) and ``Omega' = dOmega/dtau`` is
given analytically. Each maneuver also encodes itself as ``(kind, table)`` for the
compiled kernels (:mod:`flutter_gym.kernels`), which evaluate it at every RK4 stage time.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np

from .validation import InputError, InputTypeError, real

__all__ = [
    "KIND_CONSTANT",
    "KIND_SINUSOIDAL",
    "KIND_PIECEWISE_LINEAR",
    "Maneuver",
    "ConstantPullUp",
    "SinusoidalPullUp",
    "ScheduledPullUp",
    "encode_maneuvers",
]

KIND_CONSTANT = 0
KIND_SINUSOIDAL = 1
KIND_PIECEWISE_LINEAR = 2


class Maneuver(ABC):
    """A prescribed load-factor history ``n(tau)`` (``n = 1``: level flight)."""

    @abstractmethod
    def load_factor_at(self, t: float | np.ndarray) -> np.ndarray:
        """Load factor at dimensionless time(s) ``t``."""

    @abstractmethod
    def load_factor_rate_at(self, t: float | np.ndarray) -> np.ndarray:
        """``dn/dtau`` at ``t`` (analytic)."""

    @abstractmethod
    def encode(self, ag_over_v0sq: float) -> tuple[int, np.ndarray]:
        """``(kind, table)`` in terms of Omega, for the compiled kernels."""

    def omega(self, t: float | np.ndarray, ag_over_v0sq: float) -> np.ndarray:
        """``Omega(tau) = (n - 1) a g/v0^2``."""
        return (self.load_factor_at(t) - 1.0) * ag_over_v0sq

    def omega_rate(self, t: float | np.ndarray, ag_over_v0sq: float) -> np.ndarray:
        """``Omega'(tau)``."""
        return self.load_factor_rate_at(t) * ag_over_v0sq


@dataclass(frozen=True)
class ConstantPullUp(Maneuver):
    """Steady pull-up at load factor ``n`` from ``tau = 0`` on (the paper's Secs. III.B-F)."""

    load_factor: float = 1.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "load_factor", real("ConstantPullUp.load_factor", self.load_factor))

    def load_factor_at(self, t: float | np.ndarray) -> np.ndarray:
        return np.full(np.shape(t), self.load_factor)

    def load_factor_rate_at(self, t: float | np.ndarray) -> np.ndarray:
        return np.zeros(np.shape(t))

    def encode(self, ag_over_v0sq: float) -> tuple[int, np.ndarray]:
        return KIND_CONSTANT, np.array([(self.load_factor - 1.0) * ag_over_v0sq])


@dataclass(frozen=True)
class SinusoidalPullUp(Maneuver):
    """Half-sine pull-up of the paper's Sec. III.G.

    ``omega = omega0 sin(pi (tau - t_start)/(t_end - t_start))`` on ``(t_start, t_end)``,
    zero outside; ``load_factor`` is the amplitude, the load factor of the steady pull-up
    whose angular velocity is ``omega0``: ``n(tau) = 1 + (load_factor - 1) sin(...)``.
    """

    load_factor: float = 2.0
    t_start: float = 0.0
    t_end: float = 10.0

    def __post_init__(self) -> None:
        for name in ("load_factor", "t_start", "t_end"):
            object.__setattr__(self, name, real(f"SinusoidalPullUp.{name}", getattr(self, name)))
        if not self.t_end > self.t_start:
            raise InputError(
                f"SinusoidalPullUp needs t_end > t_start, got t_start={self.t_start!r}, t_end={self.t_end!r}"
            )

    def _phase(self, t: float | np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        t = np.asarray(t, dtype=float)
        inside = (t > self.t_start) & (t < self.t_end)
        return np.pi * (t - self.t_start) / (self.t_end - self.t_start), inside

    def load_factor_at(self, t: float | np.ndarray) -> np.ndarray:
        phase, inside = self._phase(t)
        return 1.0 + np.where(inside, (self.load_factor - 1.0) * np.sin(phase), 0.0)

    def load_factor_rate_at(self, t: float | np.ndarray) -> np.ndarray:
        phase, inside = self._phase(t)
        k = np.pi / (self.t_end - self.t_start)
        return np.where(inside, (self.load_factor - 1.0) * k * np.cos(phase), 0.0)

    def encode(self, ag_over_v0sq: float) -> tuple[int, np.ndarray]:
        omega0 = (self.load_factor - 1.0) * ag_over_v0sq
        return KIND_SINUSOIDAL, np.array([omega0, self.t_start, self.t_end])


@dataclass(frozen=True)
class ScheduledPullUp(Maneuver):
    """Piecewise-linear ``n(tau)`` through ``(times[i], load_factors[i])``.

    Constant (first / last value) outside ``[times[0], times[-1]]``; the rate is the slope
    of the segment containing ``tau`` (right-continuous at knots), zero outside.
    """

    times: tuple[float, ...] = (0.0,)
    load_factors: tuple[float, ...] = (1.0,)

    def __post_init__(self) -> None:
        try:
            t = np.asarray(self.times, dtype=float).ravel()
            n = np.asarray(self.load_factors, dtype=float).ravel()
        except (TypeError, ValueError) as exc:
            raise InputTypeError(
                f"ScheduledPullUp: times and load_factors must be sequences of numbers ({exc})"
            ) from None
        if t.size == 0:
            raise InputError("ScheduledPullUp needs at least one (time, load_factor) point, got none")
        if t.shape != n.shape:
            raise InputError(
                f"ScheduledPullUp: times and load_factors must have the same length, got {t.size} and {n.size}"
            )
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(n))):
            raise InputError(f"ScheduledPullUp: times and load_factors must be finite, got {t!r}, {n!r}")
        if np.any(np.diff(t) <= 0.0):
            raise InputError(f"ScheduledPullUp: times must be strictly increasing, got {t!r}")
        object.__setattr__(self, "times", tuple(t.tolist()))
        object.__setattr__(self, "load_factors", tuple(n.tolist()))

    def load_factor_at(self, t: float | np.ndarray) -> np.ndarray:
        return np.interp(np.asarray(t, dtype=float), self.times, self.load_factors)

    def load_factor_rate_at(self, t: float | np.ndarray) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        knots = np.asarray(self.times)
        if knots.size < 2:
            return np.zeros(t.shape)
        slopes = np.diff(self.load_factors) / np.diff(knots)
        seg = np.searchsorted(knots, t, side="right") - 1
        inside = (seg >= 0) & (seg < knots.size - 1)
        return np.where(inside, slopes[np.clip(seg, 0, slopes.size - 1)], 0.0)

    def encode(self, ag_over_v0sq: float) -> tuple[int, np.ndarray]:
        m = len(self.times)
        omegas = (np.asarray(self.load_factors) - 1.0) * ag_over_v0sq
        return KIND_PIECEWISE_LINEAR, np.concatenate(([float(m)], self.times, omegas))


def encode_maneuvers(maneuvers: list[Maneuver], scales: list[float]) -> tuple[np.ndarray, np.ndarray]:
    """Kernel form of a batch: ``kinds (B,) int64`` and ``tables (B, K) float64`` (zero-padded)."""
    encoded = [m.encode(s) for m, s in zip(maneuvers, scales)]
    width = max(len(tab) for _, tab in encoded)
    kinds = np.array([k for k, _ in encoded], dtype=np.int64)
    tables = np.zeros((len(encoded), width))
    for i, (_, tab) in enumerate(encoded):
        tables[i, : len(tab)] = tab
    return kinds, tables
