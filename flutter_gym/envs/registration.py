"""Registration of ``PanelFlutterPullUp-v0`` and ``PanelFlutterPullUpRandomized-v0`` with Gymnasium
(called by ``import flutter_gym``)."""

from __future__ import annotations

import gymnasium

__all__ = ["ENV_ID", "RANDOMIZED_ENV_ID", "register_envs"]

ENV_ID = "PanelFlutterPullUp-v0"
RANDOMIZED_ENV_ID = "PanelFlutterPullUpRandomized-v0"


def register_envs() -> None:
    """Register the environments (idempotent).

    No ``max_episode_steps`` is registered: the envs end their episodes themselves at the
    end of their windows (``truncated``, ``info["reason"] == "time_limit"``), whatever they
    are, so ``gym.make`` adds no ``TimeLimit`` unless asked. ``gym.make(...,
    max_episode_steps=k)`` adds gymnasium's ``TimeLimit``: k up to the episode length ends
    episodes earlier, a larger k changes nothing (gymnasium gives an env no way to see that
    limit). The envs' own ``max_episode_steps`` argument (``gym.make_vec``, the env classes)
    is checked: beyond the episode length it is a ``ValueError``.
    """
    if ENV_ID not in gymnasium.registry:
        gymnasium.register(
            ENV_ID,
            entry_point="flutter_gym.envs.panel_env:PanelFlutterPullUpEnv",
            vector_entry_point="flutter_gym.envs.vector_env:PanelFlutterPullUpVectorEnv",
        )
    if RANDOMIZED_ENV_ID not in gymnasium.registry:
        gymnasium.register(
            RANDOMIZED_ENV_ID,
            entry_point="flutter_gym.envs.randomized:PanelFlutterPullUpRandomizedEnv",
            vector_entry_point="flutter_gym.envs.randomized:PanelFlutterPullUpRandomizedVectorEnv",
        )
