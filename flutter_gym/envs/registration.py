"""Registration of ``PanelFlutterPullUp-v0`` with Gymnasium (called by ``import flutter_gym``)."""

from __future__ import annotations

__all__ = ["ENV_ID", "RANDOMIZED_ENV_ID", "register_envs"]

ENV_ID = "PanelFlutterPullUp-v0"
RANDOMIZED_ENV_ID = "PanelFlutterPullUpRandomized-v0"
#: Default episode length in control steps: (20 + 10) tau / 0.1 tau.
MAX_EPISODE_STEPS = 300


def register_envs() -> None:
    """Register the environments (idempotent)."""
    import gymnasium

    if ENV_ID not in gymnasium.registry:
        gymnasium.register(
            ENV_ID,
            entry_point="flutter_gym.envs.panel_env:PanelFlutterPullUpEnv",
            vector_entry_point="flutter_gym.envs.vector_env:PanelFlutterPullUpVectorEnv",
            max_episode_steps=MAX_EPISODE_STEPS,
        )
    if RANDOMIZED_ENV_ID not in gymnasium.registry:
        gymnasium.register(
            RANDOMIZED_ENV_ID,
            entry_point="flutter_gym.envs.randomized:PanelFlutterPullUpRandomizedEnv",
            vector_entry_point="flutter_gym.envs.randomized:PanelFlutterPullUpRandomizedVectorEnv",
            max_episode_steps=MAX_EPISODE_STEPS,
        )
