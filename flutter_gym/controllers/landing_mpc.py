"""Sampled-shooting MPC that walks the panel from the large limit cycle onto the small one.

Every ``replan`` tau inside the maneuver window the controller samples ``plans``
rate-limited load-factor plans per episode and flies each one, from the current state, on
every member of an ensemble of planning models (``lam`` times each factor of
``ensemble``), all episodes x plans x members in one call of the compiled
:mod:`~flutter_gym.kernels.planning` rollout. It keeps the plan with the best mean score
and flies its commands until the next replan.

A plan is four segments from now: level flight (n = 1) for ``t1``, command ``c2`` for
``t2``, command ``c3`` for ``t3``, then level flight to the end; the load factor follows at
the g-onset limit. Fresh plans take ``t2`` from the impulse the turn still needs; the others
perturb the previous best plan, shifted by the time flown since.

The horizon runs to the window's end (at most ``horizon`` tau ahead), then ``tail`` tau
more of level flight (what the env flies after the window). Score per member, then
averaged: a plan that flies the last ``settle + tail`` tau of the horizon level with the
envelope ``max |w/h|`` below ``neighbourhood`` (the small cycle's neighbourhood) gains
``1 + lead_weight * lead``, ``lead`` the time it has been inside before the horizon ends,
so the landing is sought *before* the window closes; an envelope above the neighbourhood
there costs ``10 * excess``; a plan not level there costs 0.5; a turn short at the window's
end (the whole plan's impulse, exact) costs ``turn_weight * deficit``. Once the turn is met
and level flight from the current state is predicted to stay inside the neighbourhood
over the whole horizon on every member, the controller has *landed*: it commands level
flight from then on.

With ``identify`` (the adaptive MPC, from the sensors) it flies level for ``identify`` tau,
fits each episode's ``lam`` and state to the sensors
(:meth:`~flutter_gym.controllers.estimation.ModalWindowEstimator.identify`), and centres
the ensemble on the fitted ``lam``.

The state the plans start from: the env's true panel state (``observes="full_state"``), or
an estimate from the noisy sensors (:class:`~flutter_gym.controllers.estimation.
ModalWindowEstimator`, ``observes="sensors"``). The planning models: the nominal flight
condition (the env's ``cfg.params``), or each episode's true one (``model="context"``: the
oracle, ``observes="full_state+context"``).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

import numba
import numpy as np

from .. import kernels
from ..kernels.layout import BOOK_IMPULSE
from ..kernels.planning import rollout_buffers
from ..params import PanelParams, coefficients
from ..validation import InputError, integer, positive
from .estimation import ModalWindowEstimator

__all__ = ["LandingMPC", "MPCSettings", "adaptive_mpc", "oracle_mpc", "robust_mpc", "sensor_mpc"]

MODELS = ("nominal", "context")
STATES = ("true", "sensors")


@dataclass(frozen=True)
class MPCSettings:
    """Tuning of :class:`LandingMPC` (times in tau)."""

    plans: int = 128
    ensemble: tuple[float, ...] = (1.0, 0.9925, 1.0075)
    replan: float = 1.0
    horizon: float = 20.0
    settle: float = 1.0
    tail: float = 3.0
    neighbourhood: float = 0.42
    lead_weight: float = 0.05
    turn_weight: float = 50.0
    turn_margin: float = 0.03
    plan_dt: float = 4e-3
    perturbed: float = 0.5
    seed: int = 0

    def __post_init__(self) -> None:
        integer("MPCSettings: plans", self.plans, minimum=4)
        if not self.ensemble or any(not 0.5 < float(f) < 1.5 for f in self.ensemble):
            raise InputError(
                f"MPCSettings: ensemble must be a non-empty tuple of lam factors in (0.5, 1.5), got {self.ensemble!r}"
            )
        for name in ("replan", "horizon", "settle", "neighbourhood", "plan_dt"):
            positive(f"MPCSettings: {name}", getattr(self, name))
        positive("MPCSettings: tail", self.tail, allow_zero=True)
        for name in ("lead_weight", "turn_weight", "turn_margin"):
            positive(f"MPCSettings: {name}", getattr(self, name), allow_zero=True)
        if not 0.0 <= self.perturbed < 1.0:
            raise InputError(f"MPCSettings: perturbed must be in [0, 1), got {self.perturbed!r}")
        integer("MPCSettings: seed", self.seed, minimum=0)


def _ramp_path(n: np.ndarray, cmds: np.ndarray, rate: float, T: float, until: int) -> tuple[np.ndarray, np.ndarray]:
    """Turn impulse over the first ``until`` steps of command sequences ``cmds`` (M, S) from
    load factors ``n`` (M,), and the load factor at the end of every step (M, S): the
    env's rate-limited ramp."""
    n = n.copy()
    total = np.zeros_like(n)
    path = np.empty(cmds.shape)
    for j in range(cmds.shape[1]):
        c = cmds[:, j]
        dn = c - n
        tr = np.abs(dn) / rate
        s = np.sign(dn) * rate
        full = tr >= T
        if j < until:
            imp_full = (n - 1.0) * T + 0.5 * s * T * T
            imp_part = (n - 1.0) * tr + 0.5 * s * tr * tr + (c - 1.0) * (T - tr)
            total += np.where(full, imp_full, imp_part)
        n = np.where(full, n + s * T, c)
        path[:, j] = n
    return total, path


class LandingMPC:
    """The landing MPC (module docstring) for a batch of episodes."""

    kind = "reference"

    def __init__(
        self,
        cfg: Any,
        settings: MPCSettings | None = None,
        model: str = "nominal",
        state: str = "true",
        estimator: ModalWindowEstimator | None = None,
        name: str | None = None,
        identify: float = 0.0,
    ) -> None:
        if model not in MODELS:
            raise InputError(f"LandingMPC: model must be one of {MODELS}, got {model!r}")
        if state not in STATES:
            raise InputError(f"LandingMPC: state must be one of {STATES}, got {state!r}")
        if state == "sensors" and model == "context":
            raise InputError("LandingMPC: state='sensors' plans on the nominal model (model='nominal')")
        self.cfg = cfg
        self.s = settings or MPCSettings()
        ratio = cfg.control_interval / self.s.plan_dt
        if abs(ratio - round(ratio)) > 1e-9 * ratio:
            raise InputError(
                f"LandingMPC: plan_dt={self.s.plan_dt!r} must divide control_interval={cfg.control_interval!r}"
            )
        self.plan_sub = int(round(ratio))
        self.model, self.state = model, state
        self.observes = (
            {"context": "full_state+context", "nominal": "full_state"}[model] if state == "true" else "sensors"
        )
        self.deployable = state == "sensors"
        self._own_estimator = state == "sensors" and estimator is None
        if self._own_estimator:
            estimator = ModalWindowEstimator(cfg)
        self.estimator = estimator
        ci = cfg.control_interval
        self.replan_steps = max(1, int(round(self.s.replan / ci)))
        self.horizon_steps = max(1, int(round(self.s.horizon / ci)))
        self.settle_steps = max(1, int(round(self.s.settle / ci)))
        self.tail_steps = int(round(self.s.tail / ci))
        self.factors = np.asarray(self.s.ensemble, dtype=float) if model == "nominal" else np.ones(1)
        identify = positive("LandingMPC: identify", identify, allow_zero=True)
        if identify and state != "sensors":
            raise InputError("LandingMPC: identify (estimating lam) needs state='sensors'")
        self.identify_steps = int(round(identify / ci))
        what = {"nominal": f"nominal model x{len(self.factors)}", "context": "true lam (oracle)"}[model]
        self.name = name or f"landing_mpc({what}, {'sensors' if state == 'sensors' else 'true state'})"
        self.mod = kernels.kernels_for(cfg.params.n_modes)
        self.venv: Any = None

    # ---- episode start --------------------------------------------------------------------
    def _member_params(self, venv: Any) -> list[list[PanelParams]]:
        b = venv.num_envs
        if self.model == "context":
            return [[venv.lanes.params(i)] for i in range(b)]
        base = self.cfg.params
        row = [dataclasses.replace(base, lam=base.lam * float(f)) for f in self.factors]
        return [row] * b

    def reset(self, venv: Any) -> None:
        """Start a batch of episodes in ``venv`` (a native vector env of the task)."""
        self.venv = venv
        b = venv.num_envs
        self.b = b
        self.rng = np.random.default_rng(self.s.seed)
        packed: dict[PanelParams, np.ndarray] = {}
        rows = []
        for members in self._member_params(venv):
            rows.append([packed.setdefault(p, kernels.pack(coefficients(p))) for p in members])
        self.coefs = np.asarray(rows)  # (B, E, C)
        self.landed = np.zeros(b, dtype=bool)
        self.landed_at = np.full(b, -1)
        self.best = np.zeros((b, 5))  # t1, c2, t2, c3, t3 of the plan being flown
        self.have_best = np.zeros(b, dtype=bool)
        self.best_k = np.zeros(b, dtype=np.int64)
        self.cmd = np.ones(b)
        self.lam_hat = np.full(b, self.cfg.params.lam)
        self.replans = 0
        self.log: list[tuple[int, np.ndarray, np.ndarray, np.ndarray]] = []  # (k, lanes, best score, members landed)
        if self.estimator is not None:
            task = getattr(venv, "task", None)
            if self._own_estimator and task is not None:  # weigh the residuals by the env's sensor noise
                self.estimator.noise = max(float(task.sensor_noise), 1e-3)
            self.estimator.reset(b)

    # ---- control --------------------------------------------------------------------------
    def act(self, obs: np.ndarray, k: int, tau: float) -> np.ndarray:
        """Actions (B,) in [-1, 1] for step k."""
        cfg = self.cfg
        if self.estimator is not None:
            self.estimator.observe(obs, k)
        if k < cfg.maneuver_steps:
            if self.identify_steps and 0 < k <= self.identify_steps and k % self.estimator_window() == 0:
                self._identify(k)
            ready = (self.estimator is None or self.estimator.ready(k)) and k >= self.identify_steps
            if ready and k % self.replan_steps == 0 and not self.landed.all():
                self._replan(obs, k)
            self.cmd = np.where(self.landed, 1.0, self._commands_at(k))
        else:
            self.cmd = np.ones(self.b)
        if self.estimator is not None:
            self.estimator.command(self.cmd)
        return cfg.action_of(self.cmd)

    def estimator_window(self) -> int:
        assert self.estimator is not None
        return self.estimator.window

    def _identify(self, k: int) -> None:
        """Fit each episode's lam from the sensors so far; at the end of the identification
        flight, centre the planning ensemble on it."""
        assert self.estimator is not None
        f = self.estimator.identify()
        self.lam_hat = f * self.cfg.params.lam
        if k + self.estimator.window > self.identify_steps:
            base = self.cfg.params
            self.coefs = np.stack(
                [
                    np.stack(
                        [kernels.pack(coefficients(dataclasses.replace(base, lam=lh * float(g)))) for g in self.factors]
                    )
                    for lh in self.lam_hat
                ]
            )

    def _commands_at(self, k: int) -> np.ndarray:
        j = (k - self.best_k)[:, None].astype(float)
        return self.segments(self.best, j, self.cfg.control_interval)[:, 0]

    @staticmethod
    def segments(p: np.ndarray, j: np.ndarray, ci: float) -> np.ndarray:
        """Commands at steps j (M, S) of plans p (M, 5)."""
        s1 = np.rint(p[:, 0] / ci)[:, None]
        s2 = s1 + np.rint(p[:, 2] / ci)[:, None]
        s3 = s2 + np.rint(p[:, 4] / ci)[:, None]
        return np.where(j < s1, 1.0, np.where(j < s2, p[:, 1:2], np.where(j < s3, p[:, 3:4], 1.0)))

    def _current(self, obs: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """State (B, NX), load factor and turn impulse the plans start from."""
        cfg = self.cfg
        if self.state == "true":
            core = self.venv.core
            return core.x.copy(), core.nload.copy(), core.book[:, BOOK_IMPULSE].copy()
        assert self.estimator is not None
        n, j = self.load_and_turn(cfg, obs, self.estimator.k_state)
        return self.estimator.estimate(), n, j

    @staticmethod
    def load_and_turn(cfg: Any, obs: np.ndarray, ks: int) -> tuple[np.ndarray, np.ndarray]:
        """Load factors and turn impulses (B,) read off sensor observations (B, d) whose state
        part has ``ks`` channels."""
        n = cfg.load_factor_of(obs[:, ks].astype(float))
        return n, obs[:, ks + 1].astype(float) * cfg.required_turn

    def _sample(self, active: np.ndarray, k: int, n: np.ndarray, j_now: np.ndarray) -> np.ndarray:
        """Plans (A, P, 5) for the active lanes."""
        cfg, s, rng = self.cfg, self.s, self.rng
        a, p = active.size, s.plans
        rate = cfg.rate_per_tau
        t_left = (cfg.maneuver_steps - k) * cfg.control_interval
        plans = np.empty((a, p, 5))
        t1 = rng.uniform(0.0, min(3.0, 0.25 * t_left), (a, p)) * (rng.random((a, p)) < 0.7)
        c2 = rng.uniform(1.5, 4.0, (a, p))
        c3 = rng.uniform(1.0, 1.45, (a, p))
        t3 = rng.uniform(0.0, 4.0, (a, p))
        need = np.maximum(
            cfg.required_turn * (1.0 + rng.uniform(0.0, 2.0 * s.turn_margin, (a, p))) - j_now[active, None], 0.0
        )
        nc = n[active, None]
        up = 0.5 * ((nc - 1.0) + (c2 - 1.0)) * np.abs(c2 - nc) / rate
        down = 0.5 * ((c2 - 1.0) + (c3 - 1.0)) * np.abs(c2 - c3) / rate
        tail = (c3 - 1.0) * t3 + 0.5 * (c3 - 1.0) ** 2 / rate
        t2 = np.abs(c2 - nc) / rate + np.maximum(need - up - down - tail, 0.0) / (c2 - 1.0)
        t2 = np.where(need > 0.0, t2, rng.uniform(0.0, 1.0, (a, p)) * (rng.random((a, p)) < 0.3))
        plans[..., 0], plans[..., 1], plans[..., 2], plans[..., 3], plans[..., 4] = t1, c2, t2, c3, t3
        plans[:, 0] = (0.0, 1.0, 0.0, 1.0, 0.0)  # level flight from now
        had = self.have_best[active]
        if np.any(had):
            prev = self._shifted(active, k)
            m = max(1, int(round(s.perturbed * p)))
            noise = rng.standard_normal((a, m, 5)) * np.array((0.3, 0.25, 0.3, 0.05, 0.4))
            pert = prev[:, None, :] + noise
            pert[:, 0] = prev
            plans[had, 1 : 1 + m] = self.clamp_plans(pert)[had]
        return plans

    def clamp_plans(self, plans: np.ndarray) -> np.ndarray:
        """``plans`` (..., 5) in place with durations >= 0 and commands in [n_min, n_max]."""
        cfg = self.cfg
        for i in (0, 2, 4):
            plans[..., i] = np.maximum(plans[..., i], 0.0)
        for i in (1, 3):
            plans[..., i] = np.clip(plans[..., i], cfg.n_min, cfg.n_max)
        return plans

    def _shifted(self, active: np.ndarray, k: int) -> np.ndarray:
        """The lanes' current plans re-expressed from step k (time flown taken off the segments)."""
        p = self.best[active].copy()
        el = (k - self.best_k[active]) * self.cfg.control_interval
        for i in (0, 2, 4):
            used = np.minimum(p[:, i], el)
            p[:, i] -= used
            el = el - used
        return p

    def commands(
        self, plans: np.ndarray, active: np.ndarray, k: int, n: np.ndarray, j_now: np.ndarray, h: int = 0
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """What plans (A, P, 5) of the lanes ``active`` at step ``k`` command, without the panel
        model: the commands (A*P, S) and load factors (A*P, S) of the next ``S = max(steps left,
        h)`` steps (level after the window), and each plan's turn deficit at the window's end
        (A*P,), ``1 - J / J_required`` or 0 (the g-onset ramp, exact)."""
        cfg = self.cfg
        ci = cfg.control_interval
        steps_left = cfg.maneuver_steps - k
        a, p = plans.shape[:2]
        flat = plans.reshape(a * p, 5)
        steps = np.arange(max(steps_left, h), dtype=float)[None, :]
        cmds = self.segments(flat, steps, ci)  # (A*P, S)
        cmds[:, steps_left:] = 1.0  # after the window the env flies level
        j_add, npath = _ramp_path(np.repeat(n[active], p), cmds, cfg.rate_per_tau, ci, steps_left)
        deficit = np.maximum(1.0 - (np.repeat(j_now[active], p) + j_add) / cfg.required_turn, 0.0)
        return cmds, npath, deficit

    def score(
        self, plans: np.ndarray, active: np.ndarray, k: int, x: np.ndarray, n: np.ndarray, j_now: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
        """Scores (A, P) of plans (A, P, 5) for the lanes ``active`` at step ``k`` from states
        ``x``, load factors ``n`` and turn impulses ``j_now`` (all lanes), averaged over the
        ensemble (module docstring); also whether each plan lands per member (A, P, E), the
        trailing steps inside the neighbourhood (A, P, E) and the horizon in steps."""
        cfg, s = self.cfg, self.s
        ci = cfg.control_interval
        steps_left = cfg.maneuver_steps - k
        # the horizon: to the window's end (or ``horizon`` tau), then ``tail`` tau more; after
        # the window the env flies level whatever is commanded
        h = min(steps_left, self.horizon_steps) + self.tail_steps
        a, p = plans.shape[:2]
        e = self.coefs.shape[1]
        cmds, npath, deficit = self.commands(plans, active, k, n, j_now, h)
        # one rollout: lanes (active episode, plan, member); the members of a plan share its commands
        coefs = np.ascontiguousarray(
            np.broadcast_to(self.coefs[active][:, None], (a, p, e, self.coefs.shape[2])).reshape(a * p * e, -1)
        )
        xr = np.repeat(x[active], p * e, axis=0)
        nr = np.repeat(n[active], p * e)
        cm = np.ascontiguousarray(cmds[:, :h])
        wmax, nend, imp, ob = rollout_buffers(a * p * e, h, 0, loads=False)
        fn = self.mod.plan_rollout_parallel if numba.get_num_threads() > 1 else self.mod.plan_rollout
        fn(
            coefs,
            s.plan_dt,
            self.plan_sub,
            cfg.rate_per_tau,
            cfg.params.ag_over_v0sq,
            xr,
            nr,
            cm,
            e,
            wmax,
            nend,
            imp,
            ob,
            np.zeros((0, xr.shape[1])),
        )
        wmax = wmax.reshape(a, p, e, h)
        inside = wmax < s.neighbourhood
        # trailing steps inside the neighbourhood, per (lane, plan, member)
        trail = np.argmax(~inside[..., ::-1], axis=-1)
        trail = np.where(inside.all(axis=-1), h, trail)
        settle = min(self.settle_steps + self.tail_steps, h)
        level = np.all(npath[:, h - settle : h] <= 1.0 + 1e-12, axis=-1).reshape(a, p, 1)
        landed = level & (trail >= settle)
        excess = np.maximum(wmax[..., h - settle :].max(axis=-1) - s.neighbourhood, 0.0)
        score_m = landed * (1.0 + s.lead_weight * trail * ci) - 10.0 * excess - 0.5 * (~level)
        return score_m.mean(axis=-1) - s.turn_weight * deficit.reshape(a, p), landed, trail, h

    def _replan(self, obs: np.ndarray, k: int) -> None:
        cfg = self.cfg
        active = np.flatnonzero(~self.landed)
        x, n, j_now = self._current(obs)
        plans = self._sample(active, k, n, j_now)  # (A, P, 5)
        a = plans.shape[0]
        score, landed, trail, h = self.score(plans, active, k, x, n, j_now)
        self.replans += 1
        settle = min(self.settle_steps + self.tail_steps, h)
        best = np.argmax(score, axis=1)
        self.log.append((k, active, score[np.arange(a), best], landed[np.arange(a), best].mean(axis=-1)))
        self.best[active] = plans[np.arange(a), best]
        self.have_best[active] = True
        self.best_k[active] = k
        # landed: turn met and level flight predicted inside over the whole horizon on every member
        met = j_now[active] >= cfg.required_turn
        stay = np.all(trail[:, 0, :] >= h, axis=-1) & (h >= settle)
        now = met & stay
        self.landed[active[now]] = True
        self.landed_at[active[now]] = k


def adaptive_mpc(cfg: Any, settings: MPCSettings | None = None, identify: float = 3.0) -> LandingMPC:
    """From the sensors: ``identify`` tau of level flight fit each episode's lam (and state),
    then the sensor MPC plans on the fitted lam with a narrow ensemble: deployable."""
    s = settings or dataclasses.replace(MPCSettings(), ensemble=(1.0, 0.999, 1.001))
    return LandingMPC(cfg, s, model="nominal", state="sensors", name="adaptive_mpc", identify=identify)


def robust_mpc(cfg: Any, settings: MPCSettings | None = None) -> LandingMPC:
    """Nominal model with an ensemble over lam, true panel state: a reference."""
    return LandingMPC(cfg, settings, model="nominal", state="true", name="robust_mpc")


def oracle_mpc(cfg: Any, settings: MPCSettings | None = None) -> LandingMPC:
    """Each episode's true lam and the true state: a reference (an upper bound)."""
    s = dataclasses.replace(settings or MPCSettings(), ensemble=(1.0,))
    return LandingMPC(cfg, s, model="context", state="true", name="oracle_mpc")


def sensor_mpc(
    cfg: Any, settings: MPCSettings | None = None, estimator: ModalWindowEstimator | None = None
) -> LandingMPC:
    """Nominal model with the ensemble, the state estimated from the noisy sensors: deployable."""
    return LandingMPC(cfg, settings, model="nominal", state="sensors", estimator=estimator, name="sensor_mpc")
