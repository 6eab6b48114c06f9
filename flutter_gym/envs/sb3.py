"""An SB3 ``VecEnv`` over the batched kernel of ``PanelFlutterPullUp-v0``.

SB3 does not accept Gymnasium vector envs; this adapter steps the lanes of the native
vector env (its :class:`~flutter_gym.envs.core.BatchCore`, starts, contexts, noise) with
SB3's same-step autoreset (``infos[i]["terminal_observation"]``,
``infos[i]["TimeLimit.truncated"]``). The class is built on first use (SB3 is an optional
dependency) and is importable as ``flutter_gym.envs.sb3.PanelFlutterSB3VecEnv``, so
instances pickle.
"""

from __future__ import annotations

import dataclasses
from functools import lru_cache
from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding

from ..kernels.layout import ST_PROGRESS, ST_REASON, ST_REWARD, ST_TERMINATED, ST_TERMS, ST_TRUNCATED
from ..validation import InputError, flag, integer
from .core import RECORD_SPACING, check_parallel
from .landing import PanelFlutterPullUpLandingVectorEnv
from .randomized import PanelFlutterPullUpRandomizedVectorEnv
from .rendering import LaneVideo
from .rewards import TERM_NAMES
from .snapshot import EnvSnapshot
from .vector_env import REASON_NAMES, PanelFlutterPullUpVectorEnv, check_actions, lane_seeds

__all__ = ["make_sb3_vec_env"]

#: Methods ``env_method`` calls per lane (``env_method("get_state", indices=[i])``).
_LANE_METHODS = ("get_state", "set_state", "render")


def make_sb3_vec_env(
    num_envs: int,
    seed: int | None = None,
    max_episode_steps: int | None = None,
    randomized: bool = False,
    parallel: bool | str = "auto",
    render_mode: str | None = None,
    reseed: bool = False,
    env_id: str | None = None,
    **env_kwargs: Any,
):
    """An SB3 ``VecEnv`` of ``num_envs`` panels (env kwargs as ``PanelFlutterPullUp-v0``, or
    as ``PanelFlutterPullUpRandomized-v1`` with ``randomized=True``, or as the task
    registered as ``env_id``, e.g. ``"PanelFlutterPullUpLanding-v0"``: its native vector env's
    lanes, its registered kwargs under ``env_kwargs``); lane i is seeded ``seed + i`` at the
    first reset.

    ``parallel``: the kernel for more than 16 panels, ``"auto"`` (default: whichever has
    been faster in this run), ``True`` (numba threads) or ``False`` (serial); same numbers.
    ``max_episode_steps``: at most the episode length (``ValueError`` beyond it).
    ``render_mode="rgb_array"``: ``render()`` draws lane 0 (for ``VecVideoRecorder``).
    ``reseed=True``: every ``reset()`` seeds lane i with ``seed + i`` again, so repeated
    evaluations fly the same episodes (an EvalCallback's env).
    """
    flag("make_sb3_vec_env: randomized", randomized)
    flag("make_sb3_vec_env: reseed", reseed)
    if reseed and seed is None:
        raise InputError("make_sb3_vec_env: reseed=True needs a seed")
    lanes_cls, env_kwargs = _task_lanes(env_id, randomized, env_kwargs)
    env = _adapter_class()(num_envs, seed, max_episode_steps, lanes_cls, parallel, render_mode, env_kwargs)
    env._reseed = reseed
    return env


def _task_lanes(env_id: Any, randomized: bool, env_kwargs: dict[str, Any]) -> tuple[type, dict[str, Any]]:
    """The native vector env class of the task and the kwargs to build it with."""
    if env_id is None:
        return (PanelFlutterPullUpRandomizedVectorEnv if randomized else PanelFlutterPullUpVectorEnv), env_kwargs
    ours = sorted(
        k
        for k, s in gymnasium.registry.items()
        if str(s.entry_point).startswith("flutter_gym.") and s.vector_entry_point
    )
    if not isinstance(env_id, str) or env_id not in ours:
        raise InputError(f"make_sb3_vec_env: env_id must be one of {ours}, got {env_id!r}")
    spec = gymnasium.spec(env_id)
    entry = spec.vector_entry_point
    lanes_cls = gymnasium.envs.registration.load_env_creator(entry) if isinstance(entry, str) else entry
    if not (isinstance(lanes_cls, type) and issubclass(lanes_cls, PanelFlutterPullUpVectorEnv)):
        raise InputError(f"make_sb3_vec_env: {env_id!r} has no native vector env of flutter_gym's lanes")
    if randomized and not issubclass(lanes_cls, PanelFlutterPullUpRandomizedVectorEnv):
        raise InputError(f"make_sb3_vec_env: randomized=True contradicts env_id={env_id!r}; give one of them")
    return lanes_cls, {**spec.kwargs, **env_kwargs}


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

        metadata: dict[str, Any] = {"render_modes": ["rgb_array"], "render_fps": 30}

        def __init__(
            self,
            num_envs: int,
            seed: int | None,
            max_episode_steps: int | None,
            lanes_cls: type,
            parallel: bool | str,
            render_mode: str | None,
            env_kwargs: dict[str, Any],
        ) -> None:
            num_envs = integer("make_sb3_vec_env: num_envs", num_envs, minimum=1)
            if seed is not None:
                seed = integer("make_sb3_vec_env: seed", seed, allowed="an int or None")
            check_parallel(parallel, "make_sb3_vec_env")
            if render_mode is not None and render_mode not in self.metadata["render_modes"]:
                raise InputError(
                    f"make_sb3_vec_env: render_mode must be None or one of {self.metadata['render_modes']} "
                    f"(lane 0 is drawn), got {render_mode!r}"
                )
            # the native vector env owns the lanes (kernel, starts, contexts, noise); this
            # adapter only changes the autoreset convention
            self.randomized = issubclass(lanes_cls, PanelFlutterPullUpRandomizedVectorEnv)
            self.lanes = lanes_cls(int(num_envs), max_episode_steps=max_episode_steps, parallel=parallel, **env_kwargs)
            self.cfg = self.lanes.cfg
            self.params = self.cfg.params
            self.render_mode = render_mode
            self.core = self.lanes.core
            super().__init__(
                int(num_envs), self.lanes.single_observation_space, spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)
            )
            self.render_mode = render_mode  # VecEnv.__init__ reads it through get_attr
            self._seeds = lane_seeds(seed, self.num_envs)
            self._first_seeds = list(self._seeds)
            self._actions = np.zeros(self.num_envs)
            self._all = np.arange(self.num_envs)
            self._video = (
                LaneVideo(self.cfg, RECORD_SPACING, self.core.rec_every, 1) if render_mode is not None else None
            )

        def reset(self):
            lanes = self.lanes
            if getattr(self, "_reseed", False):
                self._seeds = list(self._first_seeds)
            if not lanes._rngs or any(s is not None for s in self._seeds):
                lanes._rngs = [seeding.np_random(s)[0] for s in self._seeds]
            lanes._reset_lanes(self._all)
            self._reset_seeds()
            self._reset_options()
            if self._video is not None:
                self._video.clear()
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
            rewards = st[:, ST_REWARD].astype(np.float32)
            term = st[:, ST_TERMINATED] > 0.5
            trunc = st[:, ST_TRUNCATED] > 0.5
            dones = term | trunc
            landing = isinstance(self.lanes, PanelFlutterPullUpLandingVectorEnv)
            lc = landed = amp = None
            if landing:  # the terminal limit-cycle term, judged before the lanes restart
                lc = np.zeros(self.num_envs)
                if dones.any():
                    lc, landed, amp = self.lanes.landing_outcome(term, trunc)
                    rewards = (st[:, ST_REWARD] + lc).astype(np.float32)
            x = core.x.copy()
            load = core.nload.tolist()
            prog = st[:, ST_PROGRESS].tolist()
            terms = st[:, ST_TERMS].tolist()
            reasons = REASON_NAMES[st[:, ST_REASON].astype(np.int64)]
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
            if lc is not None:
                for i, v in enumerate(lc.tolist()):
                    infos[i]["reward_terms"]["limit_cycle"] = v
            if isinstance(self.lanes, PanelFlutterPullUpRandomizedVectorEnv):  # the context just flown
                ctx = self.lanes._context_info()
                for i, row in enumerate(zip(*ctx.values())):
                    infos[i]["context"] = dict(zip(ctx, map(float, row)))
            if self._video is not None:
                self._video.record(core.wrec)
                if dones[0]:
                    self._video.clear()
            ended = np.flatnonzero(dones)
            if ended.size:
                for i in ended.tolist():
                    infos[i]["terminal_observation"] = obs[i].copy()
                    infos[i]["TimeLimit.truncated"] = bool(trunc[i] and not term[i])
                    if landed is not None and amp is not None:
                        infos[i]["landed"] = bool(landed[i])
                        infos[i]["landing_amplitude"] = float(amp[i])
                self.lanes._reset_lanes(ended)
                obs[ended] = self.lanes._observations()[ended]
            return obs, rewards, dones, infos

        # ---- rendering --------------------------------------------------------------------
        def render(self, mode: str | None = None) -> np.ndarray | None:
            """Lane 0's ``rgb_array`` frame (None without a render_mode)."""
            if mode is not None and mode != self.render_mode:
                raise InputError(f"PanelFlutterSB3VecEnv.render: mode must be {self.render_mode!r}, got {mode!r}")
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
            snap = self.lanes.get_state(index)
            if self._video is not None and index == 0:
                snap = dataclasses.replace(snap, history=self._video.tail(0))
            return snap

        def set_state(self, index: int, state: EnvSnapshot) -> None:
            """Restore lane ``index`` from a snapshot (an ended episode is restarted at once,
            as SB3's same-step autoreset does)."""
            lanes = self.lanes
            if not lanes._rngs:
                lanes._rngs = [seeding.np_random(s)[0] for s in self._seeds]
                self._reset_seeds()
            lanes.set_state(index, state)
            if self._video is not None and index == 0:
                self._video.set_tail(0, state.history)
            if not state.started:
                lanes._reset_lanes(np.array([index]))
                lanes._autoreset[index] = False
                if self._video is not None and index == 0:
                    self._video.clear()

        # ---- VecEnv plumbing --------------------------------------------------------------
        def close(self) -> None:
            if self._video is not None:
                self._video.close()

        def get_attr(self, attr_name: str, indices: Any = None) -> list[Any]:
            return [getattr(self, attr_name)] * len(self._indices(indices))

        def set_attr(self, attr_name: str, value: Any, indices: Any = None) -> None:
            setattr(self, attr_name, value)

        def env_method(
            self, method_name: str, *method_args: Any, indices: Any = None, **method_kwargs: Any
        ) -> list[Any]:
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
