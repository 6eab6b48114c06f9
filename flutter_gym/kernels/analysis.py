"""Analysis drivers around the generated step and the loop form of Eq. 20.

:func:`make_analysis` builds, for the generated module of N modes:

- ``batch_stats``: integrate a batch without storing trajectories; in-kernel reductions
  (sensor min/max/mean/mean-square, parabola-interpolated local maxima of ``w``,
  interpolated upward crossings of a plane ``x[section] = level`` with the full state and
  time there, final state). The step is the one of ``integrate_batch``.
- ``tangent_batch`` / ``lorenz_tangent_batch``: Benettin / QR (modified Gram-Schmidt)
  Lyapunov integration. Both run the same driver ``_benettin_lane``; only the model's
  tangent RK4 step differs (``model`` 0 = panel, 1 = Lorenz 1963), so the Lorenz check
  tests the panel code path.
- ``monodromy`` / ``monodromy_batch``: the state and tangent columns over a period.
- ``jacobian``: the analytic state Jacobian ``d x'/d x`` (2N x 2N); ``rhs``: x' (loop form).

The static problem (equilibria, the flutter boundary's tracking) is compiled in
:mod:`flutter_gym.kernels.flutter`.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from types import ModuleType, SimpleNamespace
from typing import Any

import numpy as np
from numba import njit, prange

from .layout import BLOCK, CUBIC_OFF, D_OFF, DELTA_OFF, FLUSH_TINY, GAMMA_OFF, P_OFF, S2_OFF, SENSOR_OFF, V_OFF
from .maneuver import maneuver, stage_maneuver

__all__ = ["make_analysis"]

TINY = FLUSH_TINY


def make_analysis(g: ModuleType, jit: Callable[..., Any], integ: SimpleNamespace) -> SimpleNamespace:
    """The analysis kernels for the generated module ``g`` (N modes) and the block helpers
    ``integ`` of :func:`~flutter_gym.kernels.integrators.make_integrators`."""
    N = g.N
    NX = g.NX
    ROWS = integ.ROWS
    O_P, O_D, O_V, O_CUBIC, O_S2, SENSOR = (N * N + k * N for k in (P_OFF, D_OFF, V_OFF, CUBIC_OFF, S2_OFF, SENSOR_OFF))
    O_DELTA, O_GAMMA = N * N + 6 * N + DELTA_OFF, N * N + 6 * N + GAMMA_OFF
    load_wk, wk_maneuver, wk_step, wk_flush, wk_finite = (
        integ.load_wk,
        integ.wk_maneuver,
        integ.wk_step,
        integ.wk_flush,
        integ.wk_finite,
    )

    def entry(fn: Callable[..., Any]) -> Any:
        return jit(fn)

    def entry_parallel(fn: Callable[..., Any]) -> Any:
        return jit(fn, parallel=True)

    @njit(inline="always")
    def _acc(c, om, omd, xs, out):
        """a'' into out (N,) for the state xs (NX,) -- the loop form used by the tangent kernel."""
        S = 0.0
        for s in range(N):
            S += c[O_S2 + s] * xs[s] * xs[s]
        W = c[O_GAMMA] * om * om
        for r in range(N):
            g = 0.0
            for s in range(N):
                g += c[r * N + s] * xs[s]
            out[r] = (
                c[O_P + r]
                + omd * c[O_D + r]
                + om * c[O_V + r]
                - c[O_DELTA] * xs[N + r]
                - g
                - c[O_CUBIC + r] * xs[r] * S
                - W * xs[r]
            )

    @njit(inline="always")
    def _jac_vec(c, om, xs, y, out):
        """(d a''/d x) y into out (N,) for tangent vector y (NX,) at state xs."""
        S = 0.0
        Sy = 0.0
        for s in range(N):
            q = c[O_S2 + s]
            S += q * xs[s] * xs[s]
            Sy += q * xs[s] * y[s]
        W = c[O_GAMMA] * om * om
        for r in range(N):
            g = 0.0
            for s in range(N):
                g += c[r * N + s] * y[s]
            cr = c[O_CUBIC + r]
            out[r] = -c[O_DELTA] * y[N + r] - g - cr * (S * y[r] + 2.0 * xs[r] * Sy) - W * y[r]

    @entry
    def rhs(c, om, omd, x, out):
        """x' of Eq. 20 into out (NX,) (loop form; for tests, scipy and equilibria)."""
        acc = np.empty(N)
        _acc(c, om, omd, x, acc)
        for i in range(N):
            out[i] = x[N + i]
            out[N + i] = acc[i]

    @njit
    def _stats_begin(coefs, lo, w, WK, XP, WP):
        """Start of the measured window: previous state and w := the current ones."""
        for ln in range(w):
            wn = 0.0
            for r in range(N):
                wn += coefs[lo + ln, SENSOR + r] * WK[r * BLOCK + ln]
            WP[0, ln] = wn
            WP[1, ln] = wn
            for i in range(NX):
                XP[i, ln] = WK[i * BLOCK + ln]

    @njit
    def _stats_update(
        coefs,
        step,
        n_transient,
        lo,
        w,
        t,
        h,
        section,
        level,
        max_points,
        WK,
        XP,
        WP,
        alive,
        wmin,
        wmax,
        wmean,
        wms,
        npeaks,
        peaks,
        ncross,
        cross,
        done,
    ):
        """Reductions of batch_stats after one step of a block (state in WK now, XP one step
        before); copies the state into XP at the end."""
        for ln in range(w):
            if not alive[ln]:
                continue
            b = lo + ln
            wn = 0.0
            for r in range(N):
                wn += coefs[lo + ln, SENSOR + r] * WK[r * BLOCK + ln]
            sn = WK[section * BLOCK + ln] - level
            sp = XP[section, ln] - level
            if not math.isfinite(wn + sn):
                alive[ln] = False
                done[b] = step + 1
                continue
            if step >= n_transient:
                if wn < wmin[b]:
                    wmin[b] = wn
                if wn > wmax[b]:
                    wmax[b] = wn
                wmean[b] += wn
                wms[b] += wn * wn
                y0 = WP[0, ln]
                y1 = WP[1, ln]
                if step >= n_transient + 1 and y1 > y0 and y1 >= wn:
                    k = npeaks[b] % max_points
                    den = y0 - 2.0 * y1 + wn
                    pk = y1
                    if den < 0.0:
                        pk = y1 - 0.125 * (y0 - wn) * (y0 - wn) / den
                    peaks[b, k] = pk
                    npeaks[b] += 1
                if sp < 0.0 and sn >= 0.0:
                    k = ncross[b] % max_points
                    frac = -sp / (sn - sp)
                    cross[b, k, 0] = t + frac * h
                    cross[b, k, 1] = y1 + frac * (wn - y1)
                    for i in range(NX):
                        cross[b, k, 2 + i] = XP[i, ln] + frac * (WK[i * BLOCK + ln] - XP[i, ln])
                    ncross[b] += 1
            WP[0, ln] = WP[1, ln]
            WP[1, ln] = wn
            for i in range(NX):
                XP[i, ln] = WK[i * BLOCK + ln]

    @entry_parallel
    def batch_stats(
        coefs,
        kinds,
        tabs,
        x0s,
        t0,
        h,
        n_transient,
        n_measure,
        section,
        level,
        max_points,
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
    ):
        """Integrate without storing trajectories; reduce over the last n_measure steps.

        The step is the core's wk_step (the very arithmetic of integrate_batch). Per lane b:
        min/max/mean/mean-square of the sensor deflection w; local maxima of w (count
        npeaks[b]; the LAST max_points values kept in peaks[b] as a ring buffer, the k-th at
        k % max_points; vertex of the parabola through the three samples); upward crossings of
        x[section] = level (count ncross[b]; ring buffer of the last max_points, the k-th in
        cross[b, k % max_points] = (t, w, x_0..x_{NX-1}), linearly interpolated within the
        step); the final state x_final[b]. done[b] = completed steps (< total: the state
        turned non-finite, the reductions then cover what was computed).
        """
        nb = x0s.shape[0]
        nblocks = (nb + BLOCK - 1) // BLOCK
        nsteps = n_transient + n_measure
        for blk in prange(nblocks):
            lo = blk * BLOCK
            w = min(BLOCK, nb - lo)
            WK = np.zeros(ROWS * BLOCK)
            XP = np.zeros((NX, BLOCK))  # state one step ago (measured window)
            WP = np.zeros((2, BLOCK))  # w two steps ago, w one step ago
            alive = np.ones(BLOCK, dtype=np.bool_)
            varying = load_wk(coefs, kinds, tabs, x0s, lo, w, t0, h, WK)
            for ln in range(w):
                b = lo + ln
                done[b] = nsteps
                wmin[b] = np.inf
                wmax[b] = -np.inf
                wmean[b] = 0.0
                wms[b] = 0.0
                npeaks[b] = 0
                ncross[b] = 0
            for step in range(nsteps):
                t = t0 + step * h
                if varying:
                    wk_maneuver(kinds, tabs, lo, w, t, h, WK)
                if step == n_transient:
                    _stats_begin(coefs, lo, w, WK, XP, WP)
                wk_step(WK, w)
                if (step + 1) % 64 == 0:
                    wk_flush(WK, w)
                if step >= n_transient:
                    _stats_update(
                        coefs,
                        step,
                        n_transient,
                        lo,
                        w,
                        t,
                        h,
                        section,
                        level,
                        max_points,
                        WK,
                        XP,
                        WP,
                        alive,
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
                elif (step + 1) % 64 == 0 or step + 1 == n_transient:
                    for ln in range(w):
                        if alive[ln] and not wk_finite(WK, ln):
                            alive[ln] = False
                            done[lo + ln] = step + 1
            for ln in range(w):
                b = lo + ln
                for i in range(NX):
                    x_final[b, i] = WK[i * BLOCK + ln]
                m = done[b] - n_transient
                if m > 0:
                    wmean[b] /= m
                    wms[b] /= m

    @entry
    def jacobian(c, om, x, out):
        """Analytic Jacobian d x'/d x of Eq. 20 at state x (NX,) into out (NX, NX)."""
        y = np.zeros(NX)
        jy = np.empty(N)
        for j in range(NX):
            y[:] = 0.0
            y[j] = 1.0
            _jac_vec(c, om, x, y, jy)
            for i in range(N):
                out[i, j] = y[N + i]
                out[N + i, j] = jy[i]

    @njit
    def _tangent_step(c, om0, omd0, om1, omd1, om2, omd2, h, x, Y, k, ws, ky):
        """One RK4 step of the panel state x and of k tangent columns Y (NX, k): the exact
        linearisation of the RK4 map (each stage's tangent uses that stage's state).
        ws (12, NX) and ky (4, NX, k) are work arrays."""
        xs = ws[0]
        acc = ws[1]
        kx = ws[2:6]
        stx = ws[6:10]
        yst = ws[10]
        jy = ws[11]
        for i in range(NX):
            stx[0, i] = x[i]
        oms = (om0, om1, om1, om2)
        omds = (omd0, omd1, omd1, omd2)
        fr = (0.5, 0.5, 1.0, 0.0)
        for st in range(4):
            for i in range(NX):
                xs[i] = stx[st, i]
            _acc(c, oms[st], omds[st], xs, acc)
            for i in range(N):
                kx[st, i] = xs[N + i]
                kx[st, N + i] = acc[i]
            for j in range(k):
                for i in range(NX):
                    yst[i] = Y[i, j]
                    if st > 0:
                        yst[i] += fr[st - 1] * h * ky[st - 1, i, j]
                _jac_vec(c, oms[st], xs, yst, jy)
                for i in range(N):
                    ky[st, i, j] = yst[N + i]
                    ky[st, N + i, j] = jy[i]
            if st < 3:
                for i in range(NX):
                    stx[st + 1, i] = x[i] + fr[st] * h * kx[st, i]
        for i in range(NX):
            x[i] += h / 6.0 * (kx[0, i] + 2.0 * kx[1, i] + 2.0 * kx[2, i] + kx[3, i])
            for j in range(k):
                Y[i, j] += h / 6.0 * (ky[0, i, j] + 2.0 * ky[1, i, j] + 2.0 * ky[2, i, j] + ky[3, i, j])

    @njit
    def _lorenz_tangent_step(c, h, x, Y, k, ws, ky):
        """One RK4 step of Lorenz (c = sigma, rho, beta) and its exact RK4 linearisation."""
        sg = c[0]
        rh = c[1]
        bt = c[2]
        kx = ws[2:6]
        stx = ws[6:10]
        fr = (0.5, 0.5, 1.0, 0.0)
        for i in range(3):
            stx[0, i] = x[i]
        for st in range(4):
            p = stx[st, 0]
            q = stx[st, 1]
            r = stx[st, 2]
            kx[st, 0] = sg * (q - p)
            kx[st, 1] = p * (rh - r) - q
            kx[st, 2] = p * q - bt * r
            for j in range(k):
                y0 = Y[0, j]
                y1 = Y[1, j]
                y2 = Y[2, j]
                if st > 0:
                    y0 += fr[st - 1] * h * ky[st - 1, 0, j]
                    y1 += fr[st - 1] * h * ky[st - 1, 1, j]
                    y2 += fr[st - 1] * h * ky[st - 1, 2, j]
                ky[st, 0, j] = sg * (y1 - y0)
                ky[st, 1, j] = (rh - r) * y0 - y1 - p * y2
                ky[st, 2, j] = q * y0 + p * y1 - bt * y2
            if st < 3:
                for i in range(3):
                    stx[st + 1, i] = x[i] + fr[st] * h * kx[st, i]
        for i in range(3):
            x[i] += h / 6.0 * (kx[0, i] + 2.0 * kx[1, i] + 2.0 * kx[2, i] + kx[3, i])
            for j in range(k):
                Y[i, j] += h / 6.0 * (ky[0, i, j] + 2.0 * ky[1, i, j] + 2.0 * ky[2, i, j] + ky[3, i, j])

    @njit
    def _mgs(Y, logs):
        """Modified Gram-Schmidt in place on the columns of Y; adds log of the norms to logs."""
        nx = Y.shape[0]
        k = Y.shape[1]
        for j in range(k):
            for p in range(j):
                dot = 0.0
                for i in range(nx):
                    dot += Y[i, p] * Y[i, j]
                for i in range(nx):
                    Y[i, j] -= dot * Y[i, p]
            nrm = 0.0
            for i in range(nx):
                nrm += Y[i, j] * Y[i, j]
            nrm = math.sqrt(nrm)
            logs[j] += math.log(nrm)
            for i in range(nx):
                Y[i, j] /= nrm

    @njit
    def _benettin_lane(model, c, kind, tab, x, Y, t0, h, n_transient, n_measure, renorm_every, logs):
        """Benettin / QR driver shared by every model: advance x and the tangent columns Y
        (nx, k) by RK4; re-orthonormalise (MGS) every renorm_every steps and at the end; sum
        the logs of the norms only after n_transient steps. model 0 = panel (c packed
        coefficients, maneuver (kind, tab)), 1 = Lorenz (c = sigma, rho, beta).
        Returns the completed steps (< total: non-finite state or tangent)."""
        nx = x.shape[0]
        k = Y.shape[1]
        nsteps = n_transient + n_measure
        ws = np.zeros((12, nx))
        ky = np.zeros((4, nx, k))
        sink = np.zeros(k)
        for j in range(k):
            logs[j] = 0.0
        om0, omd0 = 0.0, 0.0
        if model == 0:
            om0, omd0 = maneuver(kind, tab, t0)
        om1, omd1 = om0, omd0
        om2, omd2 = om0, omd0
        for step in range(nsteps):
            if model == 0:
                if kind != 0:
                    t = t0 + step * h
                    om0, omd0, om1, omd1, om2, omd2 = stage_maneuver(kind, tab, t, h)
                _tangent_step(c, om0, omd0, om1, omd1, om2, omd2, h, x, Y, k, ws, ky)
            else:
                _lorenz_tangent_step(c, h, x, Y, k, ws, ky)
            if (step + 1) % 64 == 0:  # no subnormals (the flush of wk_flush)
                tiny = True
                for i in range(nx):
                    if not abs(x[i]) < TINY:
                        tiny = False
                if tiny:
                    for i in range(nx):
                        x[i] = 0.0
            if (step + 1) % renorm_every == 0 or step + 1 == nsteps:
                if step + 1 > n_transient:
                    _mgs(Y, logs)
                else:
                    _mgs(Y, sink)
                fin = True
                for i in range(nx):
                    if not math.isfinite(x[i]):
                        fin = False
                for j in range(k):
                    if not math.isfinite(logs[j]) or not math.isfinite(sink[j]):
                        fin = False
                if not fin:
                    return step + 1
        return nsteps

    @entry_parallel
    def tangent_batch(coefs, kinds, tabs, x0s, Y0s, t0, h, n_transient, n_measure, renorm_every, x_final, logs, done):
        """Benettin / QR Lyapunov integration of the panel per lane (lanes in parallel).

        Y0s (B, NX, k) initial tangent columns. logs (B, k) receives the sums of the logs of
        the MGS norms after n_transient steps (divide by n_measure * h for the exponents);
        x_final (B, NX); done (B,) completed steps as in integrate_batch.
        """
        nb = x0s.shape[0]
        for b in prange(nb):
            x = x0s[b].copy()
            Y = Y0s[b].copy()
            done[b] = _benettin_lane(
                0, coefs[b], kinds[b], tabs[b], x, Y, t0, h, n_transient, n_measure, renorm_every, logs[b]
            )
            for i in range(NX):
                x_final[b, i] = x[i]

    @entry_parallel
    def lorenz_tangent_batch(cs, x0s, Y0s, h, n_transient, n_measure, renorm_every, x_final, logs, done):
        """As tangent_batch for the Lorenz system (cs (B, 3) = sigma, rho, beta; x (B, 3))."""
        nb = x0s.shape[0]
        tab = np.zeros(1)
        for b in prange(nb):
            x = x0s[b].copy()
            Y = Y0s[b].copy()
            done[b] = _benettin_lane(1, cs[b], 0, tab, x, Y, 0.0, h, n_transient, n_measure, renorm_every, logs[b])
            for i in range(3):
                x_final[b, i] = x[i]

    @entry
    def monodromy(c, kind, tab, x0, t0, h, nsteps, Y, traj):
        """RK4 from x0 over nsteps steps of the state and of the tangent columns Y (NX, k), in
        place (Y = I on entry gives the monodromy matrix of the RK4 map; k = 0 integrates the
        state alone). traj (nsteps + 1, NX) receives the states, row 0 = x0. The step is
        _tangent_step's (the exact linearisation used by tangent_batch). Returns the completed
        steps (< nsteps: the state or a tangent turned non-finite)."""
        k = Y.shape[1]
        ws = np.zeros((12, NX))
        ky = np.zeros((4, NX, k))
        x = x0.copy()
        for i in range(NX):
            traj[0, i] = x[i]
        om0, omd0 = maneuver(kind, tab, t0)
        om1, omd1 = om0, omd0
        om2, omd2 = om0, omd0
        for step in range(nsteps):
            if kind != 0:
                om0, omd0, om1, omd1, om2, omd2 = stage_maneuver(kind, tab, t0 + step * h, h)
            _tangent_step(c, om0, omd0, om1, omd1, om2, omd2, h, x, Y, k, ws, ky)
            fin = True
            for i in range(NX):
                traj[step + 1, i] = x[i]
                if not math.isfinite(x[i]):
                    fin = False
            if (step + 1) % 64 == 0 or step + 1 == nsteps:
                for j in range(k):
                    for i in range(NX):
                        if not math.isfinite(Y[i, j]):
                            fin = False
            if not fin:
                return step + 1
        return nsteps

    @entry_parallel
    def monodromy_batch(coefs, kinds, tabs, x0s, t0, h, nsteps, Ys, x_final, done):
        """monodromy for B lanes in parallel (lane b: coefs[b], kinds[b], tabs[b], x0s[b],
        tangents Ys[b] (NX, k) in place, steps nsteps[b] of size h[b]); x_final (B, NX)."""
        nb = x0s.shape[0]
        for b in prange(nb):
            traj = np.empty((nsteps[b] + 1, NX))
            done[b] = monodromy(coefs[b], kinds[b], tabs[b], x0s[b], t0, h[b], nsteps[b], Ys[b], traj)
            for i in range(NX):
                x_final[b, i] = traj[min(done[b], nsteps[b]), i]

    return SimpleNamespace(
        rhs=rhs,
        batch_stats=batch_stats,
        jacobian=jacobian,
        tangent_batch=tangent_batch,
        lorenz_tangent_batch=lorenz_tangent_batch,
        monodromy=monodromy,
        monodromy_batch=monodromy_batch,
    )
