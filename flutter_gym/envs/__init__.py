"""Gymnasium environments: ``PanelFlutterPullUp-v0``, its native vector twin and an SB3
``VecEnv`` adapter over the same compiled batch kernel (see ``README.md`` here)."""

from __future__ import annotations

from .config import PRESETS, EnvConfig, panel_time_scale
from .panel_env import PanelFlutterPullUpEnv
from .sb3 import make_sb3_vec_env
from .vector_env import PanelFlutterPullUpVectorEnv

__all__ = [
    "PRESETS",
    "EnvConfig",
    "PanelFlutterPullUpEnv",
    "PanelFlutterPullUpVectorEnv",
    "make_sb3_vec_env",
    "panel_time_scale",
]
