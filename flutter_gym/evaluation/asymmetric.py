"""Asymmetric actor-critic for the randomized task: the critics see the hidden flight
condition, the actor does not.

With ``context_in_obs=True`` the randomized env appends the context (3 numbers) to the
observation. ``HiddenContextSACPolicy`` builds SAC's actor on the observation *without*
those last components, and its critics on all of it: the privileged critic takes the
context's spread out of the value estimates during training (Pinto et al. 2018,
"Asymmetric actor critic for image-based robot learning"), while the policy that acts, in
training and at evaluation, sees only what a policy of the task may see. A hyperparameter
file names it ``policy: 'HiddenContextMlpPolicy'``; importing this module registers that
name with SAC (``flutter-gym train`` imports it when a file names it).
"""

from __future__ import annotations

from typing import Any

import torch as th
from gymnasium import spaces
from stable_baselines3 import SAC
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from stable_baselines3.sac.policies import Actor, SACPolicy

from ..envs.context import CONTEXT_FEATURES

__all__ = ["POLICY_ALIAS", "HiddenContextExtractor", "HiddenContextSACPolicy"]

#: The name a hyperparameter file gives the policy.
POLICY_ALIAS = "HiddenContextMlpPolicy"


class HiddenContextExtractor(BaseFeaturesExtractor):
    """The flat observation without its last ``n_hidden`` components."""

    def __init__(self, observation_space: spaces.Box, n_hidden: int = len(CONTEXT_FEATURES)) -> None:
        size = int(observation_space.shape[0]) - n_hidden
        if len(observation_space.shape) != 1 or size < 1:
            raise ValueError(f"HiddenContextExtractor: needs a flat observation longer than n_hidden={n_hidden}, "
                             f"got shape {observation_space.shape}")
        super().__init__(observation_space, features_dim=size)
        self.keep = size

    def forward(self, observations: th.Tensor) -> th.Tensor:
        return observations[:, : self.keep]


class HiddenContextSACPolicy(SACPolicy):
    """SAC's policy with an actor blind to the context (the observation's last components)."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        if kwargs.get("share_features_extractor"):
            raise ValueError("HiddenContextSACPolicy: share_features_extractor must be False")
        super().__init__(*args, **kwargs)

    def make_actor(self, features_extractor: BaseFeaturesExtractor | None = None) -> Actor:
        space = self.observation_space
        if not isinstance(space, spaces.Box):
            raise TypeError(f"HiddenContextSACPolicy: needs a Box observation space, got {space!r}")
        extractor = HiddenContextExtractor(space).to(self.device)
        return Actor(**self._update_features_extractor(self.actor_kwargs, extractor)).to(self.device)


SAC.policy_aliases[POLICY_ALIAS] = HiddenContextSACPolicy
