"""Registration of ``PanelFlutterPullUp-v0`` and ``PanelFlutterPullUpRandomized-v1`` (``-v0``: its
earlier context box) with Gymnasium (called by ``import flutter_gym``)."""

from __future__ import annotations

import sys
from types import FrameType
from typing import Any

import gymnasium

__all__ = ["ENV_ID", "LANDING_ENV_ID", "RANDOMIZED_ENV_ID", "RANDOMIZED_V0_ID", "register_envs",
           "requested_time_limit", "task_kwargs"]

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
    are, so ``gym.make`` adds no ``TimeLimit`` unless asked; ``gym.make(...,
    max_episode_steps=k)`` with k up to the episode length ends episodes earlier, a larger k
    is a ``ValueError``.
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
        raise ValueError(f"task_kwargs: {env_id!r} is not registered; flutter_gym tasks: {ours}")
    return dict(gymnasium.registry[env_id].kwargs)


def requested_time_limit(env_class: type, depth: int = 12) -> int | None:
    """The ``max_episode_steps`` of the ``gymnasium.make`` call constructing an
    ``env_class`` (or subclass) now, or else the registered one (None outside
    ``gymnasium.make``, for another env's ``make`` or when it adds no ``TimeLimit``).

    ``gymnasium.make`` keeps that argument for the ``TimeLimit`` wrapper it puts around the
    env after building it, so the env reads it from the calling frame to refuse a limit
    beyond its episode instead of ending earlier without a word.
    """
    frame: FrameType | None = sys._getframe(1)
    for _ in range(depth):
        frame = frame.f_back if frame is not None else None
        if frame is None:
            return None
        if frame.f_code.co_name == "make" and frame.f_globals.get("__name__") == "gymnasium.envs.registration":
            creator = frame.f_locals.get("env_creator")
            if not (isinstance(creator, type) and issubclass(creator, env_class)):
                return None
            value = frame.f_locals.get("max_episode_steps")
            if value is None:  # the registered limit, if any
                value = getattr(frame.f_locals.get("env_spec"), "max_episode_steps", None)
            return value if isinstance(value, int) and not isinstance(value, bool) and value > 0 else None
    return None
