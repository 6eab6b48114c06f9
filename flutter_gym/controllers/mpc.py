"""Sampled-shooting model-predictive controllers: :class:`NominalMPC` plans with the nominal
model, :class:`OracleMPC` (a ceiling for what any controller could reach) with the true
flight condition. Both are references (``kind = "reference"``): they read the true state.

Every ``replan`` control steps inside the maneuver window it copies each lane's full env
state (panel state, shadow direction, load factor, episode book: the snapshot that
defines the future) into a planning batch, flies every candidate constant command for
``horizon`` control steps through the env's own kernel with the *nominal* flight condition
(``lam = 150, Rx = -3 pi^2, P = 0``: the controller does not know the drawn context), and
keeps the candidate with the best predicted task reward. When the horizon ends inside the
maneuver window, the turn penalty is predicted as if the candidate were held to its end.
It is state feedback (it reads the true panel state, not the noisy sensors): a reference a
controls engineer would build, with model error but no observation error.

:class:`OracleMPC` plans with each lane's drawn flight condition instead: an oracle that
knows the hidden context and the state. It is no baseline a policy could be, but it bounds
what feedback over these commands can gain on the task. ``lam_error`` and ``state_noise``
degrade that oracle towards what an estimator could supply: the planning model's ``lam`` is
off by the relative error ``lam_error`` (sign drawn per lane and episode), and the planning
state carries Gaussian errors, ``state_noise / r^2`` on ``a_r`` and ten times that on
``a_r'`` (the scaling of the env's sensor rates).
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from .. import kernels
from ..envs.core import BatchCore
from ..kernels.layout import BOOK_IMPULSE, BOOK_K, ST_REWARD, ST_TERMINATED
from ..params import coefficients
from ..validation import InputError, integer, positive

__all__ = ["NominalMPC", "OracleMPC"]


class NominalMPC:
    """Receding-horizon choice among constant commands, planned on the nominal model. It
    reads the true panel state, which a policy of the sensor task does not get: a reference."""

    kind = "reference"
    observes = "full_state"
    #: The planning model: ``"nominal"``, or each lane's true flight condition (``"context"``).
    model = "nominal"
    #: Relative error of the planning model's ``lam`` (:class:`OracleMPC` only).
    lam_error = 0.0

    def __init__(
        self,
        cfg: Any,
        candidates: tuple[float, ...] = (1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0, 5.0, 6.0),
        horizon: int = 40,
        replan: int = 10,
        state_noise: float = 0.0,
        seed: int = 0,
    ) -> None:
        who = type(self).__name__
        self.state_noise = positive(f"{who}: state_noise", state_noise, allow_zero=True)
        self.seed = integer(f"{who}: seed", seed, minimum=0)
        self._rng = np.random.default_rng(self.seed)
        if not candidates or any(not cfg.n_min <= c <= cfg.n_max for c in candidates):
            raise InputError(f"{who}: candidates must lie in [{cfg.n_min}, {cfg.n_max}], got {candidates!r}")
        horizon = integer(f"{who}: horizon", horizon, minimum=1)
        replan = integer(f"{who}: replan", replan, minimum=1)
        self.cfg = cfg
        self.candidates = np.asarray(candidates, dtype=float)
        self.actions = cfg.action_of(self.candidates)
        self.horizon, self.replan = horizon, replan
        ci = cfg.control_interval
        what = "nominal model" if self.model == "nominal" else "true context: oracle"
        errors = (f", lam error {self.lam_error:.2%}" if self.lam_error else "") + (
            f", state noise {self.state_noise:g}" if self.state_noise else ""
        )
        self.name = f"mpc({what}{errors}, H = {horizon * ci:g} tau, every {replan * ci:g} tau)"
        self.venv: Any = None
        self.plan: BatchCore | None = None
        self.cmd = np.zeros(0)

    def describe(self) -> dict[str, Any]:
        model = (
            "nominal (lam 150, rx -3 pi^2, P 0)"
            if self.model == "nominal"
            else "each episode's true flight condition (oracle)"
        )
        state = f"panel state with noise {self.state_noise:g}" if self.state_noise else "true panel state"
        return {
            "candidates": self.candidates.tolist(),
            "horizon_steps": self.horizon,
            "replan_steps": self.replan,
            "model": f"{model}, {state}",
            "lam_error": self.lam_error,
            "state_noise": self.state_noise,
        }

    def reset(self, venv: Any) -> None:
        self.venv = venv
        b, m = venv.num_envs, len(self.candidates)
        per_lane = self.model == "context"
        if self.plan is None or self.plan.num != b * m:
            self.plan = BatchCore(self.cfg, b * m, parallel="auto", per_lane=per_lane)
        if per_lane:
            coefs = venv.core.coefs
            if self.lam_error:
                signs = self._rng.choice((-1.0, 1.0), size=b)
                coefs = np.stack(
                    [
                        kernels.pack(coefficients(dataclasses.replace(p, lam=p.lam * (1.0 + s * self.lam_error))))
                        for p, s in zip((venv.lanes.params(i) for i in range(b)), signs)
                    ]
                )
            np.copyto(self.plan.coefs, np.repeat(coefs, m, axis=0))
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
        if self.state_noise:
            nm = core.nx // 2
            scale = self.state_noise / np.arange(1, nm + 1) ** 2.0
            err = self._rng.standard_normal((core.num, core.nx)) * np.concatenate((scale, 10.0 * scale))
            plan.x += np.repeat(err, m, axis=0)
        acts = np.tile(self.actions, core.num)
        score = np.zeros(plan.num)
        alive = np.ones(plan.num, dtype=bool)
        for _ in range(self.horizon):
            plan.step(acts)
            score += np.where(alive, plan.stats[:, ST_REWARD], 0.0)
            alive &= plan.stats[:, ST_TERMINATED] < 0.5
        k_end = plan.book[:, BOOK_K]
        left = np.maximum(cfg.maneuver_steps - k_end, 0.0) * cfg.control_interval
        inside = (k_end < cfg.maneuver_steps) & alive
        j_final = plan.book[:, BOOK_IMPULSE] + (np.tile(self.candidates, core.num) - 1.0) * left
        score += np.where(inside, -cfg.w_turn * np.maximum(1.0 - j_final / cfg.required_turn, 0.0), 0.0)
        best = np.argmax(score.reshape(core.num, m), axis=1)
        self.cmd = self.actions[best]


class OracleMPC(NominalMPC):
    """:class:`NominalMPC` planned on each lane's true (hidden) flight condition: an oracle
    that knows the context and the state, a bound rather than a baseline. ``lam_error`` (in
    [0, 1)) and ``state_noise`` degrade it towards what an estimator could supply."""

    kind = "reference"
    observes = "full_state+context"
    model = "context"

    def __init__(
        self,
        cfg: Any,
        candidates: tuple[float, ...] = (1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0, 5.0, 6.0),
        horizon: int = 40,
        replan: int = 10,
        lam_error: float = 0.0,
        state_noise: float = 0.0,
        seed: int = 0,
    ) -> None:
        lam_error = positive("OracleMPC: lam_error", lam_error, allow_zero=True)
        if not lam_error < 1.0:
            raise InputError(f"OracleMPC: lam_error must be in [0, 1), got {lam_error!r}")
        self.lam_error = lam_error
        super().__init__(cfg, candidates, horizon, replan, state_noise, seed)
