"""Poincare sections and peak maps of recorded trajectories (scipy, no hand loops).

:func:`poincare_section` finds the crossings of a plane ``x[coordinate] = level`` by a
stored :class:`~flutter_gym.simulate.Trajectory` and interpolates the state linearly
within the sample interval. The default plane is the upward zero crossing of the first
modal rate ``a_1'`` (each crossing is a local minimum of ``a_1``; its image in the
``(a_1, w)`` plane shows the distinct orbits of a limit cycle). :func:`peak_map` gives the
successive local maxima of the sensor deflection (``scipy.signal.find_peaks``) and the
return map ``w_k -> w_{k+1}``. :func:`count_distinct` counts the distinct points of a
section (the paper's "one / two / three orbits").
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.cluster.hierarchy import fcluster, linkage
from scipy.signal import find_peaks

from ..simulate import Trajectory
from ..validation import InputError, integer

__all__ = ["PeakMap", "PoincareSection", "count_distinct", "peak_map", "poincare_section"]


@dataclass(frozen=True, eq=False)
class PoincareSection:
    """Crossings of the plane ``x[coordinate] = level`` (state layout ``(a, a')``).

    Attributes: t (K,) interpolated crossing times; x (K, 2N) states there; w (K,) sensor
    deflection there; coordinate, level, direction as requested.
    """

    t: np.ndarray
    x: np.ndarray
    w: np.ndarray
    coordinate: int
    level: float
    direction: str

    def __len__(self) -> int:
        return self.t.size

    @property
    def a(self) -> np.ndarray:
        return self.x[:, : self.x.shape[1] // 2]

    @property
    def adot(self) -> np.ndarray:
        return self.x[:, self.x.shape[1] // 2 :]


@dataclass(frozen=True, eq=False)
class PeakMap:
    """Local maxima of ``w`` after ``t_min``: times t (K,), values w (K,) and the return
    map pairs ``(w[:-1], w[1:])``."""

    t: np.ndarray
    w: np.ndarray

    @property
    def return_map(self) -> tuple[np.ndarray, np.ndarray]:
        return self.w[:-1], self.w[1:]


def _coordinate_index(coordinate: int | str, n: int) -> int:
    """State index of ``coordinate``: an int in 0..2N-1, or "a<r>" / "adot<r>" (r from 1)."""
    if isinstance(coordinate, str):
        name = coordinate.strip().lower()
        for prefix, off in (("adot", n), ("a", 0)):
            if name.startswith(prefix) and name[len(prefix) :].isdigit():
                r = int(name[len(prefix) :])
                if 1 <= r <= n:
                    return off + r - 1
        raise InputError(
            f"coordinate must be 'a1'..'a{n}', 'adot1'..'adot{n}' or an int in 0..{2 * n - 1}, got {coordinate!r}"
        )
    return integer(
        "coordinate",
        coordinate,
        minimum=0,
        maximum=2 * n - 1,
        allowed=f"an int in 0..{2 * n - 1} or a name like 'adot1'",
    )


def _single(traj: Trajectory, owner: str) -> None:
    if not isinstance(traj, Trajectory):
        raise TypeError(f"{owner}: traj must be a Trajectory, got {type(traj).__name__}")
    if traj.batched:
        raise InputError(f"{owner}: pass a single (unbatched) Trajectory, got a batch of {traj.w.shape[0]}")


def poincare_section(
    traj: Trajectory,
    coordinate: int | str = "adot1",
    level: float = 0.0,
    direction: str = "up",
    t_min: float | None = None,
) -> PoincareSection:
    """Crossings of ``x[coordinate] = level`` by ``traj``, linearly interpolated.

    Args:
        traj: a single recorded trajectory (record densely: the interpolation is linear).
        coordinate: state index or name ("a1".."aN", "adot1".."adotN"); default "adot1".
        level: plane position. direction: "up" (increasing), "down" or "both".
        t_min: ignore crossings before this time (discard the transient).
    """
    _single(traj, "poincare_section")
    if direction not in ("up", "down", "both"):
        raise InputError(f"poincare_section: direction must be 'up', 'down' or 'both', got {direction!r}")
    x = traj.x
    n = x.shape[1] // 2
    idx = _coordinate_index(coordinate, n)
    s = x[:, idx] - float(level)
    s0, s1 = s[:-1], s[1:]
    up = (s0 < 0.0) & (s1 >= 0.0)
    down = (s0 > 0.0) & (s1 <= 0.0)
    mask = {"up": up, "down": down, "both": up | down}[direction]
    if t_min is not None:
        mask &= traj.t[1:] > t_min
    k = np.flatnonzero(mask)
    frac = (-s0[k] / (s1[k] - s0[k]))[:, None]
    xc = x[k] + frac * (x[k + 1] - x[k])
    tc = traj.t[k] + frac[:, 0] * (traj.t[k + 1] - traj.t[k])
    wc = traj.w[k] + frac[:, 0] * (traj.w[k + 1] - traj.w[k])
    return PoincareSection(tc, xc, wc, idx, float(level), direction)


def peak_map(traj: Trajectory, t_min: float | None = None, prominence: float | None = None) -> PeakMap:
    """Successive local maxima of the sensor deflection (``scipy.signal.find_peaks``)."""
    _single(traj, "peak_map")
    sel = np.ones(traj.t.size, bool) if t_min is None else traj.t >= t_min
    t, w = traj.t[sel], traj.w[sel]
    idx, _ = find_peaks(w, prominence=prominence)
    return PeakMap(t[idx], w[idx])


def count_distinct(points: np.ndarray, tol: float = 1e-3) -> int:
    """Number of distinct points (clusters) of a section, single linkage at distance ``tol``.

    ``points`` (K,) or (K, D); distances are absolute (Euclidean). 0 for no points.
    """
    pts = np.asarray(points, dtype=float)
    if pts.ndim == 1:
        pts = pts[:, None]
    pts = pts[np.all(np.isfinite(pts), axis=1)]
    if pts.shape[0] == 0:
        return 0
    if pts.shape[0] == 1:
        return 1
    z = linkage(pts, method="single")
    return int(fcluster(z, t=tol, criterion="distance").max())
