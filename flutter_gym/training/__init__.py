"""Training learned pull-ups with Stable-Baselines3 (``flutter-gym train``): the run
(:mod:`~flutter_gym.training.train`), behaviour cloning (:mod:`~flutter_gym.training.imitation`),
training-time wrappers (:mod:`~flutter_gym.training.wrappers`) and custom policies
(:mod:`~flutter_gym.training.policies`)."""

from __future__ import annotations
