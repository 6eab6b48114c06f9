"""A learned correction on top of a scripted landing rule (residual policy learning).

The load factor flown is ``rule + scale * a``, with ``a`` in [-1, 1] the policy's action. It
acts only once the rule's feedback descent has begun; before that (the turn at n = 4 and the
fly-down) the rule flies alone. ``a = 0`` flies the rule exactly, so what the learned part
adds is measured against the rule on the same episodes.

A policy carries its spec in its manifest entry (or ``run.json``) as ``"residual"``, e.g.
``{"base": "delayed_feedback", "gain": -3.0, "rate": 0.2, "scale": 0.4}``; the base is
:class:`~flutter_gym.controllers.delayed_feedback.DelayedFeedbackDescent`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from ..validation import InputError
from .delayed_feedback import DelayedFeedbackDescent

__all__ = ["RESIDUAL_BASES", "ResidualCommand", "ResidualSpec"]

#: The rules a residual can sit on.
RESIDUAL_BASES = ("delayed_feedback",)


@dataclass(frozen=True)
class ResidualSpec:
    """The base rule's name and parameters and the residual's largest size (load factor)."""

    base: str
    gain: float
    rate: float
    scale: float

    @classmethod
    def parse(cls, spec: Mapping[str, Any]) -> ResidualSpec:
        """A spec from its dict form; ``ValueError`` naming a bad or missing field."""
        if not isinstance(spec, Mapping):
            raise InputError(f"residual: the spec must be a mapping, got {spec!r}")
        missing = [k for k in ("base", "gain", "rate", "scale") if k not in spec]
        if missing:
            raise InputError(f"residual: the spec {dict(spec)!r} lacks {missing}")
        if spec["base"] not in RESIDUAL_BASES:
            raise InputError(f"residual: base must be one of {RESIDUAL_BASES}, got {spec['base']!r}")
        scale = float(spec["scale"])
        if not (math.isfinite(scale) and scale > 0):
            raise InputError(f"residual: scale must be a finite load factor > 0, got {spec['scale']!r}")
        return cls(str(spec["base"]), float(spec["gain"]), float(spec["rate"]), scale)

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


class ResidualCommand:
    """The env actions of ``rule + scale * a`` for a batch of lanes, each with its own clock."""

    def __init__(self, cfg: Any, spec: ResidualSpec) -> None:
        self.cfg, self.spec = cfg, spec
        self.rule = DelayedFeedbackDescent(cfg, spec.gain, spec.rate)

    def lanes(self, b: int) -> None:
        self.rule.lanes(b)

    def restart(self, lanes: np.ndarray) -> None:
        self.rule.restart(lanes)

    def actions(self, obs: np.ndarray, residual: np.ndarray) -> np.ndarray:
        """Box actions (B,) for this step's observation and the policy's actions (B,)."""
        n, active = self.rule.command(obs)
        a = np.clip(np.asarray(residual, dtype=np.float64).reshape(-1), -1.0, 1.0)
        n = np.clip(n + self.spec.scale * a * active, self.cfg.n_min, self.cfg.n_max)
        return np.asarray(self.cfg.action_of(n), dtype=np.float64)
