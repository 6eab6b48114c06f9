"""RK4 drivers around the generated step: one trajectory, and batches in lane blocks.

:func:`make_integrators` builds them for the generated module ``g`` of N modes (see
:mod:`flutter_gym.kernels.codegen`). The batched drivers keep a block of ``BLOCK`` lanes in
a flat work array ``WK`` (row r of lane ln at ``r * BLOCK + ln``: the state, the step's
constants, the stage forcing) and run the generated step in a loop over the lanes, which
LLVM vectorises. The single-trajectory driver runs the same arithmetic on a tuple in
registers (mode pairs for even N), so batch and single results agree bit for bit.

Subnormals: every 64 RK4 steps (after steps 64, 128, ...; in every driver at the same
steps) a state whose every component has ``|x| < FLUSH_TINY`` is set to zero (the flat
plate). A decaying response would otherwise settle near 1e-320, where each operation takes
a microcode assist; until a whole state first falls below the threshold nothing changes.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from types import ModuleType, SimpleNamespace
from typing import Any

import numpy as np
from numba import literal_unroll, njit, prange

from .layout import BLOCK, FLUSH_TINY
from .maneuver import maneuver, pulse_stages, sincos_pulse, stage_maneuver

__all__ = ["make_integrators"]


@njit
def state_tiny(x, tiny):
    """Whether every component of the state tuple x has |x| < tiny."""
    small = True
    for v in literal_unroll(x):
        small = small and abs(v) < tiny
    return small


@njit
def state_finite(x):
    """Whether every component of the state tuple x is finite."""
    acc = 0.0
    for v in literal_unroll(x):
        acc += 0.0 * v
    return math.isfinite(acc)


def _state_forms(g: ModuleType) -> tuple[Any, ...]:
    """(prepare, enter, leave, forcing_const, forcing, step_const, step) of the single
    trajectory: the mode-pair functions of ``g`` for even N, else the scalar ones."""
    if g.N % 2 == 0:
        return (
            g.pair_consts,
            g.to_pairs,
            g.from_pairs,
            g.pair_forcing_const,
            g.pair_forcing,
            g.pair_step_const,
            g.pair_step,
        )

    @njit(inline="always")
    def same(c):
        return c

    @njit(inline="always")
    def forcing_const(C, P, om0, omd0):
        return g.forcing_const(C, om0, omd0)

    @njit(inline="always")
    def forcing(C, P, om0, omd0, om1, omd1, om2, omd2):
        return g.forcing(C, om0, omd0, om1, omd1, om2, omd2)

    return same, same, same, forcing_const, forcing, g.step_const, g.step


def make_integrators(g: ModuleType, jit: Callable[..., Any], tiny: float = FLUSH_TINY) -> SimpleNamespace:
    """``integrate_single``, ``integrate_batch(_serial)``, ``tangent1_batch`` and the block
    helpers (``load_wk``, ``wk_step``, ...) for the generated module ``g``; ``jit``
    compiles an entry point (see :func:`flutter_gym.kernels.cache.make_jit`); ``tiny``
    the flush threshold (0 disables the flush)."""
    NX = g.NX
    RC = NX  # first row of the step's constants in WK
    RF = NX + g.NCONST  # first row of the stage forcing
    ROWS = RF + g.NFORCING  # rows of a block's work array (tangent kernels: NX more after them)
    prepare, enter, leave, forcing_const, forcing, step_const, step = _state_forms(g)
    load_x, store_x, load_c, store_c, store_f, load_f = g.load_x, g.store_x, g.load_c, g.store_c, g.store_f, g.load_f
    consts, lane_forcing, lane_step, lane_tangent_step = g.consts, g.forcing, g.step, g.tangent_step

    @njit(inline="always")
    def record_tail(s, zero, step_i, out, row, until_rec, until_check, rec_every):
        """Flush every 64 steps; store every rec_every steps (non-finite row: stop), else
        check finiteness every 64. Returns (stop, s, row, until_rec, until_check)."""
        x = leave(s)
        if (step_i & 63) == 63 and state_tiny(x, tiny):
            s = zero
            x = leave(s)
        until_rec -= 1
        until_check -= 1
        if until_rec == 0:
            until_rec = rec_every
            until_check = 64
            store_x(out[row], 0, 1, 0, x)
            row += 1
            if not state_finite(x):
                return True, s, row, until_rec, until_check
        elif until_check == 0:
            until_check = 64
            if not state_finite(x):
                return True, s, row, until_rec, until_check
        return False, s, row, until_rec, until_check

    def integrate_single(coef, kind, tab, xinit, t0, h, nsteps, rec_every, out):
        """RK4 from xinit at t0; writes the state every rec_every steps into out (T, NX), row 0 = xinit.

        Returns the number of completed steps (== nsteps unless the state turned non-finite).
        """
        C = consts(coef, h)
        P = prepare(C)
        s = enter(load_x(xinit, 0, 1, 0))
        zero = enter(load_x(np.zeros(NX), 0, 1, 0))
        for i in range(NX):
            out[0, i] = xinit[i]
        om0, omd0 = maneuver(kind, tab, t0)
        row = 1
        until_rec = rec_every
        until_check = 64
        if kind == 0:
            F0 = forcing_const(C, P, om0, omd0)
            for k in range(nsteps):
                s = step_const(s, P, F0)
                stop, s, row, until_rec, until_check = record_tail(
                    s, zero, k, out, row, until_rec, until_check, rec_every
                )
                if stop:
                    return k + 1
            return nsteps
        pk = math.pi / (tab[2] - tab[1]) if kind == 1 else 0.0
        psh, pch = sincos_pulse(0.5 * pk * h)
        pe = 1e-6 * h
        for k in range(nsteps):
            t = t0 + k * h
            if kind == 1 and t >= tab[1] - pe and t + h <= tab[2] + pe:  # stage_maneuver, hoisted
                om0, omd0, om1, omd1, om2, omd2 = pulse_stages(tab[0], pk, tab[1], t, psh, pch)
            else:
                om0, omd0, om1, omd1, om2, omd2 = stage_maneuver(kind, tab, t, h)
            s = step(s, P, forcing(C, P, om0, omd0, om1, omd1, om2, omd2))
            stop, s, row, until_rec, until_check = record_tail(s, zero, k, out, row, until_rec, until_check, rec_every)
            if stop:
                return k + 1
        return nsteps

    @njit
    def load_wk(coefs, kinds, tabs, x0s, lo, w, t0, h, WK):
        """Fill a block's work array WK: rows 0..NX-1 the state, then the step's constants,
        then the forcing of the three stage times. Returns whether any lane's maneuver
        varies in time (else the forcing rows hold for the whole run)."""
        varying = False
        for ln in range(w):
            src = lo + ln
            for i in range(NX):
                WK[i * BLOCK + ln] = x0s[src, i]
            C = consts(coefs[src], h)
            store_c(WK, RC, BLOCK, ln, C)
            om, omd = maneuver(kinds[src], tabs[src], t0)
            store_f(WK, RF, BLOCK, ln, lane_forcing(C, om, omd, om, omd, om, omd))
            if kinds[src] != 0:
                varying = True
        return varying

    @njit
    def wk_maneuver(kinds, tabs, lo, w, t, h, WK):
        """Forcing rows of the block's lanes at the RK4 stage times of the step [t, t + h]."""
        for ln in range(w):
            k = kinds[lo + ln]
            if k != 0:
                om0, omd0, om1, omd1, om2, omd2 = stage_maneuver(k, tabs[lo + ln], t, h)
                store_f(WK, RF, BLOCK, ln, lane_forcing(load_c(WK, RC, BLOCK, ln), om0, omd0, om1, omd1, om2, omd2))

    @njit
    def wk_step(WK, w):
        """One RK4 step of the block's w lanes in place. The lane loop has a runtime trip
        count and constant row strides, so LLVM vectorises it without alias checks."""
        for ln in range(w):
            x = load_x(WK, 0, BLOCK, ln)
            store_x(WK, 0, BLOCK, ln, lane_step(x, load_c(WK, RC, BLOCK, ln), load_f(WK, RF, BLOCK, ln)))

    @njit
    def wk_flush(WK, w):
        """Zero the state of each lane whose components all have |x| < tiny (no subnormals;
        called after steps 64, 128, ..., as integrate_single flushes)."""
        for ln in range(w):
            small = True
            for i in range(NX):
                if not abs(WK[i * BLOCK + ln]) < tiny:
                    small = False
            if small:
                for i in range(NX):
                    WK[i * BLOCK + ln] = 0.0

    @njit
    def wk_finite(WK, ln):
        """Whether lane ln's state in WK is finite."""
        for i in range(NX):
            if not math.isfinite(WK[i * BLOCK + ln]):
                return False
        return True

    def integrate_batch(coefs, kinds, tabs, x0s, t0, h, nsteps, rec_every, out, done):
        """B independent trajectories, lanes in blocks of BLOCK (blocks in parallel in the
        parallel build).

        out (B, T, NX); done (B,) receives the completed steps per lane (< nsteps: diverged,
        records from then on NaN). Results agree bit for bit with integrate_single.
        """
        nb = x0s.shape[0]
        nblocks = (nb + BLOCK - 1) // BLOCK
        for blk in prange(nblocks):
            lo = blk * BLOCK
            w = min(BLOCK, nb - lo)
            WK = np.empty(ROWS * BLOCK)
            alive = np.ones(BLOCK, dtype=np.bool_)
            varying = load_wk(coefs, kinds, tabs, x0s, lo, w, t0, h, WK)
            for ln in range(w):
                done[lo + ln] = nsteps
                for i in range(NX):
                    out[lo + ln, 0, i] = x0s[lo + ln, i]
            row = 1
            for k in range(nsteps):
                if varying:
                    wk_maneuver(kinds, tabs, lo, w, t0 + k * h, h, WK)
                wk_step(WK, w)
                if (k + 1) % 64 == 0:
                    wk_flush(WK, w)
                record = (k + 1) % rec_every == 0
                if record or (k + 1) % 64 == 0:
                    for ln in range(w):
                        if alive[ln] and not wk_finite(WK, ln):
                            alive[ln] = False
                            done[lo + ln] = k + 1
                        if record:
                            for i in range(NX):
                                out[lo + ln, row, i] = WK[i * BLOCK + ln] if alive[ln] else np.nan
                    if record:
                        row += 1

    @njit
    def wk_tangent_step(WK, w):
        """One RK4 step of the block's lanes and of one tangent vector each (rows ROWS..ROWS+NX-1
        of WK): the state arithmetic is wk_step's, the tangent the exact linearisation."""
        for ln in range(w):
            y, yz = lane_tangent_step(
                load_x(WK, 0, BLOCK, ln),
                load_x(WK, ROWS, BLOCK, ln),
                load_c(WK, RC, BLOCK, ln),
                load_f(WK, RF, BLOCK, ln),
            )
            store_x(WK, 0, BLOCK, ln, y)
            store_x(WK, ROWS, BLOCK, ln, yz)

    def tangent1_batch(coefs, kinds, tabs, x0s, y0s, t0, h, n_transient, n_measure, renorm_every, x_final, logs, done):
        """Largest-exponent Benettin integration, lanes vectorised in blocks (blocks in parallel).

        y0s (B, NX) initial tangent vectors, normalised every renorm_every steps and at the end;
        logs (B,) the sums of the logs of the norms after n_transient steps (divide by
        n_measure * h); x_final (B, NX); done (B,) completed steps (< total: non-finite).
        """
        nb = x0s.shape[0]
        nblocks = (nb + BLOCK - 1) // BLOCK
        nsteps = n_transient + n_measure
        for blk in prange(nblocks):
            lo = blk * BLOCK
            w = min(BLOCK, nb - lo)
            WK = np.empty((ROWS + NX) * BLOCK)
            alive = np.ones(BLOCK, dtype=np.bool_)
            varying = load_wk(coefs, kinds, tabs, x0s, lo, w, t0, h, WK)
            for ln in range(w):
                for i in range(NX):
                    WK[(ROWS + i) * BLOCK + ln] = y0s[lo + ln, i]
                logs[lo + ln] = 0.0
                done[lo + ln] = nsteps
            until = renorm_every
            for k in range(nsteps):
                if varying:
                    wk_maneuver(kinds, tabs, lo, w, t0 + k * h, h, WK)
                wk_tangent_step(WK, w)
                if (k + 1) % 64 == 0:
                    wk_flush(WK, w)
                until -= 1
                if until == 0 or k + 1 == nsteps:
                    until = renorm_every
                    for ln in range(w):
                        if not alive[ln]:
                            continue
                        nrm = 0.0
                        fin = True
                        for i in range(NX):
                            zi = WK[(ROWS + i) * BLOCK + ln]
                            nrm += zi * zi
                            fin = fin and math.isfinite(WK[i * BLOCK + ln])
                        nrm = math.sqrt(nrm)
                        if not (fin and math.isfinite(nrm) and nrm > 0.0):
                            alive[ln] = False
                            done[lo + ln] = k + 1
                            continue
                        if k + 1 > n_transient:
                            logs[lo + ln] += math.log(nrm)
                        for i in range(NX):
                            WK[(ROWS + i) * BLOCK + ln] /= nrm
            for ln in range(w):
                for i in range(NX):
                    x_final[lo + ln, i] = WK[i * BLOCK + ln]

    return SimpleNamespace(
        ROWS=ROWS,
        integrate_single=jit(integrate_single),
        integrate_batch=jit(integrate_batch, parallel=True),
        integrate_batch_serial=jit(integrate_batch, name="integrate_batch_serial"),
        tangent1_batch=jit(tangent1_batch, parallel=True),
        load_wk=load_wk,
        wk_maneuver=wk_maneuver,
        wk_step=wk_step,
        wk_flush=wk_flush,
        wk_finite=wk_finite,
    )
