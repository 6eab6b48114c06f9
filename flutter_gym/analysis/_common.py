"""Shared plumbing of the analysis kernels: inputs packed for the compiled kernels."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .. import kernels
from ..maneuvers import ConstantPullUp, Maneuver, encode_maneuvers
from ..params import PanelParams, coefficients
from ..simulate import default_initial_state, max_stable_dt
from ..validation import InputError, finite, positive

__all__ = ["KernelInputs", "Stats", "check_positive", "pack_inputs", "run_stats", "steps_of"]


def check_positive(owner: str, name: str, value: object, allow_zero: bool = False) -> float:
    """A finite float > 0 (or >= 0), else ValueError naming the value."""
    return positive(f"{owner}: {name}", value, allow_zero=allow_zero)


def steps_of(owner: str, name: str, t: float, dt: float, multiple: int = 1, allow_zero: bool = False) -> int:
    """Whole RK4 steps covering time ``t``, rounded up to a multiple of ``multiple``."""
    t = check_positive(owner, name, t, allow_zero=allow_zero)
    n = math.ceil(t / dt - 1e-9)
    return int(math.ceil(n / multiple) * multiple)


class KernelInputs:
    """Packed batch: ``coefs (B, C)``, ``kinds (B,)``, ``tabs (B, K)``, ``x0s (B, 2N)``."""

    def __init__(self, coefs: np.ndarray, kinds: np.ndarray, tabs: np.ndarray, x0s: np.ndarray, n_modes: int):
        self.coefs = np.ascontiguousarray(coefs, dtype=np.float64)
        self.kinds = np.ascontiguousarray(kinds, dtype=np.int64)
        self.tabs = np.ascontiguousarray(tabs, dtype=np.float64)
        self.x0s = np.ascontiguousarray(x0s, dtype=np.float64)
        self.n_modes = n_modes

    def __len__(self) -> int:
        return self.x0s.shape[0]

    def take(self, idx: slice | np.ndarray) -> KernelInputs:
        return KernelInputs(self.coefs[idx], self.kinds[idx], self.tabs[idx], self.x0s[idx], self.n_modes)


def pack_inputs(
    owner: str,
    params: Sequence[PanelParams],
    maneuvers: Sequence[Maneuver | None],
    x0s: np.ndarray | None,
    dt: float,
    t_start: float,
    t_end: float,
) -> KernelInputs:
    """Validate and pack B (params, maneuver, x0) triples; checks RK4 stability of ``dt``."""
    t_start, t_end = finite(f"{owner}: t_start", t_start), finite(f"{owner}: t_end", t_end)
    plist = list(params)
    mlist = [ConstantPullUp(1.0) if m is None else m for m in maneuvers]
    for p in plist:
        if not isinstance(p, PanelParams):
            raise TypeError(f"{owner}: params must be PanelParams, got {type(p).__name__}")
    for m in mlist:
        if not isinstance(m, Maneuver):
            raise TypeError(f"{owner}: maneuver must be a Maneuver or None, got {type(m).__name__}")
    if len(plist) != len(mlist):
        raise InputError(f"{owner}: {len(plist)} params but {len(mlist)} maneuvers")
    n = plist[0].n_modes
    if any(p.n_modes != n for p in plist):
        raise InputError(f"{owner}: all params need the same n_modes, got {sorted({p.n_modes for p in plist})}")
    b = len(plist)
    if x0s is None:
        x0s = np.tile(default_initial_state(n), (b, 1))
    else:
        x0s = np.asarray(x0s, dtype=float)
        if x0s.ndim == 1:
            x0s = np.tile(x0s, (b, 1))
        if x0s.shape != (b, 2 * n):
            raise InputError(f"{owner}: x0 must have shape ({2 * n},) or ({b}, {2 * n}), got {x0s.shape}")
        if not np.all(np.isfinite(x0s)):
            raise InputError(f"{owner}: x0 must be finite")
    uniq = list(dict.fromkeys(zip(plist, mlist)))
    grid = np.linspace(t_start, t_end, 9)
    for p, m in uniq:
        omega = float(np.max(np.abs(m.omega(grid, p.ag_over_v0sq))))
        limit = max_stable_dt(p, omega)
        if dt > limit:
            raise InputError(
                f"{owner}: dt={dt!r} exceeds RK4's stability limit {limit:.4g} for {p}; use dt <= {0.5 * limit:.3g}"
            )
    packed = {p: kernels.pack(coefficients(p)) for p in dict.fromkeys(plist)}
    coefs = np.stack([packed[p] for p in plist])
    kinds, tabs = encode_maneuvers(mlist, [p.ag_over_v0sq for p in plist])
    return KernelInputs(coefs, kinds, tabs, x0s, n)


@dataclass
class Stats:
    """In-kernel reductions of a batch (``batch_stats``), leading axis B.

    ``peaks`` (B, M): the last M local maxima of w, oldest first (NaN-padded), ``n_peaks`` of
    them in all; ``cross`` (B, M, 2 + 2N) = (t, w, x) at the last M section crossings, oldest
    first (NaN-padded), ``n_cross`` in all; ``done`` the completed steps of ``n_steps``.
    """

    w_min: np.ndarray
    w_max: np.ndarray
    w_mean: np.ndarray
    w_rms: np.ndarray
    n_peaks: np.ndarray
    peaks: np.ndarray
    n_cross: np.ndarray
    cross: np.ndarray
    x_final: np.ndarray
    done: np.ndarray
    n_steps: int

    @property
    def diverged(self) -> np.ndarray:
        return self.done < self.n_steps


def run_stats(
    inp: KernelInputs,
    t_start: float,
    dt: float,
    n_transient: int,
    n_measure: int,
    section: int,
    level: float = 0.0,
    max_points: int = 64,
) -> Stats:
    """Run the ``batch_stats`` kernel on a packed batch (no trajectory is stored)."""
    b, nx = inp.x0s.shape
    if not 0 <= section < nx:
        raise InputError(f"section must be a state index in 0..{nx - 1}, got {section!r}")
    mod = kernels.kernels_for(inp.n_modes)
    m = max(int(max_points), 1)
    x_final = np.empty((b, nx))
    wmin, wmax, wmean, wms = (np.empty(b) for _ in range(4))
    npeaks = np.empty(b, dtype=np.int64)
    ncross = np.empty(b, dtype=np.int64)
    peaks = np.full((b, m), np.nan)
    cross = np.full((b, m, 2 + nx), np.nan)
    done = np.empty(b, dtype=np.int64)
    mod.batch_stats(
        inp.coefs,
        inp.kinds,
        inp.tabs,
        inp.x0s,
        float(t_start),
        float(dt),
        int(n_transient),
        int(n_measure),
        int(section),
        float(level),
        m,
        x_final,
        wmin,
        wmax,
        wmean,
        wms,
        npeaks,
        peaks,
        ncross,
        cross,
        done,
    )
    _chronological(peaks, npeaks)
    _chronological(cross, ncross)
    return Stats(
        w_min=wmin,
        w_max=wmax,
        w_mean=wmean,
        w_rms=np.sqrt(wms),
        n_peaks=npeaks,
        peaks=peaks,
        n_cross=ncross,
        cross=cross,
        x_final=x_final,
        done=done,
        n_steps=n_transient + n_measure,
    )


def _chronological(ring: np.ndarray, count: np.ndarray) -> None:
    """Reorder the kernel's ring buffers (B, M, ...) in place: oldest kept entry first."""
    m = ring.shape[1]
    for b in np.flatnonzero(count > m):
        ring[b] = np.roll(ring[b], -int(count[b] % m), axis=0)


def arclength_tangent(jac: np.ndarray, t_prev: np.ndarray) -> np.ndarray:
    """Unit tangent of a solution branch whose Jacobian is ``jac`` (m, m + 1), oriented
    along the previous tangent ``t_prev`` (pseudo-arclength continuation); ``t_prev`` when
    the bordered system is singular."""
    a = np.vstack((jac, t_prev[None, :]))
    rhs = np.zeros(a.shape[1])
    rhs[-1] = 1.0
    try:
        t = np.linalg.solve(a, rhs)
    except np.linalg.LinAlgError:
        return t_prev
    t /= np.linalg.norm(t)
    return t if t @ t_prev >= 0.0 else -t
