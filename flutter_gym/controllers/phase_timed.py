"""A hand-designed closed-loop pull-up that times the phase: the demonstrator for imitation.

On the large limit cycle in level flight the panel's state fixes the phase of the
oscillation. Whether a given rate-limited trapezoid (ramp from n = 1 to ``n_peak`` at the
g-onset limit, hold, ramp back) ends on the small cycle depends on the phase at which it
starts -- and for ``n_peak = 2``, ``J = 1.05 J_req`` it does over a narrow arc of the cycle
(``experiments/phase_timing/``). The control instants (every 0.1 tau)
walk over the period (0.692 tau) in steps of 0.008 tau, so by waiting in level flight the
controller can start the trapezoid inside that arc.

:class:`PhaseTimedPullUp` is memoryless -- its action is a function of the observation
(full state, load factor, turn progress, time left) -- so a policy network can learn it by
behaviour cloning (:func:`flutter_gym.training.train.behaviour_clone`):

* not started (turn progress 0, n = 1): command level flight until the state lies on the
  landing arc of the large cycle (nearest of the cycle's samples), or until the latest start
  that still meets the turn; then
* started, turn progress below ``stop_progress``: command ``n_peak``;
* afterwards: level flight.

The landing arc is found by flying the controller from every sample of the large cycle
through the env's own kernel (:func:`landing_by_phase`).
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np

from ..envs.config import EnvConfig
from ..envs.core import attractor_samples, observation_map
from ..evaluation.episodes import SMALL_LCO_THRESHOLD, run_episodes
from ..validation import InputError

__all__ = ["PhaseTimedPullUp", "landing_by_phase"]


@dataclass
class PhaseTimedPullUp:
    """Wait for the landing phase on the large cycle, then fly a rate-limited trapezoid.

    Args:
        cfg: the env's :class:`~flutter_gym.envs.config.EnvConfig` (full observation).
        n_peak: trapezoid load factor.
        impulse_factor: the trapezoid delivers ``impulse_factor * J_req`` in all.
        margin: samples (of the cycle's ``dt`` spacing) kept inside each end of the
            landing arc.
    """

    #: A rule on the full observation of the nominal task (labels: :mod:`..evaluation.labels`).
    kind = "scripted"
    observes = "full_state"

    cfg: Any
    n_peak: float = 2.0
    impulse_factor: float = 1.05
    margin: int = 3
    samples: np.ndarray = field(init=False, repr=False)  # one period of the large cycle (states)
    sample_obs: np.ndarray = field(init=False, repr=False)  # their observations (state part)
    centre: int = field(init=False)
    half_width: int = field(init=False)
    arc_samples: int = field(init=False)

    def __post_init__(self) -> None:
        cfg = self.cfg
        if cfg.observation != "full":
            raise InputError(f"PhaseTimedPullUp: needs observation='full', got {cfg.observation!r}")
        if not cfg.n_min < self.n_peak <= cfg.n_max:
            raise InputError(f"PhaseTimedPullUp: n_peak must lie in ({cfg.n_min}, {cfg.n_max}], got {self.n_peak!r}")
        if not self.impulse_factor >= 1.0:
            raise InputError(f"PhaseTimedPullUp: impulse_factor must be >= 1, got {self.impulse_factor!r}")
        rate = cfg.rate_per_tau
        dn = self.n_peak - 1.0
        j_total = self.impulse_factor * cfg.required_turn
        if dn * dn / rate > j_total:
            raise InputError(f"PhaseTimedPullUp: the ramps alone deliver more than {j_total:g}; lower n_peak")
        # the ramp down at the limit adds dn^2 / (2 rate): command n_peak until the impulse
        # lacks only that, deciding half a control step early (the observation is float32)
        self.hold_until = j_total / dn  # tau from the start of the ramp up to the ramp down
        self.stop_progress = (j_total - 0.5 * dn * dn / rate - 0.5 * dn * cfg.control_interval) / cfg.required_turn
        self.a_peak = cfg.action_of(self.n_peak)
        self.a_level = cfg.action_of(1.0)
        self.samples = attractor_samples(cfg.params, cfg.dt, "large_lco")
        self._map = observation_map(cfg)
        self.sample_obs = (self.samples @ self._map.T).astype(np.float32)
        self.k_state = self._map.shape[0]
        # the latest start that still completes the impulse in the window, in control steps
        self.latest_start = int(np.floor((cfg.maneuver_window - self.hold_until - dn / rate) / cfg.control_interval))
        self.centre, self.half_width = 0, 0  # (force_start below ignores the arc)
        lands = landing_by_phase(self)
        self.centre, self.arc_samples = _longest_arc(lands)
        self.half_width = max(self.arc_samples // 2 - self.margin, 0)
        if self.arc_samples == 0:
            raise InputError(
                f"PhaseTimedPullUp: no phase of the large cycle lands on the small one for n_peak {self.n_peak}"
            )

    def phase_index(self, obs: np.ndarray) -> np.ndarray:
        """Index of the nearest large-cycle sample to each observation's state part."""
        o = np.asarray(obs, dtype=np.float32)[:, : self.k_state]
        d = ((o[:, None, :] - self.sample_obs[None]) ** 2).sum(-1)
        return d.argmin(1)

    def act(self, obs: np.ndarray, force_start: bool = False) -> np.ndarray:
        """Actions (B,) for observations (B, d)."""
        obs = np.asarray(obs, dtype=np.float32)
        k = self.k_state
        progress = obs[:, k + 1].astype(float)
        step = np.rint((1.0 - obs[:, k + 2].astype(float)) * self.cfg.maneuver_steps)
        waiting = progress == 0.0
        p = len(self.samples)
        off = (self.phase_index(obs) - self.centre + p // 2) % p - p // 2
        start = waiting & ((np.abs(off) <= self.half_width) | (step >= self.latest_start) | force_start)
        flying = (~waiting) & (progress < self.stop_progress)
        return np.where(start | flying, self.a_peak, self.a_level)

    def action_fn(self):
        """``action_fn(obs, k, tau)`` for :func:`flutter_gym.evaluation.episodes.run_episodes`."""
        return lambda obs, k, tau: self.act(obs)


def landing_by_phase(ctrl: PhaseTimedPullUp) -> np.ndarray:
    """Whether the trapezoid started at each sample of the large cycle (at once, through the
    env kernel) ends on the small cycle (the harness's criterion)."""
    x0 = ctrl.samples
    batch = run_episodes(
        lambda obs, k, tau: ctrl.act(obs, force_start=True), [0] * len(x0), _task_kwargs(ctrl.cfg), x0=x0
    )
    return batch.small_amplitude < SMALL_LCO_THRESHOLD


def _task_kwargs(cfg: Any) -> dict[str, Any]:
    """The env kwargs that rebuild ``cfg`` (the fields that differ from the defaults)."""
    default = EnvConfig()
    return {f.name: getattr(cfg, f.name) for f in fields(cfg) if getattr(cfg, f.name) != getattr(default, f.name)}


def _longest_arc(lands: np.ndarray) -> tuple[int, int]:
    """Centre index and length of the longest run of True on the periodic sample circle."""
    p = len(lands)
    if lands.all():
        return 0, p
    best, cur, end = 0, 0, 0
    for i, s in enumerate(np.concatenate([lands, lands])):
        cur = cur + 1 if s else 0
        if cur > best:
            best, end = cur, i
    return int((end - best // 2) % p), int(min(best, p))
