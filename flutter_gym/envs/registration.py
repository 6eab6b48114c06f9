"""Registration of ``PanelFlutterPullUp-v0`` and ``PanelFlutterPullUpRandomized-v1`` (``-v0``: its
earlier context box) with Gymnasium (called by ``import flutter_gym``)."""

from __future__ import annotations

from typing import Any

import gymnasium

from ..validation import InputError

__all__ = ["ENV_ID", "LANDING_ENV_ID", "RANDOMIZED_ENV_ID", "RANDOMIZED_V0_ID", "register_envs", "task_kwargs"]

ENV_ID = "PanelFlutterPullUp-v0"
RANDOMIZED_ENV_ID = "PanelFlutterPullUpRandomized-v1"
#: The randomized task with its first context box (the results of flutter_gym 0.1).
RANDOMIZED_V0_ID = "PanelFlutterPullUpRandomized-v0"
RANDOMIZED_V0_KWARGS = {"lam_range": [140.0, 230.0], "rx_over_pi2_range": [-4.5, -1.5], "pressure_range": [0.0, 10.0]}
LANDING_ENV_ID = "PanelFlutterPullUpLanding-v0"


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
    if LANDING_ENV_ID not in gymnasium.registry:
        gymnasium.register(
            LANDING_ENV_ID,
            entry_point="flutter_gym.envs.landing:PanelFlutterPullUpLandingEnv",
            vector_entry_point="flutter_gym.envs.landing:PanelFlutterPullUpLandingVectorEnv",
        )
    if RANDOMIZED_V0_ID not in gymnasium.registry:
        gymnasium.register(
            RANDOMIZED_V0_ID,
            entry_point="flutter_gym.envs.randomized:PanelFlutterPullUpRandomizedEnv",
            vector_entry_point="flutter_gym.envs.randomized:PanelFlutterPullUpRandomizedVectorEnv",
            kwargs=dict(RANDOMIZED_V0_KWARGS),
        )


def task_kwargs(env_id: str) -> dict[str, Any]:
    """The keyword arguments ``env_id`` is registered with (its version's defaults), to pass
    to the env classes built without ``gym.make``; ValueError for an unregistered id."""
    register_envs()
    if env_id not in gymnasium.registry:
        ours = sorted(k for k, v in gymnasium.registry.items() if str(v.entry_point).startswith("flutter_gym"))
        raise InputError(f"task_kwargs: {env_id!r} is not registered; flutter_gym tasks: {ours}")
    return dict(gymnasium.registry[env_id].kwargs)
