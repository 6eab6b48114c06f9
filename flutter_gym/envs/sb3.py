"""An SB3 ``VecEnv`` over the batched kernel of ``PanelFlutterPullUp-v0``.

SB3 does not accept Gymnasium vector envs; this adapter steps the same
:class:`~flutter_gym.envs.core.BatchCore` as the native vector env, with SB3's same-step
autoreset (``infos[i]["terminal_observation"]``, ``infos[i]["TimeLimit.truncated"]``).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding

from .core import BatchCore, observation_bounds, start_state
from .panel_env import parse_config
from .rewards import TERM_NAMES
from .vector_env import REASON_NAMES, check_actions, lane_seeds

__all__ = ["make_sb3_vec_env"]


def make_sb3_vec_env(num_envs: int, seed: int | None = None, max_episode_steps: int | None = None, **env_kwargs: Any):
    """An SB3 ``VecEnv`` of ``num_envs`` panels (env kwargs as ``PanelFlutterPullUp-v0``);
    lane i is seeded ``seed + i`` at the first reset."""
    try:
        from stable_baselines3.common.vec_env.base_vec_env import VecEnv
    except ImportError as exc:  # pragma: no cover
        raise ImportError("make_sb3_vec_env needs stable-baselines3: pip install 'flutter_gym[train]'") from exc

    class PanelFlutterSB3VecEnv(VecEnv):
        """SB3 VecEnv stepping all lanes in one kernel call (same-step autoreset)."""

        def __init__(self) -> None:
            if isinstance(num_envs, bool) or not isinstance(num_envs, (int, np.integer)) or num_envs < 1:
                raise ValueError(f"make_sb3_vec_env: num_envs must be an int >= 1, got {num_envs!r}")
            if seed is not None and (isinstance(seed, bool) or not isinstance(seed, (int, np.integer))):
                raise ValueError(f"make_sb3_vec_env: seed must be an int or None, got {seed!r}")
            self.cfg = cfg = parse_config(env_kwargs)
            self.params = cfg.params
            self.render_mode = None
            self.core = BatchCore(cfg, int(num_envs), max_episode_steps)
            low, high = observation_bounds(cfg, self.core.k_state)
            super().__init__(int(num_envs), spaces.Box(low, high, dtype=np.float32),
                             spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32))
            self._seeds = lane_seeds(seed, self.num_envs)
            self._rngs: list[np.random.Generator] = []
            self._actions = np.zeros(self.num_envs)

        def reset(self):
            if not self._rngs or any(s is not None for s in self._seeds):
                self._rngs = [seeding.np_random(s)[0] for s in self._seeds]
            for i in range(self.num_envs):
                self.core.reset_lane(i, start_state(self.cfg, self._rngs[i]))
            self._reset_seeds()
            self._reset_options()
            return self.core.obs.copy()

        def step_async(self, actions: np.ndarray) -> None:
            self._actions = np.array(check_actions(actions, self.num_envs), dtype=np.float64)  # a copy

        def step_wait(self):
            if not self._rngs:
                raise RuntimeError("PanelFlutterSB3VecEnv: call reset() before step()")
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
            for i in np.flatnonzero(dones):
                infos[i]["terminal_observation"] = obs[i].copy()
                infos[i]["TimeLimit.truncated"] = bool(trunc[i] and not term[i])
                core.reset_lane(int(i), start_state(self.cfg, self._rngs[i]))
                obs[i] = core.obs[i]
            return obs, rewards, dones, infos

        def close(self) -> None:
            pass

        def get_attr(self, attr_name: str, indices: Any = None) -> list[Any]:
            return [getattr(self, attr_name)] * len(self._indices(indices))

        def set_attr(self, attr_name: str, value: Any, indices: Any = None) -> None:
            setattr(self, attr_name, value)

        def env_method(self, method_name: str, *method_args: Any, indices: Any = None, **method_kwargs: Any) -> list[Any]:
            raise NotImplementedError(f"PanelFlutterSB3VecEnv has no per-env method {method_name!r}")

        def env_is_wrapped(self, wrapper_class: type, indices: Any = None) -> list[bool]:
            return [False] * len(self._indices(indices))

        def _indices(self, indices: Any) -> list[int]:
            if indices is None:
                return list(range(self.num_envs))
            if isinstance(indices, int):
                return [indices]
            return list(indices)

    return PanelFlutterSB3VecEnv()
