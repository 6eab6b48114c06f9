"""Response classes: fixed point, periodic (with its number of orbits), quasi-periodic, chaotic.

:func:`classify` integrates once through the reduction kernel (no trajectory stored) and
once through the tangent-linear kernel, from the same initial state, and decides:

Transient rule: the first ``t_transient`` of ``tau`` are discarded; by default
``t_transient = max(300, 100/delta)``, i.e. at least 50 e-foldings of the slowest linear
decay ``exp(-delta tau/2)`` of Eq. 20 (``delta`` the aerodynamic damping).

Thresholds (module constants), applied in this order to the measured window:

1. ``chaotic``: largest Lyapunov exponent ``lle > CHAOS_LLE`` (0.05 per unit ``tau``; the
   estimator's spread on limit cycles is below 0.01 for ``t_measure >= 500``).
2. ``fixed_point``: deflection range ``w_max - w_min < FIXED_RANGE`` (1e-4) or a clearly
   contracting flow ``lle < -FIXED_LLE`` (0.02).
3. ``periodic``: the Poincare points (upward zero crossings of ``a_1'``, full state there,
   the last ``max_points`` of the window) fall into at most ``MAX_ORBITS`` (32) clusters of diameter below
   ``ORBIT_TOL`` (1 %) of the deflection range (complete linkage, on ``(w, a_1..a_N)``),
   each visited at least twice; ``n_orbits`` is the number of clusters (the paper's
   "one / two / three orbits") and ``period`` = n_orbits x the mean return interval.
4. ``quasi_periodic``: otherwise (bounded, non-chaotic, not finitely many section points).

A lane whose state turned non-finite gets kind ``"diverged"`` (a numerical failure: reduce
``dt``), never one of the four physical kinds.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.cluster.hierarchy import fcluster, linkage

from ..maneuvers import Maneuver
from ..params import PanelParams, coefficients
from ..validation import integer
from ._common import Stats, check_positive, pack_inputs, run_stats, steps_of
from .lyapunov import run_tangent

__all__ = [
    "CHAOS_LLE",
    "FIXED_LLE",
    "FIXED_RANGE",
    "KINDS",
    "MAX_ORBITS",
    "ORBIT_TOL",
    "Response",
    "classify",
    "default_transient",
]

CHAOS_LLE = 0.05
FIXED_LLE = 0.02
FIXED_RANGE = 1e-4
ORBIT_TOL = 1e-2
MAX_ORBITS = 32
#: Integer codes used by the class maps: index into KINDS; -1 = diverged.
KINDS = ("fixed_point", "periodic", "quasi_periodic", "chaotic")
DIVERGED = -1


@dataclass(frozen=True, eq=False)
class Response:
    """Classified long-time response (measured after the transient).

    Attributes:
        kind: "fixed_point", "periodic", "quasi_periodic", "chaotic" (or "diverged").
        lle: largest Lyapunov exponent per unit ``tau``.
        w_min, w_max, w_mean, w_rms: sensor deflection ``w/h`` statistics.
        n_peaks: local maxima of ``w`` in the measured window.
        period: period in ``tau`` (periodic only, else None).
        n_orbits: distinct Poincare points (periodic only, else None).
        n_crossings: Poincare crossings in the window.
        section: (K, 2 + 2N) the last (at most max_points) Poincare points ``(t, w, x)``.
        peaks: (M,) the last (at most max_points) local maxima of ``w``.
        x_final: (2N,) final state. t_transient, t_measure: the windows used.
    """

    kind: str
    lle: float
    w_min: float
    w_max: float
    w_mean: float
    w_rms: float
    n_peaks: int
    period: float | None
    n_orbits: int | None
    n_crossings: int
    section: np.ndarray
    peaks: np.ndarray
    x_final: np.ndarray
    t_transient: float
    t_measure: float


def default_transient(params: PanelParams) -> float:
    """``max(300, 100/delta)``: the documented transient rule."""
    delta = abs(coefficients(params).delta)
    return max(300.0, 100.0 / delta) if delta > 0 else 1000.0


def _orbits(points: np.ndarray, scale: float) -> tuple[int, np.ndarray]:
    """Complete-linkage clusters of diameter < ORBIT_TOL * scale: (count, labels)."""
    if points.shape[0] == 1:
        return 1, np.ones(1, int)
    labels = fcluster(linkage(points, method="complete"), t=ORBIT_TOL * scale, criterion="distance")
    return int(labels.max()), labels


def classify_arrays(stats: Stats, lle: np.ndarray, n_modes: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Apply the documented rules lane by lane: ``(codes, n_orbits, period)``.

    ``codes`` index :data:`KINDS` (-1 diverged); ``n_orbits`` 0 and ``period`` NaN where
    not periodic.
    """
    b = stats.w_min.shape[0]
    codes = np.full(b, DIVERGED, dtype=np.int64)
    n_orb = np.zeros(b, dtype=np.int64)
    period = np.full(b, np.nan)
    for i in range(b):
        if stats.diverged[i] or not np.isfinite(lle[i]):
            continue
        rng = stats.w_max[i] - stats.w_min[i]
        if lle[i] > CHAOS_LLE:
            codes[i] = 3
            continue
        if rng < FIXED_RANGE or lle[i] < -FIXED_LLE:
            codes[i] = 0
            continue
        k = int(min(stats.n_cross[i], stats.cross.shape[1]))
        codes[i] = 2
        if k >= 2:
            pts = stats.cross[i, :k]
            m, labels = _orbits(pts[:, 1 : 2 + n_modes], rng)
            if m <= MAX_ORBITS and np.bincount(labels)[1:].min() >= 2:
                codes[i] = 1
                n_orb[i] = m
                period[i] = m * float(np.mean(np.diff(pts[:, 0])))
    return codes, n_orb, period


def classify(
    params: PanelParams,
    maneuver: Maneuver | None = None,
    t_transient: float | None = None,
    t_measure: float = 500.0,
    dt: float = 1e-3,
    x0: np.ndarray | None = None,
    max_points: int = 256,
    renorm_dt: float = 0.1,
    t_start: float = 0.0,
) -> Response:
    """Classify the response of ``params`` under ``maneuver`` from ``x0`` (module docstring).

    Args:
        params, maneuver: panel and pull-up (``None``: level flight).
        t_transient: discarded time (default :func:`default_transient`).
        t_measure: measured window (reductions, Poincare points, Lyapunov average).
        dt: RK4 step. x0: initial state (default the paper's ``a_1' = 1``).
        max_points: Poincare points kept (the last ones of the window) for the orbit count.
    """
    owner = "classify"
    if not isinstance(params, PanelParams):
        raise TypeError(f"{owner}: params must be a PanelParams, got {type(params).__name__}")
    dt = check_positive(owner, "dt", dt)
    if t_transient is None:
        t_transient = default_transient(params)
    every = steps_of(owner, "renorm_dt", renorm_dt, dt)
    n_tr = steps_of(owner, "t_transient", t_transient, dt, every, allow_zero=True)
    n_me = steps_of(owner, "t_measure", t_measure, dt, every)
    max_points = integer(f"{owner}: max_points", max_points, minimum=2)
    inp = pack_inputs(owner, [params], [maneuver], x0, dt, t_start, t_start + (n_tr + n_me) * dt)
    n = params.n_modes
    stats = run_stats(inp, t_start, dt, n_tr, n_me, section=n, max_points=max_points)
    lle, _, _ = run_tangent(inp, 1, t_start, dt, n_tr, n_me, every)
    codes, n_orb, period = classify_arrays(stats, lle[:, 0], n)
    kind = "diverged" if codes[0] == DIVERGED else KINDS[codes[0]]
    k = int(min(stats.n_cross[0], max_points))
    return Response(
        kind=kind,
        lle=float(lle[0, 0]),
        w_min=float(stats.w_min[0]),
        w_max=float(stats.w_max[0]),
        w_mean=float(stats.w_mean[0]),
        w_rms=float(stats.w_rms[0]),
        n_peaks=int(stats.n_peaks[0]),
        period=float(period[0]) if codes[0] == 1 else None,
        n_orbits=int(n_orb[0]) if codes[0] == 1 else None,
        n_crossings=int(stats.n_cross[0]),
        section=stats.cross[0, :k].copy(),
        peaks=stats.peaks[0, : int(min(stats.n_peaks[0], max_points))].copy(),
        x_final=stats.x_final[0].copy(),
        t_transient=n_tr * dt,
        t_measure=n_me * dt,
    )
