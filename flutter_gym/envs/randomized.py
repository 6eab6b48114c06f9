"""``PanelFlutterPullUpRandomized-v1``: the pull-up task over randomized flight conditions.

Every episode draws a hidden context (``lam``, ``rx_over_pi2``, ``pressure``; see
:mod:`flutter_gym.envs.context`) from the env's ``np_random``, starts the panel from a
random state, flies ``transient`` tau of level flight (the panel settles on whatever
attractor that context has: fixed point, small or large limit cycle, chaos) and then runs
the task of ``PanelFlutterPullUp-v0`` unchanged (reward, windows, termination). The agent
sees sensors (``w/h`` and ``(w/h)'/10`` at three chord stations) with Gaussian noise,
the load factor, the turn progress and the time left; the context is in
``info["context"]`` and, with ``context_in_obs=True``, appended to the observation.

The draws of one episode, in order, all from the env's generator: the context (three
uniforms), the random initial state, the noise table of the episode. The transient runs
through the batched RK4 kernel (bit-identical for one lane or many), so lane i of the
vector env equals a scalar env reset with ``seed + i``, context included.

The versions of the task (``-v1``, ``-v0``: their context boxes) are in the Version History
of :class:`PanelFlutterPullUpRandomizedEnv`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.vector.utils import batch_space

from .. import kernels
from ..maneuvers import ConstantPullUp, encode_maneuvers
from ..params import PanelParams, coefficients
from ..validation import InputError, flag, positive
from .config import EnvConfig
from .context import NAMES, ContextBox, context_dict, params_of
from .core import BatchCore, observation_bounds, start_state
from .panel_env import PanelFlutterPullUpEnv, parse_config
from .registration import RANDOMIZED_ENV_ID
from .vector_env import PanelFlutterPullUpVectorEnv

__all__ = [
    "RANDOMIZED_ENV_ID",
    "ContextLanes",
    "PanelFlutterPullUpRandomizedEnv",
    "PanelFlutterPullUpRandomizedVectorEnv",
    "RandomizedTask",
    "parse_randomized",
]

#: Default sensor noise: standard deviation in observation units (w/h, (w/h)'/10).
SENSOR_NOISE = 0.02
#: The noise is a Gaussian truncated at this many standard deviations (bounded observations).
NOISE_TRUNCATION = 5.0
#: Default level-flight transient (tau) before the episode.
TRANSIENT = 30.0
#: Keyword arguments of the randomized task on top of ``PanelFlutterPullUp-v0``'s.
TASK_KEYS = (
    "lam_range",
    "rx_over_pi2_range",
    "pressure_range",
    "sensor_noise",
    "context_in_obs",
    "transient",
    "lam_scale",
)


@dataclass(frozen=True)
class RandomizedTask:
    """What the randomized task adds: the context box, sensor noise, the transient."""

    box: ContextBox
    sensor_noise: float = SENSOR_NOISE
    context_in_obs: bool = False
    transient: float = TRANSIENT
    lam_scale: float = 1.0


def parse_randomized(
    kwargs: dict[str, Any], owner: str = "PanelFlutterPullUpRandomizedEnv"
) -> tuple[RandomizedTask, EnvConfig]:
    """Split ``gym.make`` keywords into the randomized task and the base :class:`EnvConfig`
    (``observation="sensors"`` by default; ``start`` is the transient's and cannot be set)."""
    kw = dict(kwargs)
    if "start" in kw:
        raise InputError(
            f"{owner}: start cannot be set: every episode starts from a random state after "
            f"a level-flight transient (set transient=...)"
        )
    context_in_obs = flag(f"{owner}: context_in_obs", kw.pop("context_in_obs", False))
    box = ContextBox.from_ranges(
        owner, kw.pop("lam_range", None), kw.pop("rx_over_pi2_range", None), kw.pop("pressure_range", None)
    )
    task = RandomizedTask(
        box=box,
        sensor_noise=positive(f"{owner}: sensor_noise", kw.pop("sensor_noise", SENSOR_NOISE), allow_zero=True),
        context_in_obs=context_in_obs,
        transient=positive(f"{owner}: transient", kw.pop("transient", TRANSIENT), allow_zero=True),
        lam_scale=positive(f"{owner}: lam_scale", kw.pop("lam_scale", 1.0)),
    )
    kw.setdefault("observation", "sensors")
    base = kw.pop("params", PanelParams())
    if not isinstance(base, PanelParams):
        raise InputError(
            f"{owner}: params (the panel; its lam, rx and pressure are drawn) must be a PanelParams, got {base!r}"
        )
    # validate dt etc. at the stiffest corner of the box, then use the nominal context
    parse_config({**kw, "params": params_of(base, box.high, task.lam_scale)})
    cfg = parse_config({**kw, "params": params_of(base, box.nominal), "start": "random"})
    steps = task.transient / cfg.dt
    if task.transient > 0.0 and abs(steps - round(steps)) > 1e-9 * steps:
        raise InputError(f"{owner}: transient={task.transient!r} must be a whole multiple of dt={cfg.dt!r}")
    return task, cfg


class ContextLanes:
    """Per-lane contexts, noise tables and transients of a ``per_lane`` :class:`BatchCore`."""

    def __init__(self, task: RandomizedTask, cfg: EnvConfig, core: BatchCore) -> None:
        self.task = task
        self.cfg = cfg
        self.core = core
        b = core.num
        self.contexts = np.tile(task.box.nominal, (b, 1))
        self.width = core.obs_dim
        self.noise = np.zeros((b, cfg.episode_steps + 1, self.width), dtype=np.float32)
        self._lanes = np.arange(b)
        self._nsteps = int(round(task.transient / cfg.dt))
        self._kinds, self._tabs = encode_maneuvers([ConstantPullUp(1.0)], [cfg.params.ag_over_v0sq])
        self._base = cfg.params
        self.obs_dim = core.obs_dim + (len(NAMES) if task.context_in_obs else 0)
        self._ctx_obs = np.zeros((b, len(NAMES)), dtype=np.float32)

    def observation_space_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Bounds: the kernel's, the sensor part widened by the truncated noise, then the
        context in [-1, 1] when it is observed."""
        low, high = observation_bounds(self.cfg, self.core.k_state)
        pad = NOISE_TRUNCATION * self.task.sensor_noise
        low[: self.core.k_state] -= pad
        high[: self.core.k_state] += pad
        if self.task.context_in_obs:
            low = np.concatenate((low, -np.ones(len(NAMES), dtype=np.float32)))
            high = np.concatenate((high, np.ones(len(NAMES), dtype=np.float32)))
        return low.astype(np.float32), high.astype(np.float32)

    def params(self, i: int) -> PanelParams:
        """The flight condition lane i flies now."""
        return params_of(self._base, self.contexts[i], self.task.lam_scale)

    def context(self, i: int) -> dict[str, float]:
        return context_dict(self.contexts[i], self.task.lam_scale)

    def reset(self, idx: np.ndarray, rngs: list[np.random.Generator], forced: np.ndarray | None = None) -> None:
        """Start episodes on lanes ``idx`` (rngs[i] draws lane i's context, start and noise;
        ``forced`` (len(idx), 3) replaces the drawn contexts, the draws still being made)."""
        idx = np.asarray(idx, dtype=np.int64)
        if idx.size == 0:
            return
        core, task, cfg = self.core, self.task, self.cfg
        x0s = np.empty((idx.size, core.nx))
        ks = core.k_state
        for j, i in enumerate(idx):
            rng = rngs[i]
            ctx = task.box.draw(rng)
            self.contexts[i] = ctx if forced is None else forced[j]
            core.set_lane_coefficients(int(i), kernels.pack(coefficients(self.params(int(i)))))
            x0s[j] = self._start(rng)
            z = rng.standard_normal((cfg.episode_steps + 1, ks))
            np.clip(z, -NOISE_TRUNCATION, NOISE_TRUNCATION, out=z)
            self.noise[i, :, :ks] = z * task.sensor_noise
        if self._nsteps:
            x0s = self._transient(idx, x0s)
        for j, i in enumerate(idx):
            core.reset_lane(int(i), x0s[j])
        if task.context_in_obs:
            self._ctx_obs[idx] = task.box.normalized(self.contexts[idx]).astype(np.float32)

    def _start(self, rng: np.random.Generator) -> np.ndarray:
        """A lane's state before the transient, drawn from its generator."""
        return start_state(self.cfg, rng, "random")

    def _transient(self, idx: np.ndarray, x0s: np.ndarray) -> np.ndarray:
        mod = self.core.mod
        b = idx.size
        out = np.empty((b, 2, self.core.nx))
        done = np.empty(b, dtype=np.int64)
        if b == 1:  # the single-trajectory kernel: the batch's arithmetic, bit for bit
            done[0] = mod.integrate_single(
                self.core.coefs[idx[0]],
                self._kinds[0],
                self._tabs[0],
                x0s[0],
                0.0,
                self.cfg.dt,
                self._nsteps,
                self._nsteps,
                out[0],
            )
        else:
            batch = mod.integrate_batch if b > kernels.BLOCK else mod.integrate_batch_serial
            batch(
                self.core.coefs[idx],
                np.repeat(self._kinds, b),
                np.repeat(self._tabs, b, axis=0),
                x0s,
                0.0,
                self.cfg.dt,
                self._nsteps,
                self._nsteps,
                out,
                done,
            )
        bad = done < self._nsteps
        if np.any(bad):
            j = int(np.flatnonzero(bad)[0])
            raise RuntimeError(
                f"{RANDOMIZED_ENV_ID}: the level-flight transient diverged in context "
                f"{self.context(int(idx[j]))}; narrow the context box or reduce dt"
            )
        return out[:, 1].copy()

    def observe(self) -> np.ndarray:
        """Observations of all lanes (fresh float32 array): the kernel's plus each lane's
        noise row for its current step, then the context when it is observed."""
        core = self.core
        k = core.book[:, kernels.layout.BOOK_K].astype(np.int64)
        np.minimum(k, self.noise.shape[1] - 1, out=k)
        obs = core.obs + self.noise[self._lanes, k]
        if self.task.context_in_obs:
            obs = np.concatenate((obs, self._ctx_obs), axis=1)
        return obs


class PanelFlutterPullUpRandomizedEnv(PanelFlutterPullUpEnv):
    """The pull-up task over hidden, randomized flight conditions, observed through noisy sensors.

    ## Description
    ``PanelFlutterPullUp-v0``'s task (its reward, windows, turn and termination unchanged) in
    a flight condition drawn anew in every episode and hidden from the agent: the context
    ``(lam, rx_over_pi2, pressure)``, each feature uniform within its bounds
    (:mod:`flutter_gym.envs.context`). The default box gives level flight every response
    class the panel has (fixed point, small or large limit cycle, chaos); how hard to pull
    depends on the hidden condition, since a pull-up loads the panel like a static pressure.

    ## Action Space
    As ``PanelFlutterPullUp-v0``: ``Box(-1, 1, (1,), float32)``, the commanded load factor
    ``n in [n_min, n_max]`` followed at the g-onset limit.

    ## Observation Space
    ``observation="sensors"`` by default: ``w/h`` and ``(w/h)'/10`` at ``sensor_points``
    (``z/a = 0.25, 0.5, 0.75``) with Gaussian noise of standard deviation ``sensor_noise``
    (0.02, observation units, truncated at 5 sigma), then the load factor, the turn progress
    and the time left (``2N + 4`` components). ``context_in_obs=True`` appends the context,
    scaled to ``[-1, 1]`` over the box (for privileged critics or studies).

    ## Rewards
    As ``PanelFlutterPullUp-v0`` (deflection, chaos, effort, turn, termination; the terms in
    ``info["reward_terms"]``).

    ## Starting State
    At ``reset`` the env draws the context, then a random state (``a_r ~ U(-0.5, 0.5)/r^2``,
    ``a_r' ~ U(-10, 10)/r^2``), and flies ``transient`` tau (30) of level flight through the
    batched kernel: the episode starts on whatever attractor that context has.
    ``reset(options={"context": [lam, rx_over_pi2, pressure]})`` flies a given context (the
    draws are still made). ``info["context"]`` holds the flown context.

    ## Episode End
    As ``PanelFlutterPullUp-v0``: terminated at the structural limit or on divergence,
    truncated after the maneuver and coast windows (300 steps) or ``max_episode_steps``.

    ## Arguments
    Those of ``PanelFlutterPullUp-v0`` (``observation`` defaults to ``"sensors"``; ``start``
    is not allowed; ``params`` is the panel, whose ``lam``, ``rx`` and ``pressure`` are
    drawn), plus ``lam_range`` ([150, 230]), ``rx_over_pi2_range`` ([-4.2, -1.5]),
    ``pressure_range`` ([0, 25]): the context's bounds, each a pair of numbers (equal ends
    fix a feature); ``sensor_noise`` (0.02); ``context_in_obs`` (False); ``transient``
    (30 tau); ``lam_scale`` (1: the flown ``lam`` is the drawn one times this, for
    model-error studies). Each validated (``ValueError`` naming the value).

    ## Vectorized environment
    ``gym.make_vec(..., num_envs=K)``: the native vector env, one coefficient row per lane in
    the same compiled kernel; lane ``i`` equals a scalar env reset with ``seed + i``, context
    included. ``flutter_gym.envs.make_sb3_vec_env(K, randomized=True)`` wraps it for SB3.

    ## Version History
    * v1 (``PanelFlutterPullUpRandomized-v1``, flutter_gym 0.2.0): the box above, lam 150-230,
      Rx/pi^2 -4.2..-1.5, P 0-25 (pressure-loaded; each response class at least 10 % of the
      draws).
    * v0 (``PanelFlutterPullUpRandomized-v0``, flutter_gym 0.1.0): lam 140-230, Rx/pi^2
      -4.5..-1.5, P 0-10; still registered, with that box as its registered keyword arguments.
    """

    _per_lane = True

    #: The lanes that draw each episode's context and start (a subclass's task may start otherwise).
    _lanes_cls: type[ContextLanes] = ContextLanes

    def _parse_task(self, kwargs: dict[str, Any]) -> tuple[RandomizedTask, EnvConfig]:
        """The randomized task and the base config from the keywords (a subclass adds its own)."""
        return parse_randomized(kwargs, type(self).__name__)

    def __init__(self, render_mode: str | None = None, max_episode_steps: int | None = None, **kwargs: Any) -> None:
        task, cfg = self._parse_task(kwargs)
        base_kwargs = {k: getattr(cfg, k) for k in cfg.__dataclass_fields__}
        super().__init__(render_mode=render_mode, max_episode_steps=max_episode_steps, **base_kwargs)
        self.task = task
        self._lanes = self._lanes_cls(task, self.cfg, self._core)
        self.observation_space = spaces.Box(*self._lanes.observation_space_bounds(), dtype=np.float32)
        self._noise_row = self._lanes.noise[0]
        self._ctx_row = self._lanes._ctx_obs[0]
        self._context: dict[str, float] = self._lanes.context(0)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        gym.Env.reset(self, seed=seed)  # seeds np_random
        forced = None
        if options:
            bad = sorted(set(options) - {"context"})
            if bad:
                raise InputError(f"{type(self).__name__}.reset: unknown option(s) {bad}; allowed: ['context']")
            forced = _forced_context(options["context"], type(self).__name__)
        self._lanes.reset(np.zeros(1, dtype=np.int64), [self.np_random], forced)
        self.params = self._lanes.params(0)
        self._context = self._lanes.context(0)
        self._started = True
        self._hist_len = 0
        info = self._reset_info(self._core.x[0].copy())
        info["context"] = dict(self._context)
        if self.render_mode == "human":
            self.render()
        return self._observation(0), info

    def _observation(self, k: int) -> np.ndarray:
        obs = self._obs_row + self._noise_row[k]  # k <= episode_steps: the table's last row
        if self.task.context_in_obs:
            obs = np.concatenate((obs, self._ctx_row))
        return obs

    # ---- snapshots and pickling -----------------------------------------------------------
    def _bind_views(self) -> None:
        super()._bind_views()
        if hasattr(self, "_lanes"):  # on unpickling: views of the lanes' tables do not survive a copy
            self._noise_row = self._lanes.noise[0]
            self._ctx_row = self._lanes._ctx_obs[0]

    def _snapshot_extra(self) -> tuple[Any, dict[str, Any]]:
        return self._lanes.context(0), _lane_snapshot(self._lanes, 0)

    def _restore_extra(self, state: Any) -> None:
        _restore_lane(self._lanes, 0, state)
        self.params = self._lanes.params(0)
        self._context = self._lanes.context(0)


def _lane_snapshot(lanes: ContextLanes, i: int) -> dict[str, Any]:
    """What lane i's episode adds to a snapshot: its context, noise table and context row."""
    return {
        "context": lanes.contexts[i].copy(),
        "noise": lanes.noise[i].copy(),
        "context_obs": lanes._ctx_obs[i].copy(),
    }


def _restore_lane(lanes: ContextLanes, i: int, state: Any) -> None:
    """Put lane i in the context of ``state`` (coefficients rebuilt as ``ContextLanes.reset`` does)."""
    extra = state.extra
    if not {"context", "noise", "context_obs"} <= set(extra):
        raise InputError(f"{RANDOMIZED_ENV_ID}.set_state: the snapshot has no context (taken from another env?)")
    if np.shape(extra["noise"]) != lanes.noise.shape[1:]:
        raise InputError(
            f"{RANDOMIZED_ENV_ID}.set_state: snapshot noise has shape {np.shape(extra['noise'])}, "
            f"this env needs {lanes.noise.shape[1:]}"
        )
    lanes.contexts[i] = extra["context"]
    lanes.core.set_lane_coefficients(int(i), kernels.pack(coefficients(lanes.params(int(i)))))
    lanes.noise[i] = extra["noise"]
    lanes._ctx_obs[i] = extra["context_obs"]


def _forced_context(value: Any, owner: str) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=np.float64).reshape(-1, len(NAMES))
    except (TypeError, ValueError):
        raise InputError(
            f"{owner}.reset: options['context'] must be [lam, rx_over_pi2, pressure], got {value!r}"
        ) from None
    if not np.all(np.isfinite(arr)) or np.any(arr[:, 0] < 0.0):
        raise InputError(f"{owner}.reset: options['context'] must be finite with lam >= 0, got {value!r}")
    return arr


class PanelFlutterPullUpRandomizedVectorEnv(PanelFlutterPullUpVectorEnv):
    """The native vector twin of ``PanelFlutterPullUpRandomized-v1`` (and ``-v0``): K lanes, each with its
    own context, stepped by one call of ``env_step_lanes``. Lane i equals a scalar env reset
    with ``seed + i``, bit for bit, context included. ``reset(options={"context": (K, 3)})``
    forces the lanes' contexts (with ``reset_mask``: one row per masked lane)."""

    _per_lane = True
    #: The lanes that draw each episode's context and start (a subclass's task may start otherwise).
    _lanes_cls: type[ContextLanes] = ContextLanes

    def _parse_task(self, kwargs: dict[str, Any]) -> tuple[RandomizedTask, EnvConfig]:
        """The randomized task and the base config from the keywords (a subclass adds its own)."""
        return parse_randomized(kwargs, type(self).__name__)

    def __init__(
        self,
        num_envs: int = 1,
        max_episode_steps: int | None = None,
        render_mode: str | None = None,
        parallel: bool | str = "auto",
        **kwargs: Any,
    ) -> None:
        task, cfg = self._parse_task(kwargs)
        base_kwargs = {k: getattr(cfg, k) for k in cfg.__dataclass_fields__}
        super().__init__(num_envs, max_episode_steps, render_mode, parallel, **base_kwargs)
        self.task = task
        self.lanes = self._lanes_cls(task, self.cfg, self.core)
        low, high = self.lanes.observation_space_bounds()
        self.single_observation_space = spaces.Box(low, high, dtype=np.float32)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self._forced: np.ndarray | None = None

    def reset(self, *, seed: int | list[int | None] | None = None, options: dict[str, Any] | None = None):
        options = dict(options or {})
        self._forced = None
        if "context" in options:
            self._forced = _forced_context(options.pop("context"), type(self).__name__)
        if "start" in options:
            raise InputError(
                f"{type(self).__name__}.reset: unknown option(s) ['start']; allowed: ['context', 'reset_mask']"
            )
        obs, info = super().reset(seed=seed, options=options or None)
        self._forced = None
        info["context"] = self._context_info()
        info["_context"] = info["_time"]
        return obs, info

    def _reset_lanes(self, idx: np.ndarray, start: str | None = None) -> None:
        forced = self._forced
        if forced is not None and forced.shape[0] != len(idx):
            raise InputError(
                f"{type(self).__name__}.reset: options['context'] needs {len(idx)} rows "
                f"(one per lane reset), got {forced.shape[0]}"
            )
        self.lanes.reset(np.asarray(idx), self._rngs, forced)

    def _observations(self) -> np.ndarray:
        return self.lanes.observe()

    def _context_info(self) -> dict[str, np.ndarray]:
        c = self.lanes.contexts
        return {
            "lam": c[:, 0] * self.task.lam_scale,
            "rx": c[:, 1] * math.pi**2,
            "rx_over_pi2": c[:, 1].copy(),
            "pressure": c[:, 2].copy(),
        }

    def step(self, actions: Any):
        obs, reward, terminated, truncated, info = super().step(actions)
        info["context"] = self._context_info()
        info["_context"] = info["_time"]
        return obs, reward, terminated, truncated, info

    def _lane_extra(self, i: int) -> tuple[Any, dict[str, Any]]:
        return self.lanes.context(i), _lane_snapshot(self.lanes, i)

    def _restore_lane_extra(self, i: int, state: Any) -> None:
        _restore_lane(self.lanes, i, state)
