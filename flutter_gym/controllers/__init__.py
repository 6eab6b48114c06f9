"""Baseline pull-ups a user can fly on the tasks: the scripted families
(:mod:`~flutter_gym.controllers.scripted`), the phase-timed rule
(:mod:`~flutter_gym.controllers.phase_timed`), time-delayed feedback for the landing task
(:mod:`~flutter_gym.controllers.delayed_feedback`) and model-predictive control
(:mod:`~flutter_gym.controllers.mpc`, :mod:`~flutter_gym.controllers.landing_mpc`)."""

from __future__ import annotations
