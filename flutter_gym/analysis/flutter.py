"""Flutter boundary by eigenvalue tracking, and the linear (frequency-coalescence) analysis.

:func:`flutter_boundary` returns the smallest ``lam`` above which no stable static
equilibrium exists (``docs/model.md``), all other parameters fixed. It never simulates:

1. *Bracket.* Find a ``lam_lo`` with a stable equilibrium, starting at 0.9 x the flat-plate
   linear flutter value and stepping by factors of 1.25 down, then up. The equilibria at a
   point are those of :func:`equilibria`'s starts (plus a few more random ones) solved by a
   compiled damped Newton and held to its residual test.
2. *Track.* Follow every stable equilibrium at ``lam_lo`` in ``lam`` by pseudo-arclength
   continuation (predictor along the tangent of ``F(a, lam) = 0``, corrector a compiled
   Newton on ``F`` plus the arclength condition), which passes folds and
   lets the equilibrium move with ``lam`` (buckling, pressure and maneuver deflect it). Along
   the branch ``m = max Re(eigenvalue)`` is monitored; where it changes sign to ``+`` (Hopf
   flutter or a fold), Brent's method (as ``scipy.optimize.brentq``, ``xtol = 1e-12``)
   locates the crossing on the arclength.
3. *Verify.* The largest loss of stability ``lam*`` is checked (as in step 1, in this order,
   up to the first with a stable equilibrium) at ``lam* (1 + 1e-7)`` and at
   ``1.05, 1.15, 1.3, 1.6 x lam*``: a stable equilibrium there
   (a branch that was unstable at ``lam_lo``, or a pitchfork's new branch) restarts step 2
   from that ``lam``. Stable windows born and dying entirely between the check points are
   beyond this (and any scan's) reach.

The ``lam``-dependence is exactly linear in ``G``, ``gamma``, ``v`` and ``sqrt`` in
``delta``; the pieces are taken from :func:`flutter_gym.params.coefficients` at ``lam = 0``
and ``lam = 1`` (so the model is still written down in one place). The loops of steps 1-3
are compiled (:mod:`flutter_gym.kernels.flutter`); they follow the numpy/scipy
definitions operation by operation, so the boundary is that of the uncompiled algorithm to
rounding.

Caveats (``docs/model.md``): quasi-steady piston theory is doubtful at ``M = 1.3``, and the
damping uses the magnitude of the printed (negative) factor by default (``damping="paper"``);
with ``damping="signed"`` at ``M < sqrt 2`` no state is stable and the boundary is 0.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, replace

import numpy as np
import scipy.optimize

from ..kernels import flutter as _nb
from ..params import PanelParams, coefficients
from ..validation import InputError, positive
from .equilibria import (
    DEDUP_TOL,
    RESIDUAL_TOL,
    STABILITY_TOL,
    _check_load_factor,
    _check_params,
    _eigs_from_static,
    _jacobian,
    _residual,
    equilibria,
)

__all__ = ["flutter_boundary", "linear_eigenvalues", "flat_plate_flutter_lam"]

#: lam is scaled by this in the arclength metric (amplitudes are O(1), lam O(100)).
_LAM_SCALE = 100.0
#: Newton iterations allowed to one corrector solve of the tracking.
_CORRECT_ITERS = 20
#: Verification points above a found loss of stability, as multiples of it.
VERIFY_FACTORS = (1.0 + 1e-7, 1.05, 1.15, 1.3, 1.6)


@dataclass(frozen=True, eq=False)
class _LamModel:
    """``F(a, lam) = (G0 + lam G1) a + lam gamma1 Om^2 a + f(a) - p - lam Om v1``."""

    g0: np.ndarray
    g1: np.ndarray
    p: np.ndarray
    v1: np.ndarray
    cubic: np.ndarray
    s2: np.ndarray
    sensor: np.ndarray
    gamma1: float
    delta1: float
    omega: float

    @classmethod
    def build(cls, params: PanelParams, load_factor: float) -> _LamModel:
        c0 = coefficients(replace(params, lam=0.0))
        c1 = coefficients(replace(params, lam=1.0))
        return cls(
            g0=c0.G,
            g1=c1.G - c0.G,
            p=c0.p,
            v1=c1.v,
            cubic=c0.cubic,
            s2=c0.s2,
            sensor=c0.sensor,
            gamma1=c1.gamma,
            delta1=c1.delta,
            omega=float(params.omega(load_factor)),
        )

    @functools.cached_property
    def arrays(self) -> tuple:
        """``(g0, g1, gamma1, omega, p, v1, cubic, s2, delta1)`` as the compiled tracking takes them."""
        c = np.ascontiguousarray
        return (
            c(self.g0, dtype=float),
            c(self.g1, dtype=float),
            float(self.gamma1),
            self.omega,
            c(self.p, dtype=float),
            c(self.v1, dtype=float),
            c(self.cubic, dtype=float),
            c(self.s2, dtype=float),
            float(self.delta1),
        )

    def k(self, lam: float) -> np.ndarray:
        kk = self.g0 + lam * self.g1
        kk.flat[:: self.p.size + 1] += lam * self.gamma1 * self.omega**2
        return kk

    def b(self, lam: float) -> np.ndarray:
        return self.p + lam * self.omega * self.v1

    def delta(self, lam: float) -> float:
        return self.delta1 * math.sqrt(max(lam, 0.0))

    def f(self, a: np.ndarray, lam: float) -> np.ndarray:
        return _residual(a, self.k(lam), self.b(lam), self.cubic, self.s2)

    def jac(self, a: np.ndarray, lam: float) -> np.ndarray:
        return _jacobian(a, self.k(lam), self.cubic, self.s2)


# --------------------------------------------------------------------------------------
# Pseudo-arclength continuation in y = (a, lam / _LAM_SCALE) (compiled: kernels.flutter)
# --------------------------------------------------------------------------------------


@dataclass(frozen=True)
class _TrackResult:
    lam_loss: float | None  # lam where the branch lost stability (None: it did not)
    lam_max_stable: float  # largest lam visited while stable


def _track_branch(
    model: _LamModel,
    a0: np.ndarray,
    lam0: float,
    lam_stop: float,
    *,
    h0: float = 0.05,
    h_max: float = 0.1,
    h_min: float = 1e-7,
    max_steps: int = 2000,
    xtol: float = 1e-12,
) -> _TrackResult:
    """Follow the stable branch through ``(a0, lam0)`` towards larger ``lam`` until it loses
    stability (located by Brent's method), leaves ``[lam0 / 2, lam_stop]``, or stops converging."""
    status, lam_loss, lam_best = _nb.track_branch(
        *model.arrays,
        _LAM_SCALE,
        _CORRECT_ITERS,
        np.ascontiguousarray(a0, dtype=float),
        float(lam0),
        float(lam_stop),
        h0,
        h_max,
        h_min,
        max_steps,
        xtol,
        4 * np.finfo(float).eps,
    )
    if status == _nb.TRACK_BRENT_FAILED:
        raise RuntimeError(
            f"flutter_boundary: the loss of stability on the branch from lam = {lam0!r} "
            "was not located (Brent's method did not converge)"
        )
    return _TrackResult(float(lam_loss) if status == _nb.TRACK_LOSS else None, float(lam_best))


# --------------------------------------------------------------------------------------
# Public functions
# --------------------------------------------------------------------------------------


def flat_plate_flutter_lam(params: PanelParams, *, lam_max: float = 5000.0) -> float | None:
    """Linear flutter ``lam`` of the flat plate ``a = 0`` ignoring loads (P, maneuver):
    the first ``lam`` where ``max Re(eig)`` of ``[[0, I], [-G, -delta I]]`` turns positive
    after being negative, or None (e.g. the flat plate is never stable)."""
    params = _check_params(params)
    return _flat_plate_lam(_LamModel.build(params, 1.0), lam_max)


@functools.lru_cache(maxsize=64)
def _flat_grid(lam_max: float) -> np.ndarray:
    """The scan of :func:`flat_plate_flutter_lam` (read-only)."""
    grid = np.concatenate((np.linspace(1.0, 100.0, 12), np.geomspace(110.0, lam_max, 60)))
    grid.flags.writeable = False
    return grid


def _flat_plate_lam(model: _LamModel, lam_max: float) -> float | None:
    """:func:`flat_plate_flutter_lam` from a model (its load terms are not used)."""
    g0, g1 = model.arrays[:2]
    lam, converged = _nb.flat_plate_lam(
        g0, g1, float(model.delta1), _flat_grid(float(lam_max)), 1e-12, 4 * np.finfo(float).eps
    )
    if not converged:
        raise RuntimeError("flat_plate_flutter_lam: Brent's method did not converge")
    return None if math.isnan(lam) else float(lam)


#: Extra seeded random starts of the batched equilibrium search (beyond equilibria's own).
_EXTRA_STARTS = 8
#: Newton iterations of the batched equilibrium search.
_BATCH_ITERS = 60


@functools.cache
def _random_starts(n: int, count: int, seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The random starts of ``equilibria._starts`` before scaling: directions ``z (count, n)``,
    factors ``u`` and ``max |z|`` (the start is ``amp_ref * u * z / max |z|``)."""
    rng = np.random.default_rng(seed)
    z, u = np.empty((count, n)), np.empty(count)
    for i in range(count):
        z[i] = rng.standard_normal(n) / np.arange(1, n + 1)
        u[i] = rng.uniform(0.3, 1.5)
    zmax = np.abs(z).max(axis=1)
    for x in (z, u, zmax):
        x.flags.writeable = False
    return z, u, zmax


def _stable_many(model: _LamModel, lams: list[float], first: bool = False) -> list[list[np.ndarray]]:
    """The stable equilibria at each ``lam``: all starts of :func:`equilibria` (plus
    ``_EXTRA_STARTS`` random ones) solved by the compiled damped Newton, held to the same
    residual test, deduplicated, and kept if stable (``kernels.flutter.stable_equilibria``).
    With ``first``, the ``lam`` after the first one with a stable equilibrium are not
    searched (their lists are empty)."""
    n = model.p.size
    rz, ru, rzmax = _random_starts(n, 4 + _EXTRA_STARTS, 0)
    lam = np.asarray(lams, dtype=float)
    ks = model.g0[None] + lam[:, None, None] * model.g1[None]  # as model.k, for all lam
    ks[:, np.arange(n), np.arange(n)] += (lam * model.gamma1 * model.omega**2)[:, None]
    bs = model.p[None] + (lam * model.omega)[:, None] * model.v1[None]
    deltas = model.delta1 * np.sqrt(np.maximum(lam, 0.0))
    out = np.empty((len(lams), 6 + 4 * n + ru.size, n))
    counts = np.zeros(len(lams), dtype=np.int64)
    arr = model.arrays
    _nb.stable_equilibria(
        ks,
        bs,
        deltas,
        arr[6],
        arr[7],
        rz,
        ru,
        rzmax,
        _BATCH_ITERS,
        1e-3 * RESIDUAL_TOL,
        RESIDUAL_TOL,
        DEDUP_TOL,
        STABILITY_TOL,
        first,
        out,
        counts,
    )
    return [[out[i, j].copy() for j in range(counts[i])] for i in range(len(lams))]


def flutter_boundary(params: PanelParams, load_factor: float = 1.0, *, lam_max: float = 5000.0) -> float:
    """Smallest ``lam`` above which no stable static equilibrium exists (module docstring).

    Args:
        params: the panel; its ``lam`` is ignored, every other field is kept.
        load_factor: steady load factor ``n`` (finite).
        lam_max: search limit, > 0.

    Returns:
        The boundary ``lam_c``; ``0.0`` if no stable equilibrium is found anywhere in
        ``(0, lam_max]`` (e.g. ``damping="signed"`` at ``M < sqrt 2``); ``math.inf`` if a
        stable equilibrium survives at ``lam_max``.
    """
    params = _check_params(params)
    load_factor = _check_load_factor(load_factor)
    lam_max = positive("lam_max", lam_max)
    model = _LamModel.build(params, load_factor)
    if model.delta1 <= 0.0:
        # the trace of every linearisation [[0, I], [-J, -delta I]] is -N delta >= 0: some
        # eigenvalue has a real part >= 0, so no static state is ever stable
        return 0.0

    # 1. bracket: a lam with a stable equilibrium
    lam_f = _flat_plate_lam(model, lam_max)
    x0 = 0.9 * lam_f if lam_f is not None else min(100.0, lam_max)
    candidates = [x0]
    for k in range(1, 40):
        for x in (x0 / 1.25**k, x0 * 1.25**k):
            if 0.5 <= x <= lam_max:
                candidates.append(x)
    lam_lo, stable = None, []
    chunks = [candidates[:1]] + [candidates[i : i + 8] for i in range(1, len(candidates), 8)]
    for chunk in chunks:
        for x, st in zip(chunk, _stable_many(model, chunk, first=True)):
            if st:
                lam_lo, stable = x, st
                break
        if lam_lo is not None:
            break
    if lam_lo is None:
        return 0.0

    # 2./3. track and verify
    for _ in range(20):
        lam_c = lam_lo
        for a0 in stable:
            res = _track_branch(model, a0, lam_lo, lam_max)
            lam_c = max(lam_c, res.lam_loss if res.lam_loss is not None else res.lam_max_stable)
        if lam_c >= lam_max:
            return math.inf
        checks = [lam_c * fac for fac in VERIFY_FACTORS if lam_c * fac <= lam_max]
        stable = []
        for x, st in zip(checks, _stable_many(model, checks, first=True) if checks else []):
            if st:
                lam_lo, stable = x, st
                break
        if not stable:
            return float(lam_c)
    raise RuntimeError(f"flutter_boundary did not settle for {params!r}, load_factor={load_factor!r}")


def linear_eigenvalues(params: PanelParams, lam_values: np.ndarray, load_factor: float = 1.0) -> np.ndarray:
    """Eigenvalues vs ``lam`` of the flat (or load-deflected) equilibrium, for a
    frequency-coalescence plot.

    The equilibrium is the flat plate when there is no load (``P = 0``, ``n = 1``), else the
    least-deflected equilibrium at the smallest ``lam``, continued in ``lam`` (Newton from the
    previous ``lam``). Coalescence: two frequencies ``Im(s)`` merge where the eigenvalue ``k``
    of the static Jacobian turns complex; flutter follows once ``Im(k)^2 > delta^2 Re(k)``.

    Returns:
        Complex array ``(len(lam_values), 2N)``, each row sorted as in
        :class:`~flutter_gym.analysis.Equilibrium`.
    """
    params = _check_params(params)
    load_factor = _check_load_factor(load_factor)
    lams = np.asarray(lam_values, dtype=float)
    if lams.ndim != 1 or lams.size == 0 or not np.all(np.isfinite(lams)) or np.any(lams < 0):
        raise InputError(f"lam_values must be a non-empty 1-D array of finite values >= 0, got {lam_values!r}")
    model = _LamModel.build(params, load_factor)
    order = np.argsort(lams)
    out = np.empty((lams.size, 2 * params.n_modes), dtype=complex)
    a: np.ndarray | None = None
    for i in order:
        lam = float(lams[i])
        if not np.any(model.b(lam) != 0.0):
            a = np.zeros(params.n_modes)
        else:
            sol = None
            if a is not None:
                sol = scipy.optimize.root(
                    lambda x, lam=lam: (model.f(x, lam), model.jac(x, lam)),
                    a,
                    jac=True,
                    method="hybr",
                    options={"xtol": 1e-13},
                )
            if sol is None or not sol.success:
                eqs = equilibria(replace(params, lam=lam), load_factor)
                ref = a if a is not None else np.zeros(params.n_modes)
                a = min((e.a for e in eqs), key=lambda x: float(np.abs(x - ref).max()))
            else:
                a = sol.x
        out[i] = _eigs_from_static(model.jac(a, lam), model.delta(lam))
    return out
