"""Gymnasium environments: ``PanelFlutterPullUp-v0``, its native vector twin and an SB3
``VecEnv`` adapter over the same compiled batch kernel (see ``README.md`` here)."""

from __future__ import annotations

from .config import PRESETS, EnvConfig, panel_time_scale
from .context import CONTEXT_FEATURES, ContextBox
from .landing import PanelFlutterPullUpLandingEnv, PanelFlutterPullUpLandingVectorEnv
from .panel_env import PanelFlutterPullUpEnv
from .randomized import PanelFlutterPullUpRandomizedEnv, PanelFlutterPullUpRandomizedVectorEnv
from .sb3 import make_sb3_vec_env
from .vector_env import PanelFlutterPullUpVectorEnv

__all__ = [
    "CONTEXT_FEATURES",
    "ContextBox",
    "PRESETS",
    "EnvConfig",
    "PanelFlutterPullUpEnv",
    "PanelFlutterPullUpLandingEnv",
    "PanelFlutterPullUpLandingVectorEnv",
    "PanelFlutterPullUpRandomizedEnv",
    "PanelFlutterPullUpRandomizedVectorEnv",
    "PanelFlutterPullUpVectorEnv",
    "make_sb3_vec_env",
    "panel_time_scale",
]
