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

from .rewards import TERM_NAMES
from .vector_env import REASON_NAMES, PanelFlutterPullUpVectorEnv, check_actions, lane_seeds

__all__ = ["make_sb3_vec_env"]


def make_sb3_vec_env(num_envs: int, seed: int | None = None, max_episode_steps: int | None = None,
                     randomized: bool = False, **env_kwargs: Any):
    """An SB3 ``VecEnv`` of ``num_envs`` panels (env kwargs as ``PanelFlutterPullUp-v0``, or
    as ``PanelFlutterPullUpRandomized-v0`` with ``randomized=True``); lane i is seeded
    ``seed + i`` at the first reset."""
    try:
        from stable_baselines3.common.vec_env.base_vec_env import VecEnv
    except ImportError as exc:  # pragma: no cover
        raise ImportError("make_sb3_vec_env needs stable-baselines3: pip install 'flutter_gym[train]'") from exc
    if not isinstance(randomized, bool):
        raise ValueError(f"make_sb3_vec_env: randomized must be True or False, got {randomized!r}")

    class PanelFlutterSB3VecEnv(VecEnv):
        """SB3 VecEnv stepping all lanes in one kernel call (same-step autoreset)."""

        def __init__(self) -> None:
            if isinstance(num_envs, bool) or not isinstance(num_envs, (int, np.integer)) or num_envs < 1:
                raise ValueError(f"make_sb3_vec_env: num_envs must be an int >= 1, got {num_envs!r}")
            if seed is not None and (isinstance(seed, bool) or not isinstance(seed, (int, np.integer))):
                raise ValueError(f"make_sb3_vec_env: seed must be an int or None, got {seed!r}")
            if randomized:
                from .randomized import PanelFlutterPullUpRandomizedVectorEnv as Lanes
            else:
                Lanes = PanelFlutterPullUpVectorEnv
            # the native vector env owns the lanes (kernel, starts, contexts, noise); this
            # adapter only changes the autoreset convention
            self.lanes = Lanes(int(num_envs), max_episode_steps=max_episode_steps, **env_kwargs)
            self.cfg = self.lanes.cfg
            self.params = self.cfg.params
            self.render_mode = None
            self.core = self.lanes.core
            super().__init__(int(num_envs), self.lanes.single_observation_space,
                             spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32))
            self._seeds = lane_seeds(seed, self.num_envs)
            self._actions = np.zeros(self.num_envs)
            self._all = np.arange(self.num_envs)

        def reset(self):
            lanes = self.lanes
            if not lanes._rngs or any(s is not None for s in self._seeds):
                lanes._rngs = [seeding.np_random(s)[0] for s in self._seeds]
            lanes._reset_lanes(self._all)
            self._reset_seeds()
            self._reset_options()
            return lanes._observations()

        def step_async(self, actions: np.ndarray) -> None:
            self._actions = np.array(check_actions(actions, self.num_envs), dtype=np.float64)  # a copy

        def step_wait(self):
            if not self.lanes._rngs:
                raise RuntimeError("PanelFlutterSB3VecEnv: call reset() before step()")
            core = self.core
            core.step(self._actions)
            st = core.stats
            obs = self.lanes._observations()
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
            if randomized:  # the context of the step just flown (before any reset)
                ctx = self.lanes._context_info()
                for i, row in enumerate(zip(*ctx.values())):
                    infos[i]["context"] = dict(zip(ctx, map(float, row)))
            ended = np.flatnonzero(dones)
            if ended.size:
                for i in ended:
                    infos[i]["terminal_observation"] = obs[i].copy()
                    infos[i]["TimeLimit.truncated"] = bool(trunc[i] and not term[i])
                self.lanes._reset_lanes(ended)
                obs[ended] = self.lanes._observations()[ended]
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
