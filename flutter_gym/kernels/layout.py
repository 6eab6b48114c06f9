"""Named layouts of the kernels' flat arrays: packed coefficients, env configuration,
episode bookkeeping and env statistics.

Every column has a module-level integer constant (``CFG_DT``, ``ST_REWARD``, ...) derived
from one tuple of names, so kernels and callers index by name.
"""

from __future__ import annotations

import numpy as np

from ..params import Coefficients, aero_pattern
from ..validation import InputError

__all__ = [
    "BLOCK",
    "ENV_BLOCK",
    "ENV_BOOK",
    "ENV_CFG",
    "ENV_STATS",
    "FLUSH_TINY",
    "STATUS_DIVERGED",
    "STATUS_OK",
    "coef_size",
    "pack",
]

#: Lanes integrated together by the batched kernels (one SIMD-friendly block).
BLOCK = 8
#: Panels per block of the env kernel (2 * ENV_BLOCK lanes with the shadow trajectories).
ENV_BLOCK = 16
#: A state whose components are all below this magnitude is set to zero every 64 RK4 steps.
FLUSH_TINY = 1e-100

#: Integer codes returned by the kernels in ``status``.
STATUS_OK = 0
STATUS_DIVERGED = 1


def coef_size(n: int) -> int:
    """Length of the packed coefficient vector for ``n`` modes (G, then p, d, v, cubic, s2,
    sensor, then four scalars)."""
    return n * n + 6 * n + 4


def pack(c: Coefficients) -> np.ndarray:
    """Pack :class:`~flutter_gym.params.Coefficients` into the kernels' flat layout
    ``G (N*N, row-major), p, d, v, cubic, s2, sensor (N each), delta, gamma, lam, kappa``.

    The generated step relies on the structure of Eq. 20-21 (``G = lam A + diag``, ``p_r`` and
    ``v_r`` zero for even r); coefficients without it raise ``ValueError``."""
    n = c.n_modes
    off = c.G - c.lam * aero_pattern(n)
    if np.any(off[~np.eye(n, dtype=bool)] != 0.0) or np.any(c.p[1::2] != 0.0) or np.any(c.v[1::2] != 0.0):
        raise InputError(
            "pack: coefficients must have G = lam A + diag and p_r = v_r = 0 for even r "
            "(the structure of Eq. 20-21 that the kernels are generated for)"
        )
    return np.concatenate(
        (c.G.ravel(), c.p, c.d, c.v, c.cubic, c.s2, c.sensor, [c.delta, c.gamma, c.lam, c.kappa])
    ).astype(np.float64)


# Offsets into the packed coefficients of n modes: vector v starts at n * n + V_OFF * n;
# the scalars sit at n * n + 6 * n + S_OFF.
P_OFF, D_OFF, V_OFF, CUBIC_OFF, S2_OFF, SENSOR_OFF = range(6)
DELTA_OFF, GAMMA_OFF, LAM_OFF, KAPPA_OFF = range(4)

#: Entries of the configuration vector ``cfg`` of ``env_step``.
ENV_CFG = (
    "dt",
    "substeps",
    "eps",
    "clip",
    "rec_every",
    "n_min",
    "n_max",
    "rate",
    "ag",
    "control_interval",
    "chaos_alpha",
    "required_turn",
    "w_deflection",
    "w_chaos",
    "w_effort",
    "w_turn",
    "w_termination",
    "structural_limit",
    "maneuver_steps",
    "episode_steps",
    "limit_steps",
)
(
    CFG_DT,
    CFG_SUBSTEPS,
    CFG_EPS,
    CFG_CLIP,
    CFG_REC_EVERY,
    CFG_N_MIN,
    CFG_N_MAX,
    CFG_RATE,
    CFG_AG,
    CFG_CONTROL_INTERVAL,
    CFG_CHAOS_ALPHA,
    CFG_REQUIRED_TURN,
    CFG_W_DEFLECTION,
    CFG_W_CHAOS,
    CFG_W_EFFORT,
    CFG_W_TURN,
    CFG_W_TERMINATION,
    CFG_STRUCTURAL_LIMIT,
    CFG_MANEUVER_STEPS,
    CFG_EPISODE_STEPS,
    CFG_LIMIT_STEPS,
) = range(len(ENV_CFG))

#: Per-lane episode state ``book`` (B, 4) of ``env_step`` (in/out).
ENV_BOOK = ("k", "impulse", "chaos", "ncmd_prev")
BOOK_K, BOOK_IMPULSE, BOOK_CHAOS, BOOK_NCMD_PREV = range(len(ENV_BOOK))

#: Columns of the ``stats`` output (B, 18) of ``env_step``.
ENV_STATS = (
    "w2_mean",
    "w_min",
    "w_max",
    "lyapunov_step",
    "impulse_step",
    "w_end",
    "done_steps",
    "reward",
    "r_deflection",
    "r_chaos",
    "r_effort",
    "r_turn",
    "r_termination",
    "terminated",
    "truncated",
    "reason",
    "progress",
    "ncmd",
)
(
    ST_W2_MEAN,
    ST_W_MIN,
    ST_W_MAX,
    ST_LYAPUNOV_STEP,
    ST_IMPULSE_STEP,
    ST_W_END,
    ST_DONE_STEPS,
    ST_REWARD,
    ST_R_DEFLECTION,
    ST_R_CHAOS,
    ST_R_EFFORT,
    ST_R_TURN,
    ST_R_TERMINATION,
    ST_TERMINATED,
    ST_TRUNCATED,
    ST_REASON,
    ST_PROGRESS,
    ST_NCMD,
) = range(len(ENV_STATS))
#: The reward terms' columns of ``stats`` (in the order of ``rewards.TERM_NAMES``).
ST_TERMS = slice(ST_R_DEFLECTION, ST_R_TERMINATION + 1)

#: Codes of the ``reason`` column: none, diverged, structural limit, truncated.
REASON_NONE, REASON_DIVERGED, REASON_STRUCTURAL, REASON_TRUNCATED = range(4)
