"""Reward terms of ``PanelFlutterPullUp-v0``.

The reward is one function, :func:`~flutter_gym.kernels.reward.reward_terms`, which the
compiled env step calls; its module docstring states the terms. They are returned in
``info["reward_terms"]`` (keys ``TERM_NAMES``) and sum exactly, in that order, to the reward.
"""

from __future__ import annotations

from ..kernels.reward import TERM_NAMES, reward_terms

__all__ = ["TERM_NAMES", "reward_terms"]
