"""The native vector twin of ``PanelFlutterPullUp-v0``: K panels, one kernel call per step."""

from __future__ import annotations

from functools import lru_cache
from typing import Any, overload

import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from ..kernels.arrays import in_unit_box
from ..kernels.layout import (
    BOOK_CHAOS,
    BOOK_IMPULSE,
    BOOK_K,
    ST_LYAPUNOV_STEP,
    ST_PROGRESS,
    ST_REASON,
    ST_REWARD,
    ST_TERMINATED,
    ST_TERMS,
    ST_TRUNCATED,
    ST_W2_MEAN,
    ST_W_MAX,
    ST_W_MIN,
)
from ..params import coefficients
from ..validation import InputError, integer
from .core import RECORD_SPACING, BatchCore, check_parallel, episode_limit, observation_bounds, start_state
from .panel_env import parse_config
from .rendering import LaneVideo
from .rewards import TERM_NAMES
from .snapshot import EnvSnapshot, restore_rng, rng_state

__all__ = ["PanelFlutterPullUpVectorEnv", "check_actions", "lane_seeds"]

#: info["reason"] by status code (0 ok, 1 diverged, 2 structural limit, 3 time limit).
REASON_NAMES = np.array(["", "diverged", "structural_limit", "time_limit"], dtype=object)


#: Action dtypes the compiled box check takes as they are.
_NATIVE_FLOATS = (np.dtype(np.float32), np.dtype(np.float64))


def check_actions(actions: Any, num: int) -> np.ndarray:
    """Actions (num,) in [-1, 1] (clipped) from shape (num, 1) (or (num,)); NaN/inf or
    another shape raise ``ValueError``. A native float32/float64 array is used as it is (no
    copy); other dtypes (float16, longdouble, big-endian, ints) are converted to float64."""
    if type(actions) is np.ndarray and actions.dtype in _NATIVE_FLOATS:
        a = actions
    else:
        try:
            a = np.asarray(actions, dtype=np.float64)
        except (TypeError, ValueError):
            raise InputError(
                f"PanelFlutterPullUpVectorEnv: actions must be a float array of shape ({num}, 1), got {actions!r}"
            ) from None
    if a.shape == (num, 1):
        a = a[:, 0]
    elif a.shape != (num,):
        raise InputError(f"PanelFlutterPullUpVectorEnv: actions must have shape ({num}, 1), got shape {a.shape}")
    if not in_unit_box(a):
        if not np.all(np.isfinite(a)):
            raise InputError(f"PanelFlutterPullUpVectorEnv: actions must be finite, got {a[~np.isfinite(a)]!r}")
        a = np.clip(a, -1.0, 1.0)
    return a


def lane_seeds(seed: int | list[int | None] | None, num: int) -> list[int | None]:
    """Per-lane seeds as SyncVectorEnv assigns them: ``seed + i``."""
    if seed is None:
        return [None] * num
    if isinstance(seed, (int, np.integer)):
        return [int(seed) + i for i in range(num)]
    seeds = list(seed)
    if len(seeds) != num:
        raise InputError(f"PanelFlutterPullUpVectorEnv: need {num} seeds, got {len(seeds)}")
    return seeds


class PanelFlutterPullUpVectorEnv(VectorEnv):
    """``num_envs`` copies of :class:`~flutter_gym.envs.PanelFlutterPullUpEnv` stepped by one
    call of the same compiled kernel (``env_step``, or with ``num_envs > 16``
    ``env_step_parallel``, numba threads over blocks of 16 panels: ``parallel="auto"``
    (default) takes whichever has been faster in this run, ``True`` / ``False`` force one;
    the numbers are the same). NEXT_STEP autoreset: the step after a lane ends
    resets it (its action ignored, reward 0). Its own time limit: ``max_episode_steps``
    (default and maximum the episode length; a larger value raises ``ValueError``).
    ``render_mode="rgb_array"``: ``render()`` draws every lane, lane 0 first. ``get_state(i)`` /
    ``set_state(i, s)``: snapshots per lane. Lane i equals a scalar env reset with
    ``seed + i``, bit for bit. Keyword arguments as the scalar env.
    """

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": ["rgb_array"], "render_fps": 30}
    #: One coefficient row per lane (subclasses whose episodes change the flight condition).
    _per_lane = False

    def __init__(
        self,
        num_envs: int = 1,
        max_episode_steps: int | None = None,
        render_mode: str | None = None,
        parallel: bool | str = "auto",
        **kwargs: Any,
    ) -> None:
        num_envs = integer("PanelFlutterPullUpVectorEnv: num_envs", num_envs, minimum=1)
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise InputError(
                f"PanelFlutterPullUpVectorEnv: render_mode must be None or one of {self.metadata['render_modes']} "
                f"(lane 0 is drawn), got {render_mode!r}"
            )
        self.cfg = cfg = parse_config(kwargs)
        self.params = cfg.params
        self.num_envs = int(num_envs)
        self.render_mode = render_mode
        check_parallel(parallel, "PanelFlutterPullUpVectorEnv")
        episode_limit(cfg, max_episode_steps, "PanelFlutterPullUpVectorEnv")
        self.core = core = BatchCore(cfg, self.num_envs, max_episode_steps, parallel, per_lane=self._per_lane)
        low, high = observation_bounds(cfg, core.k_state)
        self.single_observation_space = spaces.Box(low, high, dtype=np.float32)
        self.single_action_space = spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._rngs: list[np.random.Generator] = []
        self._autoreset = np.zeros(self.num_envs, dtype=bool)
        self._sensor = np.asarray(coefficients(cfg.params).sensor)
        self._ones = np.ones(self.num_envs, dtype=bool)
        self._video = LaneVideo(cfg, RECORD_SPACING, core.rec_every, self.num_envs) if render_mode is not None else None

    def reset(self, *, seed: int | list[int | None] | None = None, options: dict[str, Any] | None = None):
        seeds = lane_seeds(seed, self.num_envs)
        if isinstance(seed, (int, np.integer)) or seed is None:
            self._np_random, self._np_random_seed = seeding.np_random(seed)
        start = None
        mask = self._ones
        if options:
            bad = sorted(set(options) - {"start", "reset_mask"})
            if bad:
                raise InputError(
                    f"PanelFlutterPullUpVectorEnv.reset: unknown option(s) {bad}; allowed: ['reset_mask', 'start']"
                )
            start = options.get("start")
            if "reset_mask" in options:
                mask = np.asarray(options["reset_mask"])
                if mask.dtype != np.bool_ or mask.shape != (self.num_envs,):
                    raise InputError(
                        f"PanelFlutterPullUpVectorEnv.reset: reset_mask must be a bool array of shape "
                        f"({self.num_envs},), got dtype {mask.dtype} and shape {mask.shape}"
                    )
                if not self._rngs and not mask.all():
                    raise InputError(
                        "PanelFlutterPullUpVectorEnv.reset: the first reset must reset every lane (reset_mask all True)"
                    )
        if not self._rngs:
            self._rngs = [seeding.np_random(s)[0] for s in seeds]
        idx = np.flatnonzero(mask)
        for i in idx:
            if seed is not None or len(self._rngs) != self.num_envs:
                self._rngs[i] = seeding.np_random(seeds[i])[0]
        self._reset_lanes(idx, start)
        self._autoreset[mask] = False
        if self._video is not None:
            self._video.clear(mask)
        return self._observations(), self._reset_info()

    def _reset_lanes(self, idx: np.ndarray, start: str | None = None) -> None:
        """Start new episodes on lanes ``idx``, each from its own generator."""
        for i in idx:
            self.core.reset_lane(int(i), start_state(self.cfg, self._rngs[i], start))

    def _observations(self) -> np.ndarray:
        """The observations of all lanes (a fresh array)."""
        return self.core.obs.copy()

    def _reset_info(self) -> dict[str, Any]:
        core = self.core
        b = self.num_envs
        w0 = core.x[:, : self.cfg.params.n_modes] @ self._sensor
        info: dict[str, Any] = {
            "panel_state": core.x.copy(),
            "load_factor": core.nload.copy(),
            "turn_progress": np.zeros(b),
            "turn_impulse": np.zeros(b),
            "reward_terms": {name: np.zeros(b) for name in TERM_NAMES},
            "w_min": w0,
            "w_max": w0.copy(),
            "w_mean_square": w0 * w0,
            "chaos": np.zeros(b),
            "lyapunov_step": np.zeros(b),
            "time": np.zeros(b),
            "reason": REASON_NAMES[np.zeros(b, dtype=np.int64)],
        }
        return _with_masks(info, self._ones)

    def step(self, actions: Any):
        if not self._rngs:
            raise RuntimeError("PanelFlutterPullUpVectorEnv: call reset() before step()")
        a = check_actions(actions, self.num_envs)
        core = self.core
        core.step(a)
        # one fresh copy of the kernel's outputs; reward and info are its (contiguous) rows
        st = core.stats.T.copy()
        book = core.book.T.copy()
        reward = st[ST_REWARD]
        terminated = st[ST_TERMINATED] > 0.5
        truncated = st[ST_TRUNCATED] > 0.5
        info: dict[str, Any] = {
            "panel_state": core.x.copy(),
            "load_factor": core.nload.copy(),
            "turn_progress": st[ST_PROGRESS],
            "turn_impulse": book[BOOK_IMPULSE],
            "reward_terms": dict(zip(TERM_NAMES, st[ST_TERMS], strict=True)),
            "w_min": st[ST_W_MIN],
            "w_max": st[ST_W_MAX],
            "w_mean_square": st[ST_W2_MEAN],
            "chaos": book[BOOK_CHAOS],
            "lyapunov_step": st[ST_LYAPUNOV_STEP],
            "time": book[BOOK_K] * self.cfg.control_interval,
            "reason": REASON_NAMES[st[ST_REASON].astype(np.int64)],
        }
        redo = self._autoreset
        if np.count_nonzero(redo):
            # NEXT_STEP autoreset: lanes that ended last step start a new episode now
            # (the integration above of their old state is discarded).
            idx = np.flatnonzero(redo)
            self._reset_lanes(idx)
            x0 = core.x[idx]
            w0 = x0[:, : self.cfg.params.n_modes] @ self._sensor
            reward[idx] = 0.0
            terminated[idx] = False
            truncated[idx] = False
            info["panel_state"][idx] = x0
            info["load_factor"][idx] = 1.0
            info["turn_progress"][idx] = 0.0
            info["turn_impulse"][idx] = 0.0
            for arr in info["reward_terms"].values():
                arr[idx] = 0.0
            info["w_min"][idx] = w0
            info["w_max"][idx] = w0
            info["w_mean_square"][idx] = w0 * w0
            info["chaos"][idx] = 0.0
            info["lyapunov_step"][idx] = 0.0
            info["time"][idx] = 0.0
            info["reason"][idx] = ""
        if self._video is not None:
            self._video.record(core.wrec)
            self._video.clear(redo)
        self._autoreset = terminated | truncated
        return self._observations(), reward, terminated, truncated, _with_masks(info, self._ones)

    def render(self) -> tuple[np.ndarray, ...] | None:
        """The ``rgb_array`` frames of the lanes, lane 0 first (as the scalar env draws
        them; gymnasium's vector ``RecordVideo(record_first_only=True)`` keeps lane 0);
        None without a render_mode."""
        if self._video is None:
            return None
        core = self.core
        return tuple(self._video.frame(i, core.x[i], float(core.nload[i]), core.book[i]) for i in range(self.num_envs))

    # ---- snapshots ------------------------------------------------------------------------
    @overload
    def get_state(self, index: int) -> EnvSnapshot: ...

    @overload
    def get_state(self, index: None = None) -> list[EnvSnapshot]: ...

    def get_state(self, index: int | None = None) -> EnvSnapshot | list[EnvSnapshot]:
        """The snapshot of lane ``index`` (see :meth:`PanelFlutterPullUpEnv.get_state`), or
        with None a list of every lane's. ``started`` is False for a lane that the next
        step resets (NEXT_STEP autoreset)."""
        if index is None:
            return [self.get_state(i) for i in range(self.num_envs)]
        i = self._lane(index)
        hist = self._video.tail(i) if self._video is not None else None
        rng = rng_state(self._rngs[i]) if self._rngs else None
        context, extra = self._lane_extra(i)
        return EnvSnapshot(
            **self.core.lane_state(i),
            rng=rng,
            started=not bool(self._autoreset[i]),
            history=hist,
            context=context,
            extra=extra,
        )

    def set_state(self, index: int | None, state: EnvSnapshot | list[EnvSnapshot]) -> None:
        """Restore lane ``index`` from a snapshot (of this or any env of the same
        configuration), or with None every lane from a list of ``num_envs`` snapshots."""
        if index is None:
            states = list(state)  # type: ignore[arg-type]
            if len(states) != self.num_envs:
                raise InputError(
                    f"PanelFlutterPullUpVectorEnv.set_state: need {self.num_envs} snapshots, got {len(states)}"
                )
            for i, s in enumerate(states):
                self.set_state(i, s)
            return
        i = self._lane(index)
        if not isinstance(state, EnvSnapshot):
            raise InputError(f"PanelFlutterPullUpVectorEnv.set_state: need an EnvSnapshot, got {type(state).__name__}")
        self.core.set_lane_state(i, state.x, state.y, state.nload, state.book, state.obs)
        if not self._rngs:
            self._rngs = [seeding.np_random(None)[0] for _ in range(self.num_envs)]
        self._rngs[i] = restore_rng(state.rng, self._rngs[i])  # type: ignore[assignment]
        self._autoreset[i] = not state.started
        if self._video is not None:
            self._video.set_tail(i, state.history)
        self._restore_lane_extra(i, state)

    def _lane_extra(self, i: int) -> tuple[Any, dict[str, Any]]:
        """``(context, extra)`` of lane i's snapshot: the state a subclass adds (none here)."""
        return None, {}

    def _restore_lane_extra(self, i: int, state: EnvSnapshot) -> None:
        """Restore what :meth:`_lane_extra` saved into lane i (nothing here)."""

    def _lane(self, index: Any) -> int:
        return integer(
            "PanelFlutterPullUpVectorEnv: lane index",
            index,
            minimum=0,
            maximum=self.num_envs - 1,
            allowed=f"an int in [0, {self.num_envs})",
        )

    def close_extras(self, **kwargs: Any) -> None:
        if self._video is not None:
            self._video.close()


def _with_masks(info: dict[str, Any], ones: np.ndarray) -> dict[str, Any]:
    """Add gymnasium's ``_key`` masks (every lane has every key; one fresh all-True array
    per call, shared by the keys)."""
    mask = ones.copy()
    terms = info["reward_terms"]
    for name in _mask_names(tuple(terms)):
        terms[name] = mask
    for name in _mask_names(tuple(info)):
        info[name] = mask
    return info


@lru_cache(maxsize=8)
def _mask_names(keys: tuple[str, ...]) -> tuple[str, ...]:
    return tuple("_" + key for key in keys)
