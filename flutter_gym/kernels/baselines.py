"""The speed benchmarks' baselines: plain numba RK4s of Eq. 20 for a constant maneuver,
written as a competent user would (loops over ``range(N)``, preallocated work arrays),
sharing no code with the generated kernels they are compared against
(:mod:`flutter_gym.benchmarks.bench`). Not used by the envs or the analysis."""

from __future__ import annotations

import numba

from ..params import aero_pattern
from .cache import cached_njit

__all__ = ["plain_numba_rk4", "plain_numba_rk4_batch", "specialised_numba_rk4"]


@cached_njit(inline="always")
def _plain_acc(G, F, d, cubic, s2, delta, W, x, out):
    """a'' of Eq. 20 for a constant maneuver (forcing F = p + Omega v, W = gamma Omega^2)."""
    n = G.shape[0]
    S = 0.0
    for s in range(n):
        S += s2[s] * x[s] * x[s]
    for r in range(n):
        g = 0.0
        for s in range(n):
            g += G[r, s] * x[s]
        out[n + r] = F[r] - delta * x[n + r] - g - (cubic[r] * S + W) * x[r]
        out[r] = x[n + r]


@cached_njit
def plain_numba_rk4(G, p, d, v, cubic, s2, delta, gamma, om, x0, dt, nsteps, work):
    """A plain, competent numba RK4: loops over range(N) (N at run time), the constant
    forcing hoisted out of the loop, every work array preallocated (``work`` (6, 2N)), no
    allocation per step. The baseline of the core section."""
    n = G.shape[0]
    nx = 2 * n
    x, k1, k2, k3, k4, tmp = work[0], work[1], work[2], work[3], work[4], work[5]
    F = p + om * v
    W = gamma * om * om
    for i in range(nx):
        x[i] = x0[i]
    for _ in range(nsteps):
        _plain_acc(G, F, d, cubic, s2, delta, W, x, k1)
        for i in range(nx):
            tmp[i] = x[i] + 0.5 * dt * k1[i]
        _plain_acc(G, F, d, cubic, s2, delta, W, tmp, k2)
        for i in range(nx):
            tmp[i] = x[i] + 0.5 * dt * k2[i]
        _plain_acc(G, F, d, cubic, s2, delta, W, tmp, k3)
        for i in range(nx):
            tmp[i] = x[i] + dt * k3[i]
        _plain_acc(G, F, d, cubic, s2, delta, W, tmp, k4)
        for i in range(nx):
            x[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
    return x


@cached_njit(parallel=True)
def plain_numba_rk4_batch(G, p, d, v, cubic, s2, delta, gamma, om, x0s, dt, nsteps, work):
    """plain_numba_rk4 for B panels (G (B, N, N), p, d, v (B, N), delta, gamma, om (B,)),
    panels in a prange; work (B, 6, 2N) preallocated."""
    for b in numba.prange(x0s.shape[0]):
        plain_numba_rk4(G[b], p[b], d[b], v[b], cubic, s2, delta[b], gamma[b], om[b], x0s[b], dt, nsteps, work[b])


def specialised_numba_rk4(n: int):
    """A numba RK4 specialised by a factory: N, the aero pattern A (its zeros skipped) and
    ``r^2`` closed over as constants, otherwise the loops of :func:`plain_numba_rk4`.
    Returns ``rk4(lam, gdiag, F, delta, W, kappa, x0, dt, nsteps, work)``."""
    pattern = aero_pattern(n)
    pairs = tuple((r, s) for r in range(n) for s in range(n) if pattern[r, s] != 0.0)
    rows = tuple(r for r, _ in pairs)
    cols = tuple(s for _, s in pairs)
    vals = tuple(float(pattern[r, s]) for r, s in pairs)
    r2 = tuple(float((r + 1) ** 2) for r in range(n))
    m = len(pairs)
    nx = 2 * n

    @numba.njit(inline="always")
    def acc(lam, gdiag, F, delta, W, kappa, x, out):
        S = 0.0
        for s in range(n):
            S += r2[s] * x[s] * x[s]
        for r in range(n):
            out[n + r] = F[r] - delta * x[n + r] - (gdiag[r] + kappa * r2[r] * S + W) * x[r]
            out[r] = x[n + r]
        for q in range(m):
            out[n + rows[q]] -= lam * vals[q] * x[cols[q]]

    @numba.njit
    def rk4(lam, gdiag, F, delta, W, kappa, x0, dt, nsteps, work):
        x, k1, k2, k3, k4, tmp = work[0], work[1], work[2], work[3], work[4], work[5]
        for i in range(nx):
            x[i] = x0[i]
        for _ in range(nsteps):
            acc(lam, gdiag, F, delta, W, kappa, x, k1)
            for i in range(nx):
                tmp[i] = x[i] + 0.5 * dt * k1[i]
            acc(lam, gdiag, F, delta, W, kappa, tmp, k2)
            for i in range(nx):
                tmp[i] = x[i] + 0.5 * dt * k2[i]
            acc(lam, gdiag, F, delta, W, kappa, tmp, k3)
            for i in range(nx):
                tmp[i] = x[i] + dt * k3[i]
            acc(lam, gdiag, F, delta, W, kappa, tmp, k4)
            for i in range(nx):
                x[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
        return x

    return rk4
