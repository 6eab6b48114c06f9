"""Asymmetric actor-critic for the randomized task: the critics see the hidden flight
condition, the actor does not.

With ``context_in_obs=True`` the randomized env appends the context (3 numbers) to the
observation. ``HiddenContextSACPolicy`` builds SAC's actor on the observation *without*
those last components, and its critics on all of it: the privileged critic takes the
context's spread out of the value estimates during training (Pinto et al. 2018,
"Asymmetric actor critic for image-based robot learning"), while the policy that acts, in
training and at evaluation, sees only what a policy of the task may see. A hyperparameter
file names it ``policy: 'HiddenContextMlpPolicy'``; importing this module registers that
name with SAC (``flutter-gym train`` imports it when a file names it). With a frame-stacked
observation (``frame_stack: K``, SB3's ``VecFrameStack``: K frames side by side, each ending
in the context), ``policy_kwargs: "dict(frames=K)"`` hides the context of every frame.
"""

from __future__ import annotations

from typing import Any

import torch as th
from gymnasium import spaces
from stable_baselines3 import SAC
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from stable_baselines3.sac.policies import Actor, SACPolicy

from ..envs.context import CONTEXT_FEATURES
from ..validation import InputError, integer

__all__ = ["POLICY_ALIAS", "HiddenContextExtractor", "HiddenContextSACPolicy"]

#: The name a hyperparameter file gives the policy.
POLICY_ALIAS = "HiddenContextMlpPolicy"


class HiddenContextExtractor(BaseFeaturesExtractor):
    """The flat observation without the last ``n_hidden`` components of each of its ``frames``
    equal frames (the context that ``context_in_obs=True`` appends to every frame)."""

    def __init__(self, observation_space: spaces.Box, n_hidden: int = len(CONTEXT_FEATURES), frames: int = 1) -> None:
        frames = integer("HiddenContextExtractor: frames", frames, minimum=1)
        total = int(observation_space.shape[0]) if len(observation_space.shape) == 1 else 0
        width = total // frames
        if total < 1 or total % frames or width <= n_hidden:
            raise InputError(
                f"HiddenContextExtractor: needs a flat observation of {frames} equal frames, each longer "
                f"than n_hidden={n_hidden}, got shape {observation_space.shape}"
            )
        super().__init__(observation_space, features_dim=frames * (width - n_hidden))
        self.frames, self.width, self.keep = frames, width, width - n_hidden

    def forward(self, observations: th.Tensor) -> th.Tensor:
        framed = observations.reshape(observations.shape[0], self.frames, self.width)
        return framed[:, :, : self.keep].reshape(observations.shape[0], -1)


class HiddenContextSACPolicy(SACPolicy):
    """SAC's policy with an actor blind to the context (the last components of each frame)."""

    #: The actor never reads the appended context (``LearnedPolicy.observes``).
    hides_context = True

    def __init__(self, *args: Any, frames: int = 1, **kwargs: Any) -> None:
        if kwargs.get("share_features_extractor"):
            raise InputError("HiddenContextSACPolicy: share_features_extractor must be False")
        self.frames = frames
        super().__init__(*args, **kwargs)

    def make_actor(self, features_extractor: BaseFeaturesExtractor | None = None) -> Actor:
        space = self.observation_space
        if not isinstance(space, spaces.Box):
            raise TypeError(f"HiddenContextSACPolicy: needs a Box observation space, got {space!r}")
        extractor = HiddenContextExtractor(space, frames=self.frames).to(self.device)
        return Actor(**self._update_features_extractor(self.actor_kwargs, extractor)).to(self.device)

    def _get_constructor_parameters(self) -> dict[str, Any]:
        return super()._get_constructor_parameters() | {"frames": self.frames}


SAC.policy_aliases[POLICY_ALIAS] = HiddenContextSACPolicy
