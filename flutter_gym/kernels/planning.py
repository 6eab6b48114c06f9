"""Open-loop rollouts of many command sequences at once: the planners' kernel.

``plan_rollout`` flies B panels, each with its own packed coefficients (a flight condition
per lane: plans x ensemble members x episodes in one batch), over H control intervals. In
interval j lane b commands ``cmds[b // per, j]`` (``per`` consecutive lanes, e.g. the
ensemble members of one plan, share a row of commands); the load factor ramps towards it at the g-onset
limit exactly as in :func:`flutter_gym.kernels.env.env_step` (Omega evaluated at every RK4
stage by the same ``ramp_omega``), with the generated RK4 step of the core kernels. No shadow
trajectory, no reward: per interval it writes the envelope ``max |w|`` at the sensor over
the interval's RK4 steps, the load factor and turn impulse at its end (skipped when
``nend`` / ``imp`` have no columns), and ``M @ x`` at its end (the observation map; pass
``M`` with zero rows to skip). ``x`` and ``n`` are updated in
place to the end of the last interval. A lane whose ``|w|`` exceeds 1e6 or turns non-finite
stops there (its later envelopes are ``inf``).

Lanes run in blocks of ``PLAN_BLOCK`` through one flat work array (a run-time trip count
over lanes, which LLVM vectorises); ``plan_rollout_parallel`` runs the blocks in a prange.
Both give the same numbers bit for bit.

Arguments: coefs (B, C); h the RK4 step; substeps per interval; rate the g-onset limit
(dn/dtau); ag (a g / v0^2); x (B, NX) in/out; n (B,) in/out; cmds (B / per, H) commanded
load factors; per; wmax (B, H), nend (B, H or 0), imp (B, H or 0) out; obs (B, H, K) out;
M (K, NX).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from types import ModuleType, SimpleNamespace
from typing import Any

import numpy as np
from numba import njit, prange

from .env import ramp_end, ramp_omega
from .layout import SENSOR_OFF

__all__ = ["PLAN_BLOCK", "make_planning_kernels", "rollout_buffers"]

#: Lanes integrated together in one work array.
PLAN_BLOCK = 32


def make_planning_kernels(g: ModuleType, jit: Callable[..., Any]) -> SimpleNamespace:
    """``plan_rollout`` and ``plan_rollout_parallel`` for the generated module ``g``."""
    block = _make_block(g)

    def plan_rollout(coefs, h, substeps, rate, ag, x, n, cmds, per, wmax, nend, imp, obs, M):
        """H intervals of B lanes (module docstring), blocks in sequence."""
        nb = x.shape[0]
        for blk in range((nb + PLAN_BLOCK - 1) // PLAN_BLOCK):
            lo = blk * PLAN_BLOCK
            block(coefs, h, substeps, rate, ag, x, n, cmds, per, wmax, nend, imp, obs, M, lo, min(PLAN_BLOCK, nb - lo))

    def plan_rollout_parallel(coefs, h, substeps, rate, ag, x, n, cmds, per, wmax, nend, imp, obs, M):
        """plan_rollout with the blocks in a prange (same results, bit for bit)."""
        nb = x.shape[0]
        for blk in prange((nb + PLAN_BLOCK - 1) // PLAN_BLOCK):
            lo = blk * PLAN_BLOCK
            block(coefs, h, substeps, rate, ag, x, n, cmds, per, wmax, nend, imp, obs, M, lo, min(PLAN_BLOCK, nb - lo))

    return SimpleNamespace(
        plan_rollout=jit(plan_rollout, name="plan_rollout"),
        plan_rollout_parallel=jit(plan_rollout_parallel, parallel=True, name="plan_rollout_parallel"),
    )


def _make_block(g: ModuleType) -> Any:
    N = g.N
    NX = g.NX
    SENSOR = N * N + SENSOR_OFF * N
    ES = PLAN_BLOCK
    # rows of E: state, ramp (n0, ncmd, slope, end time), envelope, alive, then the lane's constants
    R_N0, R_NC, R_S, R_TR, R_MAX, R_OK, R_C = range(NX, NX + 7)
    rows = R_C + g.NCONST
    consts, forcing, step, load_x, store_x, load_c, store_c = (
        g.consts,
        g.forcing,
        g.step,
        g.load_x,
        g.store_x,
        g.load_c,
        g.store_c,
    )

    @njit
    def plan_block(coefs, h, substeps, rate, ag, x, n, cmds, per, wmax, nend, imp, obs, M, lo, w):
        """Lanes lo..lo+w-1 of plan_rollout."""
        H = wmax.shape[1]
        K = M.shape[0]
        keep_n = nend.shape[1] > 0
        T = substeps * h
        sensor = coefs[lo, SENSOR : SENSOR + N]  # the panel (sensor point) is shared by all lanes
        E = np.zeros(rows * ES)
        for j in range(w):
            b = lo + j
            for i in range(NX):
                E[i * ES + j] = x[b, i]
            E[R_OK * ES + j] = 1.0
            store_c(E, R_C, ES, j, consts(coefs[b], h))
        for step_j in range(H):
            for j in range(w):
                b = lo + j
                n0 = n[b]
                nc = cmds[b // per, step_j]
                dn = nc - n0
                sr = 0.0 if dn == 0.0 else (rate if dn > 0.0 else -rate)
                E[R_N0 * ES + j] = n0
                E[R_NC * ES + j] = nc
                E[R_S * ES + j] = sr
                E[R_TR * ES + j] = -1.0 if dn == 0.0 else dn / sr
                E[R_MAX * ES + j] = 0.0
            for k in range(substeps):
                t = k * h
                ta = t + 0.5 * h
                tb = (k + 1) * h
                for ln in range(w):  # one vectorised loop: ramp, RK4 step, envelope
                    n0 = E[R_N0 * ES + ln]
                    nc = E[R_NC * ES + ln]
                    s = E[R_S * ES + ln]
                    tr = E[R_TR * ES + ln]
                    om0, omd0 = ramp_omega(n0, nc, s, tr, t, ag)
                    om1, omd1 = ramp_omega(n0, nc, s, tr, ta, ag)
                    om2, omd2 = ramp_omega(n0, nc, s, tr, tb, ag)
                    C = load_c(E, R_C, ES, ln)
                    y = step(load_x(E, 0, ES, ln), C, forcing(C, om0, omd0, om1, omd1, om2, omd2))
                    store_x(E, 0, ES, ln, y)
                    wn = 0.0
                    for r in range(N):
                        wn += sensor[r] * E[r * ES + ln]
                    aw = abs(wn)
                    acc = E[R_MAX * ES + ln]
                    E[R_MAX * ES + ln] = aw if aw > acc else acc
                    E[R_OK * ES + ln] = E[R_OK * ES + ln] if aw < 1e6 else 0.0
            for j in range(w):
                b = lo + j
                di, ne = ramp_end(n[b], cmds[b // per, step_j], rate, T)
                n[b] = ne
                if keep_n:
                    nend[b, step_j] = ne
                    imp[b, step_j] = di
                ok = E[R_OK * ES + j] > 0.5
                wmax[b, step_j] = E[R_MAX * ES + j] if ok else math.inf
                if not ok:  # a diverged lane restarts from zero each interval: finite, flagged
                    for i in range(NX):
                        E[i * ES + j] = 0.0
                for q in range(K):
                    acc = 0.0
                    for i in range(NX):
                        acc += M[q, i] * E[i * ES + j]
                    obs[b, step_j, q] = acc
        for j in range(w):
            b = lo + j
            ok = E[R_OK * ES + j] > 0.5
            for i in range(NX):
                x[b, i] = E[i * ES + j] if ok else math.nan

    return plan_block


def rollout_buffers(num: int, horizon: int, k_obs: int, loads: bool = True) -> tuple[np.ndarray, ...]:
    """Output arrays (wmax, nend, imp, obs) of plan_rollout for ``num`` lanes (``loads``
    False: no load factor and impulse records)."""
    cols = horizon if loads else 0
    return (np.zeros((num, horizon)), np.zeros((num, cols)), np.zeros((num, cols)), np.zeros((num, horizon, k_obs)))
