"""Reward terms of ``PanelFlutterPullUp-v0`` (one place; scalar and batched forms).

Per control step ``k`` (interval of length ``T``)::

    reward = deflection + chaos + effort + turn + termination
    deflection  = -w_deflection * mean_{substeps} (w/h)^2         (fatigue proxy)
    chaos       = -w_chaos * max(lambda_hat, 0)                    (online FTLE, 1/tau)
    effort      = -w_effort * ((n_cmd_k - n_cmd_{k-1}) / (n_max - n_min))^2
    turn        = -w_turn * max(1 - J/J_req, 0)  at the end of the maneuver window
                  (or on termination inside it), else 0
    termination = -w_termination  when the episode terminates (structural limit,
                  divergence), else 0

``lambda_hat`` is an exponential moving average (time constant ``chaos_window``) of the
per-interval log growth of the shadow-trajectory separation divided by ``T``; ``J`` is the
achieved impulse ``int (n - 1) dtau``. The terms are returned in ``info["reward_terms"]``
and sum exactly (in this order) to the reward.
"""

from __future__ import annotations

__all__ = ["TERM_NAMES", "effort_term", "turn_term"]

#: Keys of ``info["reward_terms"]``, in summation order.
TERM_NAMES = ("deflection", "chaos", "effort", "turn", "termination")


def effort_term(w_effort: float, ncmd: float, ncmd_prev: float, span: float) -> float:
    """``-w_effort * ((ncmd - ncmd_prev)/span)^2`` (written as a product, like the batch)."""
    d = (ncmd - ncmd_prev) / span
    return -w_effort * (d * d)


def turn_term(w_turn: float, progress: float) -> float:
    """``-w_turn * max(1 - progress, 0)``."""
    return -w_turn * max(1.0 - progress, 0.0)
