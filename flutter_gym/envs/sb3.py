"""An SB3 ``VecEnv`` over the batched kernel of ``PanelFlutterPullUp-v0``.

SB3 does not accept Gymnasium vector envs; this adapter steps the same
:class:`~flutter_gym.envs.core.BatchCore` as the native vector env, with SB3's same-step
autoreset (``infos[i]["terminal_observation"]``, ``infos[i]["TimeLimit.truncated"]``).
The class is built on first use (SB3 is an optional dependency) and is importable as
``flutter_gym.envs.sb3.PanelFlutterSB3VecEnv``, so instances pickle.
"""

from __future__ import annotations

from functools import lru_cache
from typing import Any

import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding

from .core import RECORD_SPACING, BatchCore, check_parallel, episode_limit, observation_bounds, start_state
from .panel_env import parse_config
from .rendering import LaneVideo
from .rewards import TERM_NAMES
from .snapshot import EnvSnapshot, restore_rng, rng_state
from .vector_env import REASON_NAMES, check_actions, lane_seeds

__all__ = ["make_sb3_vec_env"]

#: Methods ``env_method`` calls per lane (``env_method("get_state", indices=[i])``).
_LANE_METHODS = ("get_state", "set_state", "render")


def make_sb3_vec_env(num_envs: int, seed: int | None = None, max_episode_steps: int | None = None,
                     parallel: bool | str = "auto", render_mode: str | None = None, **env_kwargs: Any):
    """An SB3 ``VecEnv`` of ``num_envs`` panels (env kwargs as ``PanelFlutterPullUp-v0``);
    lane i is seeded ``seed + i`` at the first reset.

    ``parallel``: the kernel for more than 16 panels, ``"auto"`` (default: whichever has
    been faster in this run), ``True`` (numba threads) or ``False`` (serial); same numbers.
    ``max_episode_steps``: at most the episode length (``ValueError`` beyond it).
    ``render_mode="rgb_array"``: ``render()`` draws lane 0 (for ``VecVideoRecorder``).
    """
    return _adapter_class()(num_envs, seed, max_episode_steps, parallel, render_mode, env_kwargs)


def __getattr__(name: str) -> Any:
    if name == "PanelFlutterSB3VecEnv":
        return _adapter_class()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


@lru_cache(maxsize=1)
def _adapter_class() -> type:
    try:
        from stable_baselines3.common.vec_env.base_vec_env import VecEnv
    except ImportError as exc:  # pragma: no cover
        raise ImportError("make_sb3_vec_env needs stable-baselines3: pip install 'flutter_gym[train]'") from exc

    class PanelFlutterSB3VecEnv(VecEnv):
        """SB3 VecEnv stepping all lanes in one kernel call (same-step autoreset).

        Snapshots per lane: ``get_state(i)`` / ``set_state(i, s)`` or
        ``env_method("get_state", indices=[i])`` / ``env_method("set_state", s, indices=[i])``.
        """

        metadata = {"render_modes": ["rgb_array"], "render_fps": 30}

        def __init__(self, num_envs: int, seed: int | None, max_episode_steps: int | None,
                     parallel: bool | str, render_mode: str | None, env_kwargs: dict[str, Any]) -> None:
            if isinstance(num_envs, bool) or not isinstance(num_envs, (int, np.integer)) or num_envs < 1:
                raise ValueError(f"make_sb3_vec_env: num_envs must be an int >= 1, got {num_envs!r}")
            if seed is not None and (isinstance(seed, bool) or not isinstance(seed, (int, np.integer))):
                raise ValueError(f"make_sb3_vec_env: seed must be an int or None, got {seed!r}")
            check_parallel(parallel, "make_sb3_vec_env")
            if render_mode is not None and render_mode not in self.metadata["render_modes"]:
                raise ValueError(
                    f"make_sb3_vec_env: render_mode must be None or one of {self.metadata['render_modes']} "
                    f"(lane 0 is drawn), got {render_mode!r}"
                )
            self.cfg = cfg = parse_config(env_kwargs)
            episode_limit(cfg, max_episode_steps, "make_sb3_vec_env")
            self.params = cfg.params
            self.render_mode = render_mode
            self.core = BatchCore(cfg, int(num_envs), max_episode_steps, parallel)
            low, high = observation_bounds(cfg, self.core.k_state)
            super().__init__(int(num_envs), spaces.Box(low, high, dtype=np.float32),
                             spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32))
            self.render_mode = render_mode  # VecEnv.__init__ reads it through get_attr
            self._seeds = lane_seeds(seed, self.num_envs)
            self._rngs: list[np.random.Generator] = []
            self._actions = np.zeros(self.num_envs)
            self._video = LaneVideo(cfg, RECORD_SPACING, self.core.rec_every, 1) if render_mode is not None else None

        def reset(self):
            if not self._rngs or any(s is not None for s in self._seeds):
                self._rngs = [seeding.np_random(s)[0] for s in self._seeds]
            for i in range(self.num_envs):
                self.core.reset_lane(i, start_state(self.cfg, self._rngs[i]))
            self._reset_seeds()
            self._reset_options()
            if self._video is not None:
                self._video.clear()
            return self.core.obs.copy()

        def step_async(self, actions: np.ndarray) -> None:
            self._actions = np.array(check_actions(actions, self.num_envs), dtype=np.float64)  # a copy

        def step_wait(self):
            core = self.core
            core.step(self._actions)
            st = core.stats
            obs = core.obs.copy()
            rewards = st[:, 7].astype(np.float32)
            term = st[:, 13] > 0.5
            trunc = st[:, 14] > 0.5
            dones = term | trunc
            x = core.x.copy()
            load = core.nload.tolist()
            prog = st[:, 16].tolist()
            terms = st[:, 8:13].tolist()
            reasons = REASON_NAMES[st[:, 15].astype(np.int64)]
            infos: list[dict[str, Any]] = [
                {
                    "panel_state": x[i],
                    "load_factor": load[i],
                    "turn_progress": prog[i],
                    "reward_terms": dict(zip(TERM_NAMES, terms[i])),
                    "reason": reasons[i],
                }
                for i in range(self.num_envs)
            ]
            if self._video is not None:
                self._video.record(core.wrec)
                if dones[0]:
                    self._video.clear()
            for i in np.flatnonzero(dones):
                infos[i]["terminal_observation"] = obs[i].copy()
                infos[i]["TimeLimit.truncated"] = bool(trunc[i] and not term[i])
                core.reset_lane(int(i), start_state(self.cfg, self._rngs[i]))
                obs[i] = core.obs[i]
            return obs, rewards, dones, infos

        # ---- rendering --------------------------------------------------------------------
        def render(self, mode: str | None = None) -> np.ndarray | None:
            """Lane 0's ``rgb_array`` frame (None without a render_mode)."""
            if mode is not None and mode != self.render_mode:
                raise ValueError(f"PanelFlutterSB3VecEnv.render: mode must be {self.render_mode!r}, got {mode!r}")
            if self._video is None:
                return None
            core = self.core
            return self._video.frame(0, core.x[0], float(core.nload[0]), core.book[0])

        def get_images(self) -> list[np.ndarray | None]:
            """Lane 0's frame (the other lanes are not drawn)."""
            return [self.render()]

        # ---- snapshots --------------------------------------------------------------------
        def get_state(self, index: int) -> EnvSnapshot:
            """The snapshot of lane ``index`` (see ``PanelFlutterPullUpEnv.get_state``)."""
            i = self._lane(index)
            hist = self._video.tail(0) if (self._video is not None and i == 0) else None
            rng = rng_state(self._rngs[i]) if self._rngs else None
            return EnvSnapshot(**self.core.lane_state(i), rng=rng, started=True, history=hist)

        def set_state(self, index: int, state: EnvSnapshot) -> None:
            """Restore lane ``index`` from a snapshot (an ended episode is restarted at once,
            as SB3's same-step autoreset does)."""
            i = self._lane(index)
            if not isinstance(state, EnvSnapshot):
                raise ValueError(f"PanelFlutterSB3VecEnv.set_state: need an EnvSnapshot, got {type(state).__name__}")
            if not self._rngs:
                self._rngs = [seeding.np_random(s)[0] for s in self._seeds]
                self._reset_seeds()
            self._rngs[i] = restore_rng(state.rng, self._rngs[i])
            self.core.set_lane_state(i, state.x, state.y, state.nload, state.book, state.obs)
            if self._video is not None and i == 0:
                self._video.set_tail(0, state.history)
            if not state.started:
                self.core.reset_lane(i, start_state(self.cfg, self._rngs[i]))
                if self._video is not None and i == 0:
                    self._video.clear()

        def _lane(self, index: Any) -> int:
            if isinstance(index, bool) or not isinstance(index, (int, np.integer)) or not 0 <= index < self.num_envs:
                raise ValueError(f"PanelFlutterSB3VecEnv: lane index must be an int in [0, {self.num_envs}), got {index!r}")
            return int(index)

        # ---- VecEnv plumbing --------------------------------------------------------------
        def close(self) -> None:
            if self._video is not None:
                self._video.close()

        def get_attr(self, attr_name: str, indices: Any = None) -> list[Any]:
            return [getattr(self, attr_name)] * len(self._indices(indices))

        def set_attr(self, attr_name: str, value: Any, indices: Any = None) -> None:
            setattr(self, attr_name, value)

        def env_method(self, method_name: str, *method_args: Any, indices: Any = None, **method_kwargs: Any) -> list[Any]:
            if method_name not in _LANE_METHODS:
                raise NotImplementedError(
                    f"PanelFlutterSB3VecEnv has no per-env method {method_name!r}; it has {list(_LANE_METHODS)}"
                )
            if method_name == "render":
                return [self.render() if i == 0 else None for i in self._indices(indices)]
            fn = getattr(self, method_name)
            return [fn(i, *method_args, **method_kwargs) for i in self._indices(indices)]

        def env_is_wrapped(self, wrapper_class: type, indices: Any = None) -> list[bool]:
            return [False] * len(self._indices(indices))

        def _indices(self, indices: Any) -> list[int]:
            if indices is None:
                return list(range(self.num_envs))
            if isinstance(indices, (int, np.integer)):
                return [int(indices)]
            return list(indices)

    PanelFlutterSB3VecEnv.__module__ = __name__
    PanelFlutterSB3VecEnv.__qualname__ = "PanelFlutterSB3VecEnv"
    return PanelFlutterSB3VecEnv
