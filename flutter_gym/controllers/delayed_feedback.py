"""Time-delayed feedback (Pyragas 1992) for the landing task, from the sensors alone.

:class:`DelayedFeedbackDescent` turns at a high load factor until the panel rests on the
buckled equilibrium, flies down at the g-onset limit to ``n_fast``, then descends to level
flight at ``rate`` (load factor per tau) while adding ``gain (w(t) - w(t - T))`` to the
command, with ``w`` the sensed deflection nearest mid-panel and ``T`` the small cycle's
period. The term vanishes on any orbit of period ``T``: it acts only on the deviation from
the small cycle, and needs neither a model of the panel nor its condition. The delayed value
is interpolated between samples (cubic Hermite, with the sensed rate).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..validation import InputError

__all__ = ["SMALL_CYCLE_PERIOD", "DelayedFeedbackDescent"]

#: The small cycle's period in tau (0.41-0.43 over the load factors of a descent and the
#: landing task's lam box).
SMALL_CYCLE_PERIOD = 0.42


class DelayedFeedbackDescent:
    """A landing controller of the sensor observation (module docstring); ``act(obs, k, tau)``
    returns the actions of a batch of lanes, as the landing harness flies them."""

    kind = "scripted"
    observes = "sensors"

    def __init__(
        self,
        cfg: Any,
        gain: float,
        rate: float,
        period: float = SMALL_CYCLE_PERIOD,
        n_settle: float = 4.0,
        t_settle: float = 14.0,
        n_fast: float = 2.75,
    ) -> None:
        if cfg.observation != "sensors":
            raise InputError(
                f"DelayedFeedbackDescent: needs observation='sensors', got observation={cfg.observation!r}"
            )
        if not (np.isfinite(gain) and np.isfinite(rate) and rate > 0):
            raise InputError(f"DelayedFeedbackDescent: gain must be finite and rate > 0, got {gain!r}, {rate!r}")
        lag = period / cfg.control_interval
        if not (np.isfinite(lag) and lag >= 1.0):
            raise InputError(
                f"DelayedFeedbackDescent: period must be at least one control interval "
                f"({cfg.control_interval:g} tau), got {period!r}"
            )
        if not cfg.n_min <= n_fast <= n_settle <= cfg.n_max:
            raise InputError(
                f"DelayedFeedbackDescent: needs n_min <= n_fast <= n_settle <= n_max "
                f"({cfg.n_min:g}, {n_fast!r}, {n_settle!r}, {cfg.n_max:g})"
            )
        self.cfg, self.gain, self.rate, self.period = cfg, float(gain), float(rate), float(period)
        self.n_settle, self.t_settle, self.n_fast = float(n_settle), float(t_settle), float(n_fast)
        self.t_fast = self.t_settle + (self.n_settle - self.n_fast) / cfg.rate_per_tau
        points = np.asarray(cfg.sensor_points, dtype=float)
        k = points.size
        self.i_w = int(np.argmin(np.abs(points - 0.5)))  # the sensor nearest mid-panel
        self.i_rate = k + self.i_w  # its rate, scaled by 1/10 in the observation
        self.name = f"delayed_feedback(gain {gain:g}, rate {rate:g})"
        self._lag = int(np.floor(lag))  # the delayed value lies between samples lag and lag + 1 back
        self._s = 1.0 - (lag - self._lag)  # from the older sample towards the newer one
        self._ring = self._lag + 3
        self.lanes(1)

    def lanes(self, b: int) -> None:
        """Start ``b`` lanes, each with its own clock and delay line."""
        self.w = np.zeros((self._ring, b))
        self.dw = np.zeros((self._ring, b))
        self.k = np.zeros(b, dtype=np.int64)

    def reset(self, venv: Any) -> None:
        self.lanes(venv.num_envs)

    def restart(self, lanes: np.ndarray) -> None:
        """Start the episodes of ``lanes`` anew (an auto-reset vector env's done lanes)."""
        self.k[lanes] = 0

    def command(self, obs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The load factor of every lane for this step's observation, and which lanes are in
        the feedback descent; advances each lane's clock by one control step."""
        cfg, k, lanes, h = self.cfg, self.k, np.arange(obs.shape[0]), self.cfg.control_interval
        now = k % self._ring
        self.w[now, lanes] = obs[:, self.i_w].astype(float)
        self.dw[now, lanes] = 10.0 * obs[:, self.i_rate].astype(float)  # the observation holds w'/10
        # w(t - T): cubic Hermite between the two samples around it
        old, new, s = (k - 1 - self._lag) % self._ring, (k - self._lag) % self._ring, self._s
        delayed = (
            (2 * s**3 - 3 * s**2 + 1) * self.w[old, lanes]
            + (s**3 - 2 * s**2 + s) * h * self.dw[old, lanes]
            + (-2 * s**3 + 3 * s**2) * self.w[new, lanes]
            + (s**3 - s**2) * h * self.dw[new, lanes]
        )
        tau = k * h
        active = tau >= self.t_fast
        ref = np.maximum(cfg.n_min, self.n_fast - self.rate * (tau - self.t_fast))
        feedback = np.clip(ref + self.gain * (self.w[now, lanes] - delayed), cfg.n_min, cfg.n_max)
        turn = np.where(tau < self.t_settle, self.n_settle, self.n_settle - cfg.rate_per_tau * (tau - self.t_settle))
        self.k = k + 1
        return np.where(active, feedback, turn), active

    def act(self, obs: np.ndarray, k: int, tau: float) -> np.ndarray:
        """Actions of the lanes (``k`` and ``tau`` are the harness's; each lane keeps its own
        clock, started by ``reset``)."""
        if self.k.shape[0] != obs.shape[0]:
            self.lanes(obs.shape[0])
        n, _ = self.command(obs)
        return np.asarray(self.cfg.action_of(n))
