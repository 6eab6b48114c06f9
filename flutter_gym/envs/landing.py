"""``PanelFlutterPullUpLanding-v0``: land the panel on its small limit cycle when the flight
condition is uncertain. The full docstring is on :class:`PanelFlutterPullUpLandingEnv`.

Built on the randomized task's machinery (:mod:`flutter_gym.envs.randomized`: hidden context
per episode, noisy sensors, one coefficient row per lane of the same compiled kernels); what
it adds is the start on the large cycle of the drawn condition and the terminal
"limit-cycle character" term judged by the env's own RK4 kernel (:class:`LandingJudge`).

The draws of one episode, in order, all from the env's generator: the context (three
uniforms), the phase on the base case's large cycle (one integer), the noise table.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from .. import kernels
from ..maneuvers import ConstantPullUp, Maneuver, ScheduledPullUp, encode_maneuvers
from ..params import coefficients
from ..validation import InputError, positive
from .config import EnvConfig
from .context import CONTEXT_FEATURES, params_of
from .core import BatchCore, attractor_samples
from .panel_env import PanelFlutterPullUpEnv
from .randomized import (
    TASK_KEYS,
    ContextLanes,
    PanelFlutterPullUpRandomizedEnv,
    PanelFlutterPullUpRandomizedVectorEnv,
    RandomizedTask,
    parse_randomized,
)
from .registration import LANDING_ENV_ID

__all__ = [
    "JUDGE_RECORD_DT",
    "JUDGE_WINDOW",
    "LANDING_ENV_ID",
    "LEVEL_TIME",
    "SMALL_LCO_THRESHOLD",
    "LandingJudge",
    "LandingLanes",
    "PanelFlutterPullUpLandingEnv",
    "PanelFlutterPullUpLandingVectorEnv",
    "UnknownKeywordError",
    "parse_landing",
]

#: Defaults of the landing task: the base case (lam 150, Rx -3 pi^2, P 0) with lam +-2 %.
LAM_RANGE = (147.0, 153.0)
RX_OVER_PI2_RANGE = (-3.0, -3.0)
PRESSURE_RANGE = (0.0, 0.0)
SENSOR_NOISE = 0.01
#: Default maneuver window (tau).
WINDOW = 40.0
#: Default level flight (tau) at the drawn condition from the base case's large cycle.
TRANSIENT = 20.0
#: Default weight of the limit-cycle character term (reward of a landed episode's end).
W_LIMIT_CYCLE = 50.0
#: The judge of a landing, also the evaluation harness's "small LCO" test
#: (``flutter_gym.evaluation.episodes`` imports it): level flight after the episode (tau),
#: its records' spacing (tau), the tail judged (tau) and the largest ``|w/h|`` over that
#: tail of a landed panel.
LEVEL_TIME = 30.0
JUDGE_RECORD_DT = 0.01
JUDGE_WINDOW = 5.0
SMALL_LCO_THRESHOLD = 0.5
#: Keyword arguments of the landing task on top of ``PanelFlutterPullUp-v0``'s.
LANDING_KEYS = ("window", "w_limit_cycle")
#: ``EnvConfig`` fields that the landing task sets itself.
FIXED_KEYS = ("start",)
#: ``info["reward_terms"]`` keys: the kernel's terms, then the terminal one.
TERM_NAMES = ("deflection", "chaos", "effort", "turn", "termination", "limit_cycle")


class UnknownKeywordError(TypeError, ValueError):
    """An unknown keyword argument (a ``TypeError`` as Python's, and a ``ValueError``)."""


@dataclass(frozen=True)
class LandingTask:
    """What the landing task adds to the randomized one: the terminal term's weight."""

    w_limit_cycle: float = W_LIMIT_CYCLE


def parse_landing(
    kwargs: dict[str, Any], owner: str = "PanelFlutterPullUpLandingEnv"
) -> tuple[RandomizedTask, LandingTask, EnvConfig]:
    """Split ``gym.make`` keywords into the randomized task (its box, noise, transient), the
    landing task and the base :class:`EnvConfig` (``maneuver_window`` is ``window``)."""
    kw = dict(kwargs)
    allowed = (set(EnvConfig.__dataclass_fields__) - set(FIXED_KEYS)) | set(TASK_KEYS) | set(LANDING_KEYS)
    unknown = sorted(set(kw) - allowed)
    if unknown:
        hint = {
            "start": " (every episode starts on the large cycle of the drawn condition)",
            "preset": " (presets are for PanelFlutterPullUp-v0)",
        }
        notes = "".join(hint.get(name, "") for name in unknown)
        raise UnknownKeywordError(f"{owner}: unknown keyword argument(s) {unknown}{notes}; allowed: {sorted(allowed)}")
    task = LandingTask(
        w_limit_cycle=positive(f"{owner}: w_limit_cycle", kw.pop("w_limit_cycle", W_LIMIT_CYCLE), allow_zero=True)
    )
    if "window" in kw and "maneuver_window" in kw and kw["window"] != kw["maneuver_window"]:
        raise InputError(
            f"{owner}: window={kw['window']!r} and maneuver_window={kw['maneuver_window']!r} (the same "
            "thing, PanelFlutterPullUp-v0's name) disagree; give one"
        )
    window = kw.pop("maneuver_window", WINDOW)
    window = kw.pop("window", window)
    kw["maneuver_window"] = positive(f"{owner}: window", window, allowed="a finite number > 0 (tau)")
    kw.setdefault("lam_range", LAM_RANGE)
    kw.setdefault("rx_over_pi2_range", RX_OVER_PI2_RANGE)
    kw.setdefault("pressure_range", PRESSURE_RANGE)
    kw.setdefault("sensor_noise", SENSOR_NOISE)
    kw.setdefault("transient", TRANSIENT)
    try:
        randomized, cfg = parse_randomized(kw, owner)
    except ValueError as exc:  # name the landing keyword, not the base env's field
        raise InputError(str(exc).replace("maneuver_window", "window")) from None
    ratio = JUDGE_RECORD_DT / cfg.dt
    if abs(ratio - round(ratio)) > 1e-9 * ratio:
        raise InputError(
            f"{owner}: dt={cfg.dt!r} must divide {JUDGE_RECORD_DT} (the spacing of the landing judge's records)"
        )
    return randomized, task, cfg


class LandingJudge:
    """Whether episodes ended on the small cycle, judged as the evaluation harness judges it
    (:func:`flutter_gym.evaluation.episodes.small_lco_amplitude`): from each lane's final state
    the load factor ramps back to 1 at the g-onset limit, then level flight, ``LEVEL_TIME`` tau
    in all, through the batched RK4 kernel with the lane's own coefficients; the amplitude is
    ``max |w/h|`` over the last ``JUDGE_WINDOW`` tau of the records (every ``JUDGE_RECORD_DT``),
    and the lane landed when it is below ``SMALL_LCO_THRESHOLD``."""

    def __init__(self, cfg: EnvConfig) -> None:
        self.cfg = cfg
        self.n = cfg.params.n_modes
        self.nsteps = max(1, math.ceil(LEVEL_TIME / cfg.dt - 1e-9))
        self.rec_every = int(round(JUDGE_RECORD_DT / cfg.dt))
        self.n_rec = self.nsteps // self.rec_every + 1
        t = cfg.dt * self.rec_every * np.arange(self.n_rec)
        self.tail = np.flatnonzero(t >= t[-1] - JUDGE_WINDOW)
        # the rows a finished run must reach for its tail to be whole
        self.sensor = np.asarray(coefficients(cfg.params).sensor)  # shared by every lane (BatchCore checks)
        self.rate = cfg.rate_per_tau
        self.ag = cfg.params.ag_over_v0sq

    def descent(self, n_final: float) -> Maneuver:
        """The ramp from ``n_final`` back to level flight at the g-onset limit (the harness's)."""
        if n_final == 1.0:
            return ConstantPullUp(1.0)
        return ScheduledPullUp((0.0, max(abs(n_final - 1.0) / self.rate, 1e-3)), (n_final, 1.0))

    def amplitude(self, core: BatchCore, idx: np.ndarray) -> np.ndarray:
        """The judged amplitude of lanes ``idx`` of ``core`` from their current state (inf
        for a non-finite state or a judge flight that diverged)."""
        idx = np.asarray(idx, dtype=np.int64)
        out = np.full(idx.size, np.inf)
        x, nload = core.x[idx], core.nload[idx]
        ok = np.all(np.isfinite(x), axis=1) & np.isfinite(nload)
        lanes = idx[ok]
        b = lanes.size
        if b == 0:
            return out
        kinds, tabs = encode_maneuvers([self.descent(float(v)) for v in nload[ok]], [self.ag] * b)
        coefs = core.coefs[lanes] if core.per_lane else np.tile(core.coef, (b, 1))
        rec = np.empty((b, self.n_rec, core.nx))
        done = np.empty(b, dtype=np.int64)
        mod = core.mod
        x0 = np.ascontiguousarray(x[ok])
        if b == 1:  # the single-trajectory kernel: the batch's arithmetic, bit for bit
            done[0] = mod.integrate_single(
                coefs[0], kinds[0], tabs[0], x0[0], 0.0, self.cfg.dt, self.nsteps, self.rec_every, rec[0]
            )
        else:
            batch = mod.integrate_batch if b > kernels.BLOCK else mod.integrate_batch_serial
            batch(coefs, kinds, tabs, x0, 0.0, self.cfg.dt, self.nsteps, self.rec_every, rec, done)
        w = rec[:, self.tail, : self.n] @ self.sensor
        amp = np.max(np.abs(w), axis=1)
        amp[(done < self.nsteps) | ~np.isfinite(amp)] = np.inf
        out[ok] = amp
        return out


class LandingLanes(ContextLanes):
    """Per-lane contexts, noise tables and starts on the large cycle of the drawn condition:
    a uniformly drawn sample of one period of the base case's large cycle (level flight from
    ``a_1' = 1`` at the features' nominal values, lam 150, Rx -3 pi^2, P 0, with the env's
    panel), then ``transient`` tau of level flight at the drawn condition."""

    def __init__(self, task: RandomizedTask, cfg: EnvConfig, core: BatchCore) -> None:
        super().__init__(task, cfg, core)
        nominal = np.array([f.default for f in CONTEXT_FEATURES])
        self.seed_cycle = attractor_samples(params_of(cfg.params, nominal), cfg.dt, "large_lco")

    def _start(self, rng: np.random.Generator) -> np.ndarray:
        """A uniformly drawn sample of the base case's large cycle."""
        return self.seed_cycle[int(rng.integers(self.seed_cycle.shape[0]))]


class PanelFlutterPullUpLandingEnv(PanelFlutterPullUpRandomizedEnv):
    """Land the panel on its small limit cycle in a pull-up whose flight condition is known to a few per cent.

    ## Description
    Sipcic & Morino (1991), Eq. 20 (``docs/model.md``), in the base case of
    ``PanelFlutterPullUp-v0`` (``Rx = -3 pi^2, P = 0``), where level flight has a large
    snap-through limit cycle and a small one. Every episode draws a hidden flight condition
    (``lam``, ``rx_over_pi2``, ``pressure``) from ``np_random`` and starts on the large cycle
    of that condition. In the maneuver window the agent commands the load factor; it must
    deliver the turn and leave the panel on the small cycle; then it flies level. At the end
    the env's own kernel judges on which cycle the panel stays and pays for a landing.

    ## Action Space
    ``Box(-1, 1, (1,), float32)``: ``n_cmd = n_min + (a + 1)/2 (n_max - n_min)`` (``[1, 6]``),
    followed at the g-onset limit (15 g/s). Out-of-box actions are clipped.

    ## Observation Space
    ``observation="sensors"`` (default): ``w/h`` and ``(w/h)'/10`` at ``sensor_points``
    (``z/a = 0.25, 0.5, 0.75``) with Gaussian noise of ``sensor_noise`` (observation units,
    truncated at 5 sigma), then the load factor, the turn progress and the time left (10
    float32). ``observation="full"``: the scaled modal state instead. ``context_in_obs=True``
    appends the context, scaled to ``[-1, 1]`` over its ranges (0 for a fixed feature).

    ## Rewards
    The per-step terms of ``PanelFlutterPullUp-v0`` plus, at the episode's truncation, the
    **limit-cycle character** ``limit_cycle = w_limit_cycle`` if the panel landed, else 0.
    Landed: from the final state the load factor ramps back to 1 at the g-onset limit, then
    level flight, 30 tau in all, through the env's kernel in the episode's condition;
    ``max |w/h|`` at the sensor over the last 5 tau below 0.5 (the evaluation harness's
    "small LCO"). The terms are in ``info["reward_terms"]`` and sum to the reward.

    ## Starting State
    A uniformly drawn sample of one period of the large cycle at ``lam = 150, Rx = -3 pi^2,
    P = 0`` (reached from ``a_1' = 1``), then ``transient`` tau of level flight in the drawn
    condition: its large cycle at a random phase. ``reset(options={"context": [lam,
    rx_over_pi2, pressure]})`` flies a given condition.

    ## Episode End
    Terminated at the structural limit or on divergence (not landed); truncated after
    ``window + coast_window`` (500 steps by default) or the env's own ``max_episode_steps``
    (at most that; the landing is judged there too). The last step's info holds
    ``"landed"`` and ``"landing_amplitude"``; every step's ``"panel_state"`` and ``"context"``.
    ``gym.make(..., max_episode_steps=k)``'s ``TimeLimit`` ends an episode unjudged.

    ## Arguments
    Those of ``PanelFlutterPullUp-v0`` but ``start`` and ``preset`` (``required_turn``,
    ``coast_window``, ...), plus ``window`` (40 tau; alias ``maneuver_window``),
    ``lam_range`` ([147, 153]), ``rx_over_pi2_range`` ([-3, -3]), ``pressure_range`` ([0, 0])
    (equal ends fix a feature), ``sensor_noise`` (0.01), ``context_in_obs`` (False),
    ``transient`` (20 tau), ``w_limit_cycle`` (50), ``lam_scale`` (1: the flown ``lam`` is the
    drawn one times this, for model-error studies) and ``params`` (the panel, a
    ``PanelParams`` whose ``lam``, ``rx`` and ``pressure`` are drawn). Bad values raise
    ``ValueError``, unknown names :class:`UnknownKeywordError` (a ``ValueError`` and a
    ``TypeError``), each naming the argument.

    ## Vectorized environment
    ``gym.make_vec(..., num_envs=K)``: K lanes in one kernel call, judged at their ends in one
    batched call; lane i equals a scalar env reset with ``seed + i``, bit for bit.
    ``info["landed"]`` and ``info["landing_amplitude"]`` are masked (``"_landed"``) to the
    lanes that ended in the step.
    ``make_sb3_vec_env(K, env_id="PanelFlutterPullUpLanding-v0")`` wraps it for SB3.

    ## Version History
    * v0: initial version.
    """

    _lanes_cls = LandingLanes

    def _parse_task(self, kwargs: dict[str, Any]) -> tuple[RandomizedTask, EnvConfig]:
        randomized, self.landing, cfg = parse_landing(kwargs, type(self).__name__)
        return randomized, cfg

    def __init__(self, render_mode: str | None = None, max_episode_steps: int | None = None, **kwargs: Any) -> None:
        super().__init__(render_mode=render_mode, max_episode_steps=max_episode_steps, **kwargs)
        self._judge = LandingJudge(self.cfg)
        self._lane0 = np.zeros(1, dtype=np.int64)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        obs, info = super().reset(seed=seed, options=options)
        info["reward_terms"]["limit_cycle"] = 0.0
        return obs, info

    def step(self, action: Any):
        obs, reward, terminated, truncated, info = PanelFlutterPullUpEnv.step(self, action)
        terms = info["reward_terms"]
        if not (terminated or truncated):
            terms["limit_cycle"] = 0.0
            return obs, reward, terminated, truncated, info
        amp = math.inf if terminated else float(self._judge.amplitude(self._core, self._lane0)[0])
        landed = amp < SMALL_LCO_THRESHOLD
        term = self.landing.w_limit_cycle if landed else 0.0
        terms["limit_cycle"] = term
        info["landed"] = landed
        info["landing_amplitude"] = amp
        return obs, reward + term, terminated, truncated, info


class PanelFlutterPullUpLandingVectorEnv(PanelFlutterPullUpRandomizedVectorEnv):
    """The native vector twin of ``PanelFlutterPullUpLanding-v0`` (see
    :class:`PanelFlutterPullUpLandingEnv`): lane i equals a scalar env reset with ``seed + i``,
    bit for bit; lanes that end in a step are judged in one batched kernel call."""

    _lanes_cls = LandingLanes

    def _parse_task(self, kwargs: dict[str, Any]) -> tuple[RandomizedTask, EnvConfig]:
        randomized, self.landing, cfg = parse_landing(kwargs, type(self).__name__)
        return randomized, cfg

    def __init__(
        self,
        num_envs: int = 1,
        max_episode_steps: int | None = None,
        render_mode: str | None = None,
        parallel: bool | str = "auto",
        **kwargs: Any,
    ) -> None:
        super().__init__(num_envs, max_episode_steps, render_mode, parallel, **kwargs)
        self.judge = LandingJudge(self.cfg)

    def reset(self, *, seed: int | list[int | None] | None = None, options: dict[str, Any] | None = None):
        obs, info = super().reset(seed=seed, options=options)
        terms = info["reward_terms"]
        terms["limit_cycle"] = np.zeros(self.num_envs)
        terms["_limit_cycle"] = info["_reward_terms"]
        return obs, info

    def landing_outcome(
        self, terminated: np.ndarray, truncated: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(limit_cycle term, landed, amplitude)`` of every lane (K,) after a step, judged
        for the lanes that were truncated (a terminated lane has not landed, amplitude inf;
        a lane still flying gets term 0)."""
        ended = terminated | truncated
        amp = np.full(self.num_envs, np.inf)
        judged = np.flatnonzero(truncated & ~terminated)
        if judged.size:
            amp[judged] = self.judge.amplitude(self.core, judged)
        landed = amp < SMALL_LCO_THRESHOLD
        term = np.where(ended & landed, self.landing.w_limit_cycle, 0.0)
        return term, landed, amp

    def step(self, actions: Any):
        obs, reward, terminated, truncated, info = super().step(actions)
        terms = info["reward_terms"]
        ended = terminated | truncated
        if ended.any():
            term, landed, amp = self.landing_outcome(terminated, truncated)
            reward = reward + term
            info["landed"] = landed
            info["_landed"] = ended
            info["landing_amplitude"] = amp
            info["_landing_amplitude"] = ended
        else:
            term = np.zeros(self.num_envs)
        terms["limit_cycle"] = term
        terms["_limit_cycle"] = info["_reward_terms"]
        return obs, reward, terminated, truncated, info
