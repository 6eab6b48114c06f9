"""Reward terms of ``PanelFlutterPullUp-v0``.

The reward is one function, :func:`~flutter_gym.kernels.reward.reward_terms`, which the
compiled env step calls and whose docstring is the reference (re-exported here)::

    reward = deflection + chaos + effort + turn + termination
    deflection  = -w_deflection * mean_{substeps} (w/h)^2         (fatigue proxy)
    chaos       = -w_chaos * max(lambda_hat, 0)                    (online FTLE, 1/tau)
    effort      = -w_effort * ((n_cmd_k - n_cmd_{k-1}) / (n_max - n_min))^2
    turn        = -w_turn * max(1 - J/J_req, 0)  at the end of the maneuver window
                  (or on termination inside it), else 0
    termination = -w_termination  when the episode terminates (structural limit,
                  divergence), else 0

The terms are returned in ``info["reward_terms"]`` (keys ``TERM_NAMES``) and sum exactly,
in this order, to the reward.
"""

from __future__ import annotations

from ..kernels.reward import TERM_NAMES, reward_terms

__all__ = ["TERM_NAMES", "reward_terms"]
