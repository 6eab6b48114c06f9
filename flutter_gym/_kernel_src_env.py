"""Kernel source of the environments, appended to the generated kernel module by
:mod:`flutter_gym.kernels` and formatted with the same fields as its core template
({N}, {STEP_LANE}, ...; literal braces doubled). Names available: N, NX, BLOCK, SENSOR,
math, np, njit, prange, maneuver, _acc, _jac_vec, rhs, and the analysis kernels.

``env_step`` advances B panels (sharing one set of coefficients and one episode
configuration) over one control interval and does the episode's bookkeeping: command from
the action, rate-limited load-factor ramp (evaluated at every RK4 stage), reductions over
the interval, the online Lyapunov estimate, the reward terms, termination / truncation and
the observation. Each block of up to ``ENV_BLOCK`` panels is integrated as ``2 w`` lanes:
the ``w`` panels and their *shadow* trajectories started at ``x + eps * y`` (``y`` a unit
vector) -- the two-trajectory (Benettin) estimate of the largest finite-time Lyapunov
exponent, with the very RK4 step of the core kernels (``{{STEP_LANE}}``), renormalised at
the end of every interval. The lane loop has a run-time trip count so LLVM vectorises it
across lanes (a constant trip count gets fully unrolled into scalar code instead).
``env_step`` runs the blocks in sequence, ``env_step_parallel`` in a ``prange``; both call
the same compiled ``_env_block``, whose per-lane arithmetic does not depend on the lane's
position: the scalar environment (B = 1) and the vector environment agree bit for bit.
"""

#: Entries of the configuration vector ``cfg`` of ``env_step``.
ENV_CFG = (
    "dt", "substeps", "eps", "clip", "rec_every", "n_min", "n_max", "rate", "ag",
    "control_interval", "chaos_alpha", "required_turn", "w_deflection", "w_chaos", "w_effort",
    "w_turn", "w_termination", "structural_limit", "maneuver_steps", "episode_steps", "limit_steps",
)
#: Per-lane episode state ``book`` (B, 4) of ``env_step`` (in/out).
ENV_BOOK = ("k", "impulse", "chaos", "ncmd_prev")
#: Columns of the ``stats`` output (B, 18) of ``env_step``.
ENV_STATS = (
    "w2_mean", "w_min", "w_max", "lyapunov_step", "impulse_step", "w_end", "done_steps",
    "reward", "r_deflection", "r_chaos", "r_effort", "r_turn", "r_termination",
    "terminated", "truncated", "reason", "progress", "ncmd",
)
#: Panels per block of the env kernel (2 * ENV_BLOCK lanes with the shadows).
ENV_BLOCK = 16

HEADER = '''
ENV_BLOCK = 16
ES = 2 * ENV_BLOCK  # lane stride of the block's flat work array E (rows: NX state, 4 ramp, 4 reductions, w[, coefficients])


@njit(cache=True, inline="always")
def _ramp(n0, ncmd, rate, t):
    """Load factor and its rate at local time t of a ramp from n0 towards ncmd at |dn/dt| = rate."""
    dn = ncmd - n0
    if dn == 0.0:
        return n0, 0.0
    s = rate if dn > 0.0 else -rate
    tr = dn / s
    if t < tr:
        return n0 + s * t, s
    return ncmd, 0.0
'''

#: ``_env_block`` (shared coefficients) and ``_env_block_lanes`` (one coefficient row per
#: panel) are this text formatted twice; the fields that differ are {BLOCK_NAME},
#: {LOAD_SHARED}, {STORE_LANE_COEF}, {LOAD_LANE_COEF}, {E_ROWS} and the sensor rows {CS_*}.
BLOCK = '''
@njit(cache=True)
def {BLOCK_NAME}(coef, cfg, xs, ys, nload, act, book, M, obs, stats, wrec, lo0, nb):
    """Panels lo0..lo0+nb-1 of env_step in blocks of ENV_BLOCK; in a block of w panels,
    lanes 0..w-1 are the panels and w..2w-1 their shadows."""
{LOAD_SHARED}
    h = cfg[0]
    nsteps = int(cfg[1])
    eps = cfg[2]
    clip = cfg[3]
    rec_every = int(cfg[4])
    n_min = cfg[5]
    span = cfg[6] - cfg[5]
    rate = cfg[7]
    ag = cfg[8]
    man = cfg[18]
    ep = cfg[19]
    lim = cfg[20]
    T = nsteps * h
    kst = M.shape[0]
    E = np.zeros(({E_ROWS}) * ES)  # one flat array, constant row stride: LLVM vectorises
    P = np.empty((2, ENV_BLOCK))  # n0, ncmd per panel
    for sub in range((nb + ENV_BLOCK - 1) // ENV_BLOCK):
        lo = lo0 + sub * ENV_BLOCK
        w = min(ENV_BLOCK, lo0 + nb - lo)
        nl = 2 * w
        for j in range(w):
            b = lo + j
            for i in range(NX):
                E[(i) * ES + j] = xs[b, i]
                E[(i) * ES + w + j] = xs[b, i] + eps * ys[b, i]
            P[0, j] = nload[b]
            if book[b, 0] < man:
                P[1, j] = n_min + (act[b] + 1.0) * (0.5 * span)
            else:
                P[1, j] = 1.0
            # the ramp of _ramp as (n0, ncmd, s, tr): n = n0 + s t while t < tr, else ncmd
            dn = P[1, j] - P[0, j]
            sr = 0.0 if dn == 0.0 else (rate if dn > 0.0 else -rate)
            for q in (j, w + j):  # every lane, shadows too
                E[(NX + 0) * ES + q] = P[0, j]
                E[(NX + 1) * ES + q] = P[1, j]
                E[(NX + 2) * ES + q] = sr
                E[(NX + 3) * ES + q] = -1.0 if dn == 0.0 else dn / sr
                E[(NX + 4) * ES + q] = 0.0  # reductions: sum w^2, w min, w max, completed steps
                E[(NX + 5) * ES + q] = np.inf
                E[(NX + 6) * ES + q] = -np.inf
                E[(NX + 7) * ES + q] = nsteps
{STORE_LANE_COEF}
        for step in range(nsteps):
            t = step * h
            ta = t + 0.5 * h
            tb = (step + 1) * h
            for l in range(nl):  # one vectorised loop: ramp, RK4 step, reductions
{X_FROM_E}
                ramp_n0 = E[(NX + 0) * ES + l]
                ramp_nc = E[(NX + 1) * ES + l]
                ramp_s = E[(NX + 2) * ES + l]
                ramp_tr = E[(NX + 3) * ES + l]
                om0 = ((ramp_n0 + ramp_s * t if t < ramp_tr else ramp_nc) - 1.0) * ag
                omd0 = (ramp_s if t < ramp_tr else 0.0) * ag
                om1 = ((ramp_n0 + ramp_s * ta if ta < ramp_tr else ramp_nc) - 1.0) * ag
                omd1 = (ramp_s if ta < ramp_tr else 0.0) * ag
                om2 = ((ramp_n0 + ramp_s * tb if tb < ramp_tr else ramp_nc) - 1.0) * ag
                omd2 = (ramp_s if tb < ramp_tr else 0.0) * ag
{LOAD_LANE_COEF}
{STEP_LANE}
{E_FROM_Y}
                wn = 0.0
                for r in range(N):
                    wn += {CS_LANE} * E[(r) * ES + l]
                E[(NX + 8) * ES + l] = wn
                E[(NX + 4) * ES + l] += wn * wn
                acc_lo = E[(NX + 5) * ES + l]
                E[(NX + 5) * ES + l] = wn if wn < acc_lo else acc_lo
                acc_hi = E[(NX + 6) * ES + l]
                E[(NX + 6) * ES + l] = wn if wn > acc_hi else acc_hi
                acc_n = E[(NX + 7) * ES + l]
                E[(NX + 7) * ES + l] = step + 1.0 if (acc_n == nsteps and not (abs(wn) < 1e6)) else acc_n
            if (step + 1) % rec_every == 0:
                k = (step + 1) // rec_every - 1
                if k < wrec.shape[1]:
                    for j in range(w):
                        wd = 0.0
                        for r in range(N):
                            wd += {CS_J} * E[(N + r) * ES + j]
                        wrec[lo + j, k, 0] = E[(NX + 8) * ES + j]
                        wrec[lo + j, k, 1] = wd
        for j in range(w):
            b = lo + j
            n0 = P[0, j]
            n1 = P[1, j]
            dn = n1 - n0
            if dn == 0.0:
                imp = (n0 - 1.0) * T
                nend = n0
            else:
                s = rate if dn > 0.0 else -rate
                tr = dn / s
                if tr >= T:
                    imp = (n0 - 1.0) * T + 0.5 * s * T * T
                    nend = n0 + s * T
                else:
                    imp = (n0 - 1.0) * tr + 0.5 * s * tr * tr + (n1 - 1.0) * (T - tr)
                    nend = n1
            # (no names of the coefficient locals here: d2 would be the d_3 coefficient)
            sep2 = 0.0
            for i in range(NX):
                dx = E[(i) * ES + w + j] - E[(i) * ES + j]
                sep2 += dx * dx
            dnorm = math.sqrt(sep2)
            if dnorm > 0.0 and math.isfinite(dnorm):
                for i in range(NX):
                    ys[b, i] = (E[(i) * ES + w + j] - E[(i) * ES + j]) / dnorm
                lg = math.log(dnorm / eps)
            else:
                lg = 0.0
            # a non-finite end state is not stored: the panel keeps its last finite state;
            # a state with every |x| < TINY is stored as zero (no subnormals, as wk_flush)
            xfin = True
            xtiny = True
            for i in range(NX):
                if not math.isfinite(E[(i) * ES + j]):
                    xfin = False
                if not abs(E[(i) * ES + j]) < TINY:
                    xtiny = False
            if xtiny:
                for i in range(NX):
                    E[(i) * ES + j] = 0.0
            wstart = 0.0
            for r in range(N):
                wstart += {CS_J} * xs[b, r]
            if xfin:
                for i in range(NX):
                    xs[b, i] = E[(i) * ES + j]
            wend = 0.0
            for r in range(N):
                wend += {CS_J} * xs[b, r]
            nload[b] = nend
            # ---- episode bookkeeping (rewards.py documents the terms) ----
            kk = book[b, 0] + 1.0
            book[b, 0] = kk
            impulse = book[b, 1] + imp
            book[b, 1] = impulse
            lyap = lg / cfg[9]
            progress = impulse / cfg[11]
            w2 = E[(NX + 4) * ES + j] / nsteps
            wlo = E[(NX + 5) * ES + j]
            whi = E[(NX + 6) * ES + j]
            diverged = E[(NX + 7) * ES + j] < nsteps or not math.isfinite(w2) or not xfin
            structural = (not diverged) and max(-wlo, whi) > cfg[17]
            if diverged:
                # only finite numbers leave a diverged step: the interval's deflection and
                # Lyapunov growth are not defined, so they add nothing (chaos keeps its
                # estimate); w_min / w_max / w_mean_square clipped to the bound |w| <= 1e6
                r0 = 0.0
                chaos = book[b, 2]
                if not math.isfinite(lyap):
                    lyap = 0.0
                w2 = w2 if w2 < 1e12 else 1e12
                wlo = wstart if not (wlo < wstart) else wlo
                wlo = -1e6 if wlo < -1e6 else (1e6 if wlo > 1e6 else wlo)
                whi = wstart if not (whi > wstart) else whi
                whi = 1e6 if whi > 1e6 else (-1e6 if whi < -1e6 else whi)
            else:
                r0 = -cfg[12] * w2
                chaos = book[b, 2] + cfg[10] * (lyap - book[b, 2])
            book[b, 2] = chaos
            r1 = -cfg[13] * max(chaos, 0.0)
            dc = (n1 - book[b, 3]) / span
            r2 = -cfg[14] * (dc * dc)
            book[b, 3] = n1
            term = diverged or structural
            if kk == man or (term and kk < man):
                r3 = -cfg[15] * max(1.0 - progress, 0.0)
            else:
                r3 = 0.0
            r4 = -cfg[16] if term else 0.0
            trunc = (kk >= ep or kk >= lim) and not term
            stats[b, 0] = w2
            stats[b, 1] = wlo
            stats[b, 2] = whi
            stats[b, 3] = lyap
            stats[b, 4] = imp
            stats[b, 5] = wend
            stats[b, 6] = E[(NX + 7) * ES + j]
            stats[b, 7] = r0 + r1 + r2 + r3 + r4
            stats[b, 8] = r0
            stats[b, 9] = r1
            stats[b, 10] = r2
            stats[b, 11] = r3
            stats[b, 12] = r4
            stats[b, 13] = 1.0 if term else 0.0
            stats[b, 14] = 1.0 if trunc else 0.0
            stats[b, 15] = 1.0 if diverged else (2.0 if structural else (3.0 if trunc else 0.0))
            stats[b, 16] = progress
            stats[b, 17] = n1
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
'''

#: ``env_step`` / ``env_step_parallel`` over ``{BLOCK_NAME}``, formatted once per block
#: (``{STEP_NAME}`` "env_step" or "env_step_lanes"; ``{STEP_DOC}`` the serial docstring).
WRAPPERS = '''
@njit(cache=True)
def {STEP_NAME}(coef, cfg, xs, ys, nload, act, book, M, obs, stats, wrec):
    """{STEP_DOC}"""
    {BLOCK_NAME}(coef, cfg, xs, ys, nload, act, book, M, obs, stats, wrec, 0, xs.shape[0])


@njit(cache=True, parallel=True)
def {STEP_NAME}_parallel(coef, cfg, xs, ys, nload, act, book, M, obs, stats, wrec):
    """{STEP_NAME} with the blocks in a prange (same results, bit for bit)."""
    nb = xs.shape[0]
    for blk in prange((nb + ENV_BLOCK - 1) // ENV_BLOCK):
        lo = blk * ENV_BLOCK
        {BLOCK_NAME}(coef, cfg, xs, ys, nload, act, book, M, obs, stats, wrec, lo, min(ENV_BLOCK, nb - lo))
'''

#: Docstrings of the two serial entry points.
STEP_DOCS = {
    "env_step": """One control interval of B panels sharing the packed coefficients coef (C,) and the
    configuration cfg (ENV_CFG). xs (B, NX) state and ys (B, NX) unit shadow direction,
    in/out; nload (B,) load factor, in/out; act (B,) actions in [-1, 1]; book (B, 4)
    episode state (ENV_BOOK), in/out; M (K, NX) observation map; obs (B, K + 4) float32 out;
    stats (B, 18) out (ENV_STATS); wrec (B, R, 2) out: sensor w and w' after every
    rec_every-th RK4 step (the first R of them).
    """,
    "env_step_lanes": """env_step with one packed coefficient row per panel, coef (B, C): lanes may fly
    different flight conditions (lam, Rx, P, ...). With equal rows it equals env_step bit
    for bit.""",
}
