"""Flutter boundary by eigenvalue tracking, and the linear (frequency-coalescence) analysis.

:func:`flutter_boundary` returns the smallest ``lam`` above which no stable static
equilibrium exists (``docs/model.md``), all other parameters fixed. It never simulates:

1. *Bracket.* Find a ``lam_lo`` with a stable equilibrium, starting at 0.9 x the flat-plate
   linear flutter value and stepping by factors of 1.25 down, then up. The equilibria at a
   point are those of :func:`equilibria`'s starts (plus a few more random ones) solved by the
   compiled, batched Newton ``static_newton_batch`` and held to its residual test.
2. *Track.* Follow every stable equilibrium at ``lam_lo`` in ``lam`` by pseudo-arclength
   continuation (predictor along the tangent of ``F(a, lam) = 0``, corrector the compiled
   Newton ``lam_correct`` on ``F`` plus the arclength condition), which passes folds and
   lets the equilibrium move with ``lam`` (buckling, pressure and maneuver deflect it). Along
   the branch ``m = max Re(eigenvalue)`` is monitored; where it changes sign to ``+`` (Hopf
   flutter or a fold), ``scipy.optimize.brentq`` locates the crossing on the arclength.
3. *Verify.* The largest loss of stability ``lam*`` is checked (as in step 1, all points in
   one batch) at ``lam* (1 + 1e-7)`` and at ``1.05, 1.15, 1.3, 1.6 x lam*``: a stable equilibrium there
   (a branch that was unstable at ``lam_lo``, or a pitchfork's new branch) restarts step 2
   from that ``lam``. Stable windows born and dying entirely between the check points are
   beyond this (and any scan's) reach.

The ``lam``-dependence is exactly linear in ``G``, ``gamma``, ``v`` and ``sqrt`` in
``delta``; the pieces are taken from :func:`flutter_gym.params.coefficients` at ``lam = 0``
and ``lam = 1`` (so the model is still written down in one place).

Caveats (``docs/model.md``): quasi-steady piston theory is doubtful at ``M = 1.3``, and the
damping uses the magnitude of the printed (negative) factor by default (``damping="paper"``);
with ``damping="signed"`` at ``M < sqrt 2`` no state is stable and the boundary is 0.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
import scipy.optimize

from .. import kernels
from ._common import arclength_tangent
from ..params import PanelParams, coefficients
from .equilibria import (
    DEDUP_TOL,
    RESIDUAL_TOL,
    STABILITY_TOL,
    _check_load_factor,
    _starts,
    _Static,
    _check_params,
    _eigs_from_static,
    _jacobian,
    _max_real_from_static,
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
    def build(cls, params: PanelParams, load_factor: float) -> "_LamModel":
        c0 = coefficients(replace(params, lam=0.0))
        c1 = coefficients(replace(params, lam=1.0))
        return cls(g0=c0.G, g1=c1.G - c0.G, p=c0.p, v1=c1.v, cubic=c0.cubic, s2=c0.s2,
                   sensor=c0.sensor, gamma1=c1.gamma, delta1=c1.delta,
                   omega=float(params.omega(load_factor)))

    @property
    def kernels(self):
        return kernels.kernels_for(self.p.size)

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

    def f_lam(self, a: np.ndarray) -> np.ndarray:
        """``dF/dlam``."""
        return self.g1 @ a + self.gamma1 * self.omega**2 * a - self.omega * self.v1

    def max_real(self, a: np.ndarray, lam: float) -> float:
        return float(_max_real_batch(self.jac(a, lam)[None], self.delta(lam))[0])


def _max_real_batch(jacs: np.ndarray, delta: float) -> np.ndarray:
    """``max Re`` of the state eigenvalues ``(-delta + sqrt(delta^2 - 4k))/2`` for the
    eigenvalues ``k`` of each static Jacobian in ``jacs`` (B, N, N)."""
    kk = np.linalg.eigvals(jacs)
    return ((-delta + np.sqrt(delta * delta - 4.0 * kk.astype(complex)).real) / 2.0).max(axis=1)


# --------------------------------------------------------------------------------------
# Pseudo-arclength continuation in y = (a, lam / _LAM_SCALE)
# --------------------------------------------------------------------------------------


def _ext_f(model: _LamModel, y: np.ndarray) -> np.ndarray:
    return model.f(y[:-1], y[-1] * _LAM_SCALE)


def _ext_jac(model: _LamModel, y: np.ndarray) -> np.ndarray:
    """``[dF/da, dF/dtheta]`` (N x N+1)."""
    a, lam = y[:-1], y[-1] * _LAM_SCALE
    return np.hstack((model.jac(a, lam), _LAM_SCALE * model.f_lam(a)[:, None]))


def _tangent(model: _LamModel, y: np.ndarray, t_prev: np.ndarray) -> np.ndarray:
    """Unit tangent of the branch at ``y``, oriented along ``t_prev``."""
    return arclength_tangent(_ext_jac(model, y), t_prev)


def _correct(model: _LamModel, y_pred: np.ndarray, t: np.ndarray) -> np.ndarray | None:
    """Solve ``F(y) = 0, t . (y - y_pred) = 0`` from ``y_pred`` by Newton (the compiled
    ``lam_correct``); None if it fails."""
    y = np.empty_like(y_pred)
    if not model.kernels.lam_correct(model.g0, model.g1, model.gamma1 * model.omega**2, model.p,
                                     model.omega * model.v1, model.cubic, model.s2, _LAM_SCALE,
                                     np.ascontiguousarray(y_pred, dtype=float), np.ascontiguousarray(t, dtype=float),
                                     _CORRECT_ITERS, y):
        return None
    a, lam = y[:-1], y[-1] * _LAM_SCALE
    scale = 1.0 + np.abs(model.k(lam)).sum(axis=1).max() * np.abs(a).max() + np.abs(model.b(lam)).max()
    if np.abs(model.f(a, lam)).max() > 1e-10 * scale:
        return None
    return y


def _max_real_y(model: _LamModel, y: np.ndarray) -> float:
    return model.max_real(y[:-1], y[-1] * _LAM_SCALE)


@dataclass(frozen=True)
class _TrackResult:
    lam_loss: float | None     # lam where the branch lost stability (None: it did not)
    lam_max_stable: float      # largest lam visited while stable


def _track_branch(model: _LamModel, a0: np.ndarray, lam0: float, lam_stop: float, *,
                  h0: float = 0.05, h_max: float = 0.1, h_min: float = 1e-7,
                  max_steps: int = 2000, xtol: float = 1e-12) -> _TrackResult:
    """Follow the stable branch through ``(a0, lam0)`` towards larger ``lam`` until it loses
    stability (refined by brentq), leaves ``[lam0 / 2, lam_stop]``, or stops converging."""
    y = np.append(np.asarray(a0, dtype=float), lam0 / _LAM_SCALE)
    # initial tangent: da/dtheta = -J^-1 dF/dtheta, towards increasing lam
    jac = model.jac(a0, lam0)
    try:
        da = -np.linalg.solve(jac, _LAM_SCALE * model.f_lam(a0))
    except np.linalg.LinAlgError:
        da = np.zeros_like(a0)
    t = np.append(da, 1.0)
    t /= np.linalg.norm(t)
    m = _max_real_y(model, y)
    lam_best = lam0
    h = h0
    for _ in range(max_steps):
        y_new = _correct(model, y + h * t, t)
        if y_new is None or np.linalg.norm(y_new - (y + h * t)) > 0.5 * h:
            h *= 0.5
            if h < h_min:
                return _TrackResult(None, lam_best)       # lost the branch: report what we saw
            continue
        m_new = _max_real_y(model, y_new)
        if m < 0.0 <= m_new:
            y_base, t_base = y.copy(), t.copy()

            def g(sigma: float) -> float:
                if sigma == 0.0:
                    return m
                yy = _correct(model, y_base + sigma * t_base, t_base)
                return m_new if yy is None else _max_real_y(model, yy)

            sigma = scipy.optimize.brentq(g, 0.0, h, xtol=xtol, rtol=4 * np.finfo(float).eps)
            yy = _correct(model, y_base + sigma * t_base, t_base)
            lam_loss = float((yy if yy is not None else y_new)[-1] * _LAM_SCALE)
            return _TrackResult(lam_loss, max(lam_best, lam_loss))
        lam_new = float(y_new[-1] * _LAM_SCALE)
        if m_new < 0.0:
            lam_best = max(lam_best, lam_new)
        t = _tangent(model, y_new, t)
        y, m = y_new, m_new
        if not lam0 / 2.0 <= lam_new <= lam_stop:
            return _TrackResult(None, lam_best)
        h = min(1.5 * h, h_max)
    return _TrackResult(None, lam_best)


# --------------------------------------------------------------------------------------
# Public functions
# --------------------------------------------------------------------------------------


def flat_plate_flutter_lam(params: PanelParams, *, lam_max: float = 5000.0) -> float | None:
    """Linear flutter ``lam`` of the flat plate ``a = 0`` ignoring loads (P, maneuver):
    the first ``lam`` where ``max Re(eig)`` of ``[[0, I], [-G, -delta I]]`` turns positive
    after being negative, or None (e.g. the flat plate is never stable)."""
    params = _check_params(params)
    model = _LamModel.build(params, 1.0)

    def m(lam: float) -> float:
        return _max_real_from_static(model.g0 + lam * model.g1, model.delta(lam))

    grid = np.concatenate((np.linspace(1.0, 100.0, 12), np.geomspace(110.0, lam_max, 60)))
    kk = np.linalg.eigvals(model.g0[None] + grid[:, None, None] * model.g1[None]).astype(complex)
    dl = model.delta1 * np.sqrt(grid)[:, None]
    vals = ((-dl + np.sqrt(dl * dl - 4.0 * kk).real) / 2.0).max(axis=1)
    for (x0, m0), (x1, m1) in zip(zip(grid, vals), zip(grid[1:], vals[1:])):
        if m0 < 0.0 <= m1:
            return float(scipy.optimize.brentq(m, x0, x1, xtol=1e-12, rtol=4 * np.finfo(float).eps))
    return None


#: Extra seeded random starts of the batched equilibrium search (beyond equilibria's own).
_EXTRA_STARTS = 8
#: Newton iterations of the batched equilibrium search.
_BATCH_ITERS = 60


def _stable_many(model: _LamModel, lams: list[float]) -> list[list[np.ndarray]]:
    """The stable equilibria at each ``lam``: all starts of :func:`equilibria` (plus
    ``_EXTRA_STARTS`` random ones) solved at once by the compiled batched, damped Newton
    (``static_newton_batch``), held to the same residual test, deduplicated, and kept if
    stable."""
    n = model.p.size
    rows, owner = [], []
    for i, lam in enumerate(lams):
        prob = _Static(k=model.k(lam), b=model.b(lam), cubic=model.cubic, s2=model.s2)
        st = _starts(prob, 4 + _EXTRA_STARTS, 0)
        rows += st
        owner += [i] * len(st)
    a = np.array(rows)
    idx = np.array(owner)
    ks = np.stack([model.k(lam) for lam in lams])[idx]
    bs = np.stack([model.b(lam) for lam in lams])[idx]
    cubic, s2 = model.cubic, model.s2

    xs = np.empty_like(a)
    fmax = np.empty(a.shape[0])
    kernels.kernels_for(n).static_newton_batch(np.ascontiguousarray(ks), np.ascontiguousarray(bs),
                                               np.ascontiguousarray(cubic, dtype=float),
                                               np.ascontiguousarray(s2, dtype=float), a, _BATCH_ITERS,
                                               1e-3 * RESIDUAL_TOL, xs, fmax)
    a = xs
    scale = 1.0 + np.abs(ks).sum(axis=2).max(axis=1) * np.abs(a).max(axis=1) + np.abs(bs).max(axis=1)
    ok = np.all(np.isfinite(a), axis=1) & (fmax <= RESIDUAL_TOL * scale)
    out: list[list[np.ndarray]] = [[] for _ in lams]
    found: list[list[np.ndarray]] = [[] for _ in lams]
    for i in range(len(lams)):
        rows = a[ok & (idx == i)]
        if not rows.size:
            continue
        # as equilibria's _is_new: a root is new unless within DEDUP_TOL (1 + |r|_inf) of a kept r
        dist = np.abs(rows[:, None, :] - rows[None, :, :]).max(axis=2).tolist()
        tol = (DEDUP_TOL * (1.0 + np.abs(rows).max(axis=1))).tolist()
        keep: list[int] = []
        for r in range(len(rows)):
            if all(dist[r][k] > tol[k] for k in keep):
                keep.append(r)
        found[i] = [rows[k].copy() for k in keep]
    for i, lam in enumerate(lams):
        if found[i]:
            mr = _max_real_batch(np.stack([model.jac(r, lam) for r in found[i]]), model.delta(lam))
            out[i] = [r for r, m in zip(found[i], mr) if m < -STABILITY_TOL]
    return out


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
    if isinstance(lam_max, bool) or not isinstance(lam_max, (int, float)) or not (math.isfinite(lam_max) and lam_max > 0):
        raise ValueError(f"lam_max must be a finite number > 0, got {lam_max!r}")
    model = _LamModel.build(params, load_factor)
    if model.delta1 <= 0.0:
        # the trace of every linearisation [[0, I], [-J, -delta I]] is -N delta >= 0: some
        # eigenvalue has a real part >= 0, so no static state is ever stable
        return 0.0

    # 1. bracket: a lam with a stable equilibrium
    lam_f = flat_plate_flutter_lam(params, lam_max=lam_max)
    x0 = 0.9 * lam_f if lam_f is not None else min(100.0, lam_max)
    candidates = [x0]
    for k in range(1, 40):
        for x in (x0 / 1.25**k, x0 * 1.25**k):
            if 0.5 <= x <= lam_max:
                candidates.append(x)
    lam_lo, stable = None, []
    chunks = [candidates[:1]] + [candidates[i:i + 8] for i in range(1, len(candidates), 8)]
    for chunk in chunks:
        for x, st in zip(chunk, _stable_many(model, chunk)):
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
        for x, st in zip(checks, _stable_many(model, checks) if checks else []):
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
        raise ValueError(f"lam_values must be a non-empty 1-D array of finite values >= 0, got {lam_values!r}")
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
                sol = scipy.optimize.root(lambda x: (model.f(x, lam), model.jac(x, lam)), a, jac=True,
                                          method="hybr", options={"xtol": 1e-13})
            if sol is None or not sol.success:
                eqs = equilibria(replace(params, lam=lam), load_factor)
                ref = a if a is not None else np.zeros(params.n_modes)
                a = min((e.a for e in eqs), key=lambda x: float(np.abs(x - ref).max()))
            else:
                a = sol.x
        out[i] = _eigs_from_static(model.jac(a, lam), model.delta(lam))
    return out
