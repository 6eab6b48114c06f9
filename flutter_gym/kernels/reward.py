"""The reward of ``PanelFlutterPullUp-v0``, one function for the kernel and the docs.

Per control step ``k`` (interval of length ``T``)::

    reward = deflection + chaos + effort + turn + termination
    deflection  = -w_deflection * mean_{substeps} (w/h)^2         (fatigue proxy)
    chaos       = -w_chaos * max(lambda_hat, 0)                    (online FTLE, 1/tau)
    effort      = -w_effort * ((n_cmd_k - n_cmd_{k-1}) / (n_max - n_min))^2
    turn        = -w_turn * max(1 - J/J_req, 0)  at the end of the maneuver window
                  (or on termination inside it), else 0
    termination = -w_termination  when the episode terminates (structural limit,
                  divergence), else 0

``lambda_hat`` is an exponential moving average (weight ``chaos_alpha`` per step) of the
per-interval log growth of the shadow-trajectory separation divided by ``T``; ``J`` is the
achieved impulse ``int (n - 1) dtau``. A diverged interval adds no deflection and keeps the
previous ``lambda_hat``. The terms sum exactly, in this order, to the reward.
"""

from __future__ import annotations

from numba import njit

from .layout import (
    CFG_CHAOS_ALPHA,
    CFG_MANEUVER_STEPS,
    CFG_N_MAX,
    CFG_N_MIN,
    CFG_W_CHAOS,
    CFG_W_DEFLECTION,
    CFG_W_EFFORT,
    CFG_W_TERMINATION,
    CFG_W_TURN,
)

__all__ = ["TERM_NAMES", "reward_terms"]

#: Names of the reward terms, in summation order (``info["reward_terms"]``).
TERM_NAMES = ("deflection", "chaos", "effort", "turn", "termination")


@njit(inline="always")
def reward_terms(cfg, k, diverged, structural, w2_mean, lyapunov, chaos_prev, ncmd, ncmd_prev, progress):
    """Reward terms of control step ``k`` (1, 2, ...) and the new chaos estimate.

    ``cfg`` is the env configuration vector (``layout.ENV_CFG``); ``w2_mean`` the interval's
    mean of (w/h)^2, ``lyapunov`` its log growth rate of the shadow separation, ``ncmd`` and
    ``ncmd_prev`` this and the previous load-factor command, ``progress`` = J / J_req.
    Returns ``(deflection, chaos, effort, turn, termination, chaos_estimate)``.
    """
    if diverged:
        deflection = 0.0
        chaos_estimate = chaos_prev
    else:
        deflection = -cfg[CFG_W_DEFLECTION] * w2_mean
        chaos_estimate = chaos_prev + cfg[CFG_CHAOS_ALPHA] * (lyapunov - chaos_prev)
    chaos = -cfg[CFG_W_CHAOS] * max(chaos_estimate, 0.0)
    d = (ncmd - ncmd_prev) / (cfg[CFG_N_MAX] - cfg[CFG_N_MIN])
    effort = -cfg[CFG_W_EFFORT] * (d * d)
    terminated = diverged or structural
    window = cfg[CFG_MANEUVER_STEPS]
    if k == window or (terminated and k < window):
        turn = -cfg[CFG_W_TURN] * max(1.0 - progress, 0.0)
    else:
        turn = 0.0
    termination = -cfg[CFG_W_TERMINATION] if terminated else 0.0
    return deflection, chaos, effort, turn, termination, chaos_estimate
