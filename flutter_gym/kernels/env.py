"""The environment step around the generated RK4 step.

``env_step`` advances B panels (sharing one set of coefficients and one episode
configuration) over one control interval and does the episode's bookkeeping: command from
the action, rate-limited load-factor ramp (evaluated at every RK4 stage), reductions over
the interval, the online Lyapunov estimate, the reward terms
(:func:`~flutter_gym.kernels.reward.reward_terms`), termination / truncation and the
observation. Each block of up to ``ENV_BLOCK`` panels is integrated as ``2 w`` lanes: the
``w`` panels and their *shadow* trajectories started at ``x + eps * y`` (``y`` a unit
vector) -- the two-trajectory (Benettin) estimate of the largest finite-time Lyapunov
exponent, with the very RK4 step of the core kernels, renormalised at the end of every
interval. The lane loop has a run-time trip count so LLVM vectorises it across lanes.
``env_step`` runs the blocks in sequence, ``env_step_parallel`` in a ``prange``; both run
the same block function, whose per-lane arithmetic does not depend on the lane's position:
the scalar environment (B = 1) and the vector environment agree bit for bit.
``env_step_lanes(_parallel)`` take one packed coefficient row per panel.

Arguments: coef (C,) packed coefficients (``(B, C)`` for the lanes variant); cfg the
configuration (``layout.ENV_CFG``); xs (B, NX) state and ys (B, NX) unit shadow direction,
in/out; nload (B,) load factor, in/out; act (B,) actions in [-1, 1]; book (B, 4) episode
state (``layout.ENV_BOOK``), in/out; M (K, NX) observation map; obs (B, K + 4) float32 out;
stats (B, 18) out (``layout.ENV_STATS``); wrec (B, R, 2) out: sensor w and w' after every
rec_every-th RK4 step (the first R of them).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from types import ModuleType, SimpleNamespace
from typing import Any

import numpy as np
from numba import njit, prange

from .layout import (
    BOOK_CHAOS,
    BOOK_IMPULSE,
    BOOK_K,
    BOOK_NCMD_PREV,
    CFG_AG,
    CFG_CLIP,
    CFG_CONTROL_INTERVAL,
    CFG_DT,
    CFG_EPISODE_STEPS,
    CFG_EPS,
    CFG_LIMIT_STEPS,
    CFG_MANEUVER_STEPS,
    CFG_N_MAX,
    CFG_N_MIN,
    CFG_RATE,
    CFG_REC_EVERY,
    CFG_REQUIRED_TURN,
    CFG_STRUCTURAL_LIMIT,
    CFG_SUBSTEPS,
    ENV_BLOCK,
    FLUSH_TINY,
    REASON_DIVERGED,
    REASON_NONE,
    REASON_STRUCTURAL,
    REASON_TRUNCATED,
    SENSOR_OFF,
    ST_DONE_STEPS,
    ST_IMPULSE_STEP,
    ST_LYAPUNOV_STEP,
    ST_NCMD,
    ST_PROGRESS,
    ST_R_CHAOS,
    ST_R_DEFLECTION,
    ST_R_EFFORT,
    ST_R_TERMINATION,
    ST_R_TURN,
    ST_REASON,
    ST_REWARD,
    ST_TERMINATED,
    ST_TRUNCATED,
    ST_W2_MEAN,
    ST_W_END,
    ST_W_MAX,
    ST_W_MIN,
)
from .reward import reward_terms

__all__ = ["make_env_kernels"]

TINY = FLUSH_TINY
#: Lane stride of a block's flat work array E.
ES = 2 * ENV_BLOCK


@njit(inline="always")
def ramp_end(n0, n1, rate, T):
    """Impulse int (n - 1) dt over [0, T] and the end value of the ramp from n0 towards n1
    at |dn/dt| = rate."""
    dn = n1 - n0
    if dn == 0.0:
        return (n0 - 1.0) * T, n0
    s = rate if dn > 0.0 else -rate
    tr = dn / s
    if tr >= T:
        return (n0 - 1.0) * T + 0.5 * s * T * T, n0 + s * T
    return (n0 - 1.0) * tr + 0.5 * s * tr * tr + (n1 - 1.0) * (T - tr), n1


@njit(inline="always")
def ramp_omega(n0, nc, s, tr, t, ag):
    """Omega, Omega' at time t of the ramp n = n0 + s t while t < tr, else nc."""
    if t < tr:
        return (n0 + s * t - 1.0) * ag, s * ag
    return (nc - 1.0) * ag, 0.0 * ag


def make_env_kernels(g: ModuleType, jit: Callable[..., Any]) -> SimpleNamespace:
    """``env_step``, ``env_step_parallel``, ``env_step_lanes`` and ``env_step_lanes_parallel``
    for the generated module ``g`` (N modes); ``jit`` compiles an entry point."""
    ns = {}
    for per_lane in (False, True):
        block = _make_block(g, per_lane)
        name = "env_step_lanes" if per_lane else "env_step"
        ns[name] = jit(_serial(block), name=name)
        ns[name + "_parallel"] = jit(_parallel(block), parallel=True, name=name + "_parallel")
    return SimpleNamespace(**ns)


def _serial(block: Any) -> Callable[..., None]:
    def env_step(coef, cfg, xs, ys, nload, act, book, M, obs, stats, wrec):
        """One control interval of B panels (see the module docstring), blocks in sequence."""
        block(coef, cfg, xs, ys, nload, act, book, M, obs, stats, wrec, 0, xs.shape[0])

    return env_step


def _parallel(block: Any) -> Callable[..., None]:
    def env_step_parallel(coef, cfg, xs, ys, nload, act, book, M, obs, stats, wrec):
        """env_step with the blocks in a prange (same results, bit for bit)."""
        nb = xs.shape[0]
        for blk in prange((nb + ENV_BLOCK - 1) // ENV_BLOCK):
            lo = blk * ENV_BLOCK
            block(coef, cfg, xs, ys, nload, act, book, M, obs, stats, wrec, lo, min(ENV_BLOCK, nb - lo))

    return env_step_parallel


def _make_block(g: ModuleType, per_lane: bool) -> Any:
    """The block function of env_step: shared coefficients, or one row per panel."""
    N = g.N
    NX = g.NX
    SENSOR = N * N + SENSOR_OFF * N
    # rows of E: state, ramp (n0, ncmd, slope, end time), reductions (sum w^2, min, max,
    # completed steps), w, then (lanes variant) the lane's step constants
    R_N0, R_NC, R_S, R_TR, R_SUM, R_MIN, R_MAX, R_DONE, R_W, R_C = range(NX, NX + 10)
    rows = R_C + (g.NCONST if per_lane else 0)
    consts, forcing, step, load_x, store_x = g.consts, g.forcing, g.step, g.load_x, g.store_x
    load_c, store_c = g.load_c, g.store_c

    if per_lane:

        @njit(inline="always")
        def block_row(coef, lo0):
            return coef[lo0]

        @njit(inline="always")
        def keep_lane_consts(E, q, coef, b, h):
            store_c(E, R_C, ES, q, consts(coef[b], h))

        @njit(inline="always")
        def lane_consts(E, ln, C0):
            return load_c(E, R_C, ES, ln)
    else:

        @njit(inline="always")
        def block_row(coef, lo0):
            return coef

        @njit(inline="always")
        def keep_lane_consts(E, q, coef, b, h):
            pass

        @njit(inline="always")
        def lane_consts(E, ln, C0):
            return C0

    @njit
    def env_block(coef, cfg, xs, ys, nload, act, book, M, obs, stats, wrec, lo0, nb):
        """Panels lo0..lo0+nb-1 of env_step in blocks of ENV_BLOCK; in a block of w panels,
        lanes 0..w-1 are the panels and w..2w-1 their shadows."""
        h = cfg[CFG_DT]
        nsteps = int(cfg[CFG_SUBSTEPS])
        eps = cfg[CFG_EPS]
        clip = cfg[CFG_CLIP]
        rec_every = int(cfg[CFG_REC_EVERY])
        n_min = cfg[CFG_N_MIN]
        span = cfg[CFG_N_MAX] - cfg[CFG_N_MIN]
        rate = cfg[CFG_RATE]
        ag = cfg[CFG_AG]
        man = cfg[CFG_MANEUVER_STEPS]
        ep = cfg[CFG_EPISODE_STEPS]
        lim = cfg[CFG_LIMIT_STEPS]
        T = nsteps * h
        kst = M.shape[0]
        row0 = block_row(coef, lo0)  # kappa and the sensor: shared by the block's lanes
        sensor = row0[SENSOR : SENSOR + N]
        C0 = consts(row0, h)
        E = np.zeros(rows * ES)  # one flat array, constant row stride: LLVM vectorises
        P = np.empty((2, ENV_BLOCK))  # n0, ncmd per panel
        for sub in range((nb + ENV_BLOCK - 1) // ENV_BLOCK):
            lo = lo0 + sub * ENV_BLOCK
            w = min(ENV_BLOCK, lo0 + nb - lo)
            nl = 2 * w
            for j in range(w):
                b = lo + j
                for i in range(NX):
                    E[i * ES + j] = xs[b, i]
                    E[i * ES + w + j] = xs[b, i] + eps * ys[b, i]
                P[0, j] = nload[b]
                if book[b, BOOK_K] < man:
                    P[1, j] = n_min + (act[b] + 1.0) * (0.5 * span)
                else:
                    P[1, j] = 1.0
                dn = P[1, j] - P[0, j]
                sr = 0.0 if dn == 0.0 else (rate if dn > 0.0 else -rate)
                for q in (j, w + j):  # every lane, shadows too
                    E[R_N0 * ES + q] = P[0, j]
                    E[R_NC * ES + q] = P[1, j]
                    E[R_S * ES + q] = sr
                    E[R_TR * ES + q] = -1.0 if dn == 0.0 else dn / sr
                    E[R_SUM * ES + q] = 0.0
                    E[R_MIN * ES + q] = np.inf
                    E[R_MAX * ES + q] = -np.inf
                    E[R_DONE * ES + q] = nsteps
                    keep_lane_consts(E, q, coef, b, h)
            for k in range(nsteps):
                t = k * h
                ta = t + 0.5 * h
                tb = (k + 1) * h
                for ln in range(nl):  # one vectorised loop: ramp, RK4 step, reductions
                    n0 = E[R_N0 * ES + ln]
                    nc = E[R_NC * ES + ln]
                    s = E[R_S * ES + ln]
                    tr = E[R_TR * ES + ln]
                    om0, omd0 = ramp_omega(n0, nc, s, tr, t, ag)
                    om1, omd1 = ramp_omega(n0, nc, s, tr, ta, ag)
                    om2, omd2 = ramp_omega(n0, nc, s, tr, tb, ag)
                    C = lane_consts(E, ln, C0)
                    y = step(load_x(E, 0, ES, ln), C, forcing(C, om0, omd0, om1, omd1, om2, omd2))
                    store_x(E, 0, ES, ln, y)
                    wn = 0.0
                    for r in range(N):
                        wn += sensor[r] * E[r * ES + ln]
                    E[R_W * ES + ln] = wn
                    E[R_SUM * ES + ln] += wn * wn
                    acc_lo = E[R_MIN * ES + ln]
                    E[R_MIN * ES + ln] = wn if wn < acc_lo else acc_lo
                    acc_hi = E[R_MAX * ES + ln]
                    E[R_MAX * ES + ln] = wn if wn > acc_hi else acc_hi
                    acc_n = E[R_DONE * ES + ln]
                    E[R_DONE * ES + ln] = k + 1.0 if (acc_n == nsteps and not (abs(wn) < 1e6)) else acc_n
                if (k + 1) % rec_every == 0:
                    kr = (k + 1) // rec_every - 1
                    if kr < wrec.shape[1]:
                        for j in range(w):
                            wd = 0.0
                            for r in range(N):
                                wd += sensor[r] * E[(N + r) * ES + j]
                            wrec[lo + j, kr, 0] = E[R_W * ES + j]
                            wrec[lo + j, kr, 1] = wd
            for j in range(w):
                _finish_panel(
                    lo + j,
                    j,
                    w,
                    E,
                    P,
                    xs,
                    ys,
                    nload,
                    book,
                    M,
                    obs,
                    stats,
                    cfg,
                    T,
                    nsteps,
                    rate,
                    eps,
                    n_min,
                    span,
                    man,
                    ep,
                    lim,
                    kst,
                    clip,
                    sensor,
                )

    @njit(inline="always")
    def _finish_panel(
        b,
        j,
        w,
        E,
        P,
        xs,
        ys,
        nload,
        book,
        M,
        obs,
        stats,
        cfg,
        T,
        nsteps,
        rate,
        eps,
        n_min,
        span,
        man,
        ep,
        lim,
        kst,
        clip,
        sensor,
    ):
        """End of the interval for panel b (lane j of a block of w): shadow renormalisation,
        state store, reward, flags, observation."""
        n1 = P[1, j]
        imp, nend = ramp_end(P[0, j], n1, rate, T)
        sep2 = 0.0
        for i in range(NX):
            dx = E[i * ES + w + j] - E[i * ES + j]
            sep2 += dx * dx
        dnorm = math.sqrt(sep2)
        if dnorm > 0.0 and math.isfinite(dnorm):
            for i in range(NX):
                ys[b, i] = (E[i * ES + w + j] - E[i * ES + j]) / dnorm
            lg = math.log(dnorm / eps)
        else:
            lg = 0.0
        # a non-finite end state is not stored: the panel keeps its last finite state;
        # a state with every |x| < TINY is stored as zero (no subnormals, as wk_flush)
        xfin = True
        xtiny = True
        for i in range(NX):
            if not math.isfinite(E[i * ES + j]):
                xfin = False
            if not abs(E[i * ES + j]) < TINY:
                xtiny = False
        if xtiny:
            for i in range(NX):
                E[i * ES + j] = 0.0
        wstart = 0.0
        for r in range(N):
            wstart += sensor[r] * xs[b, r]
        if xfin:
            for i in range(NX):
                xs[b, i] = E[i * ES + j]
        wend = 0.0
        for r in range(N):
            wend += sensor[r] * xs[b, r]
        nload[b] = nend
        kk = book[b, BOOK_K] + 1.0
        book[b, BOOK_K] = kk
        impulse = book[b, BOOK_IMPULSE] + imp
        book[b, BOOK_IMPULSE] = impulse
        lyap = lg / cfg[CFG_CONTROL_INTERVAL]
        progress = impulse / cfg[CFG_REQUIRED_TURN]
        w2 = E[R_SUM * ES + j] / nsteps
        wlo = E[R_MIN * ES + j]
        whi = E[R_MAX * ES + j]
        diverged = E[R_DONE * ES + j] < nsteps or not math.isfinite(w2) or not xfin
        structural = (not diverged) and max(-wlo, whi) > cfg[CFG_STRUCTURAL_LIMIT]
        r_defl, r_chaos, r_effort, r_turn, r_term, chaos = reward_terms(
            cfg, kk, diverged, structural, w2, lyap, book[b, BOOK_CHAOS], n1, book[b, BOOK_NCMD_PREV], progress
        )
        if diverged:
            # only finite numbers leave a diverged step: w_min / w_max / w_mean_square clipped
            # to the bound |w| <= 1e6, a non-finite Lyapunov growth reported as 0
            if not math.isfinite(lyap):
                lyap = 0.0
            w2 = w2 if w2 < 1e12 else 1e12
            wlo = wstart if not (wlo < wstart) else wlo
            wlo = -1e6 if wlo < -1e6 else (1e6 if wlo > 1e6 else wlo)
            whi = wstart if not (whi > wstart) else whi
            whi = 1e6 if whi > 1e6 else (-1e6 if whi < -1e6 else whi)
        book[b, BOOK_CHAOS] = chaos
        book[b, BOOK_NCMD_PREV] = n1
        term = diverged or structural
        trunc = (kk >= ep or kk >= lim) and not term
        st = stats[b]
        st[ST_W2_MEAN] = w2
        st[ST_W_MIN] = wlo
        st[ST_W_MAX] = whi
        st[ST_LYAPUNOV_STEP] = lyap
        st[ST_IMPULSE_STEP] = imp
        st[ST_W_END] = wend
        st[ST_DONE_STEPS] = E[R_DONE * ES + j]
        st[ST_REWARD] = r_defl + r_chaos + r_effort + r_turn + r_term
        st[ST_R_DEFLECTION] = r_defl
        st[ST_R_CHAOS] = r_chaos
        st[ST_R_EFFORT] = r_effort
        st[ST_R_TURN] = r_turn
        st[ST_R_TERMINATION] = r_term
        st[ST_TERMINATED] = 1.0 if term else 0.0
        st[ST_TRUNCATED] = 1.0 if trunc else 0.0
        reason = (
            REASON_DIVERGED
            if diverged
            else (REASON_STRUCTURAL if structural else (REASON_TRUNCATED if trunc else REASON_NONE))
        )
        st[ST_REASON] = float(reason)
        st[ST_PROGRESS] = progress
        st[ST_NCMD] = n1
        for q in range(kst):  # of the stored (last finite) state, clipped
            acc = 0.0
            for i in range(NX):
                acc += M[q, i] * xs[b, i]
            if acc > clip:
                acc = clip
            elif acc < -clip:
                acc = -clip
            elif acc != acc:  # inf - inf of a huge finite state: keep the previous
                acc = obs[b, q]
            obs[b, q] = acc
        obs[b, kst] = 2.0 * (nend - n_min) / span - 1.0
        obs[b, kst + 1] = min(max(progress, -1.0), 2.0)
        obs[b, kst + 2] = max(man - kk, 0.0) / man
        obs[b, kst + 3] = (ep - kk) / ep

    return env_block
