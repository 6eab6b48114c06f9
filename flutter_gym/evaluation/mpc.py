"""A sampled-shooting model-predictive controller that plans with the nominal model.

Every ``replan`` control steps inside the maneuver window it copies each lane's full env
state (panel state, shadow direction, load factor, episode book: the snapshot that
defines the future) into a planning batch, flies every candidate constant command for
``horizon`` control steps through the env's own kernel with the *nominal* flight condition
(``lam = 150, Rx = -3 pi^2, P = 0``: the controller does not know the drawn context), and
keeps the candidate with the best predicted task reward. When the horizon ends inside the
maneuver window, the turn penalty is predicted as if the candidate were held to its end.
It is state feedback (it reads the true panel state, not the noisy sensors): a reference a
controls engineer would build, with model error but no observation error.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..envs.core import BatchCore
from ..kernels import layout as L

__all__ = ["NominalMPC"]


class NominalMPC:
    """Receding-horizon choice among constant commands, planned on the nominal model."""

    kind = "mpc"

    def __init__(self, cfg: Any, candidates: tuple[float, ...] = (1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0, 5.0, 6.0),
                 horizon: int = 40, replan: int = 10) -> None:
        if not candidates or any(not cfg.n_min <= c <= cfg.n_max for c in candidates):
            raise ValueError(f"NominalMPC: candidates must lie in [{cfg.n_min}, {cfg.n_max}], got {candidates!r}")
        for name, v in (("horizon", horizon), ("replan", replan)):
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ValueError(f"NominalMPC: {name} must be an int >= 1, got {v!r}")
        self.cfg = cfg
        self.candidates = np.asarray(candidates, dtype=float)
        self.actions = 2.0 * (self.candidates - cfg.n_min) / (cfg.n_max - cfg.n_min) - 1.0
        self.horizon, self.replan = horizon, replan
        ci = cfg.control_interval
        self.name = f"mpc(nominal model, H = {horizon * ci:g} tau, every {replan * ci:g} tau)"
        self.venv: Any = None
        self.plan: BatchCore | None = None
        self.cmd = np.zeros(0)

    def describe(self) -> dict[str, Any]:
        return {"candidates": self.candidates.tolist(), "horizon_steps": self.horizon, "replan_steps": self.replan,
                "model": "nominal (lam 150, rx -3 pi^2, P 0), true panel state"}

    def reset(self, venv: Any) -> None:
        self.venv = venv
        b, m = venv.num_envs, len(self.candidates)
        if self.plan is None or self.plan.num != b * m:
            self.plan = BatchCore(self.cfg, b * m, parallel="auto")
        self.cmd = np.full(b, -1.0)

    def act(self, obs: np.ndarray, k: int, tau: float) -> np.ndarray:
        if k % self.replan == 0 and k < self.cfg.maneuver_steps:
            self._replan()
        return self.cmd

    def _replan(self) -> None:
        core, plan, cfg = self.venv.core, self.plan, self.cfg
        assert plan is not None
        m = len(self.candidates)
        for name in ("x", "y", "nload", "book"):
            np.copyto(getattr(plan, name), np.repeat(getattr(core, name), m, axis=0))
        acts = np.tile(self.actions, core.num)
        score = np.zeros(plan.num)
        alive = np.ones(plan.num, dtype=bool)
        for _ in range(self.horizon):
            plan.step(acts)
            score += np.where(alive, plan.stats[:, L.ST_REWARD], 0.0)
            alive &= plan.stats[:, L.ST_TERMINATED] < 0.5
        k_end = plan.book[:, L.BOOK_K]
        left = np.maximum(cfg.maneuver_steps - k_end, 0.0) * cfg.control_interval
        inside = (k_end < cfg.maneuver_steps) & alive
        j_final = plan.book[:, L.BOOK_IMPULSE] + (np.tile(self.candidates, core.num) - 1.0) * left
        score += np.where(inside, -cfg.w_turn * np.maximum(1.0 - j_final / cfg.required_turn, 0.0), 0.0)
        best = np.argmax(score.reshape(core.num, m), axis=1)
        self.cmd = self.actions[best]
