"""Baseline pull-ups a user can fly on the tasks: the scripted families
(:mod:`~flutter_gym.controllers.scripted`), the phase-timed rule
(:mod:`~flutter_gym.controllers.phase_timed`) and model-predictive control
(:mod:`~flutter_gym.controllers.mpc`)."""

from __future__ import annotations
