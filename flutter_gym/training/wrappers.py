"""Training-time reward shaping for ``PanelFlutterPullUp-v0`` (the task itself is unchanged).

The default reward scores the episode only. Whether the panel *stays* on the small limit
cycle afterwards is worth little inside it, and the buckled fixed point the panel reaches
at n > 3.1 costs about what the small cycle does (w/h ~ -0.25): PPO on the default reward
learns to park the panel there for the whole maneuver window and lets the forced ramp-down
of the coast window decide the final cycle (``experiments/nominal/README.md``).

``SmallCycleBonus`` adds ``per_step`` to every control step at which the airplane has been
in level flight (n = 1) and the sensor deflection has stayed below ``threshold`` (0.5; the
small cycle's amplitude is 0.365, the large one's 0.641, whose period is 0.69 tau) for the
last ``window`` tau, and ``bonus`` at the end of a truncated episode whose last ``window``
tau satisfy the same condition -- a proxy of the evaluation's "ended on the small limit
cycle". The level-flight condition keeps the fixed point at high n (|w/h| < 0.5 too) from
collecting it.

Two forms with the same numbers: :class:`SmallCycleBonusWrapper` (a Gymnasium wrapper of the
scalar env, for RL Zoo's ``env_wrapper``) and :func:`SmallCycleBonusVecEnv` (an SB3
``VecEnvWrapper`` of :func:`flutter_gym.envs.make_sb3_vec_env`, used by ``flutter-gym train``).
"""

from __future__ import annotations

from collections import deque
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from ..kernels.layout import ST_TERMINATED, ST_W_MAX, ST_W_MIN
from ..validation import check_action_values, integer

__all__ = [
    "VEC_WRAPPERS",
    "ActionRepeatVecEnv",
    "DiscreteActionsVecEnv",
    "ResidualVecEnv",
    "SmallCycleBonusVecEnv",
    "SmallCycleBonusWrapper",
    "check_action_repeat",
    "check_action_values",
]

_LEVEL_TOL = 1e-9


class SmallCycleBonusWrapper(gym.Wrapper):
    """Gymnasium form (reads ``info["w_min"]``, ``info["w_max"]``, ``info["load_factor"]``)."""

    def __init__(
        self, env: gym.Env, bonus: float = 30.0, per_step: float = 0.0, window: float = 1.0, threshold: float = 0.5
    ) -> None:
        super().__init__(env)
        self.bonus = float(bonus)
        self.per_step = float(per_step)
        self.threshold = float(threshold)
        self.m = max(1, round(window / env.get_wrapper_attr("cfg").control_interval))
        self._amax: deque[float] = deque(maxlen=self.m)

    def reset(self, **kwargs: Any):
        self._amax.clear()
        return self.env.reset(**kwargs)

    def step(self, action: Any):
        obs, reward, terminated, truncated, info = self.env.step(action)
        level = abs(info["load_factor"] - 1.0) <= _LEVEL_TOL
        self._amax.append(max(abs(info["w_min"]), abs(info["w_max"])) if level else np.inf)
        ok = len(self._amax) == self.m and max(self._amax) < self.threshold
        if ok and not terminated:
            extra = self.per_step + (self.bonus if truncated else 0.0)
            if extra:
                reward = float(reward) + extra
                info = {**info, "small_cycle_bonus": extra}
        return obs, reward, terminated, truncated, info


class _Lazy:
    cls: Any = None
    discrete: Any = None
    repeat: Any = None
    residual: Any = None


def DiscreteActionsVecEnv(venv: Any, values: Any):
    """The env's Box action offered as ``Discrete(len(values))``: index i commands the Box
    action ``values[i]`` (an agent-side choice, like a policy's output layer; the task is
    unchanged). A categorical policy gives exact commands, e.g. exactly the load factor a
    demonstrator holds (:mod:`flutter_gym.controllers.phase_timed`)."""
    vals = check_action_values(values)
    if _Lazy.discrete is None:
        from stable_baselines3.common.vec_env import VecEnvWrapper

        class _DiscreteActionsVecEnv(VecEnvWrapper):
            def __init__(self, venv: Any, vals: np.ndarray) -> None:
                super().__init__(venv, action_space=spaces.Discrete(len(vals)))
                self.values = vals

            def reset(self):
                return self.venv.reset()

            def step_async(self, actions: np.ndarray) -> None:
                idx = np.asarray(actions, dtype=np.int64).reshape(-1)
                self.venv.step_async(self.values[idx].reshape(-1, 1).astype(np.float32))

            def step_wait(self):
                return self.venv.step_wait()

        _Lazy.discrete = _DiscreteActionsVecEnv
    return _Lazy.discrete(venv, vals)


def SmallCycleBonusVecEnv(
    venv: Any, bonus: float = 30.0, per_step: float = 0.0, window: float = 1.0, threshold: float = 0.5
):
    """SB3 form over :func:`~flutter_gym.envs.make_sb3_vec_env` (reads the per-step sensor
    min/max the batch kernel already reduces, and the load factor)."""
    if _Lazy.cls is None:
        from stable_baselines3.common.vec_env import VecEnvWrapper

        class _SmallCycleBonusVecEnv(VecEnvWrapper):
            def __init__(self, venv: Any, bonus: float, per_step: float, window: float, threshold: float) -> None:
                super().__init__(venv)
                core = venv.core
                self.core = core
                self.bonus = float(bonus)
                self.per_step = float(per_step)
                self.threshold = float(threshold)
                self.m = max(1, round(window / core.cfg.control_interval))
                self.ring = np.full((venv.num_envs, self.m), np.inf)
                self.count = np.zeros(venv.num_envs, dtype=np.int64)

            def reset(self):
                self.ring[:] = np.inf
                self.count[:] = 0
                return self.venv.reset()

            def step_wait(self):
                obs, rewards, dones, infos = self.venv.step_wait()
                st = self.core.stats
                load = np.array([inf["load_factor"] for inf in infos])
                amax = np.maximum(np.abs(st[:, ST_W_MIN]), np.abs(st[:, ST_W_MAX]))
                amax[np.abs(load - 1.0) > _LEVEL_TOL] = np.inf
                self.ring[np.arange(self.num_envs), self.count % self.m] = amax
                self.count += 1
                ok = (self.count >= self.m) & (np.max(self.ring, axis=1) < self.threshold)
                term = st[:, ST_TERMINATED] > 0.5
                for i in np.flatnonzero(ok & ~term):
                    extra = self.per_step + (self.bonus if dones[i] else 0.0)
                    if extra:
                        rewards[i] += extra
                        infos[i]["small_cycle_bonus"] = extra
                for i in np.flatnonzero(dones):
                    self.ring[i] = np.inf
                    self.count[i] = 0
                return obs, rewards, dones, infos

        _Lazy.cls = _SmallCycleBonusVecEnv
    return _Lazy.cls(venv, bonus, per_step, window, threshold)


#: Gymnasium wrapper name (as written in an RL-Zoo ``env_wrapper``) -> its VecEnv form.
VEC_WRAPPERS = {
    "flutter_gym.training.wrappers.SmallCycleBonusWrapper": SmallCycleBonusVecEnv,
}


def check_action_repeat(repeat: Any) -> int:
    """``action_repeat``: an int >= 1 (1 = every control step is a decision)."""
    return integer("action_repeat", repeat, minimum=1)


def ActionRepeatVecEnv(venv: Any, repeat: int):
    """Hold each action for ``repeat`` control steps (an agent-side decision rate, like
    frame skipping; the task and its reward are unchanged). The reward is the sum over the
    held steps, so an episode's decisions sum to the task return. A lane whose episode ends
    inside a repeat reports that step's ``done`` and ``info`` (terminal observation, Monitor
    episode); its remaining held steps are flown in its next episode (they count in that
    episode's task return, which VecMonitor below records) and the observation returned is
    the current one, as SB3's autoreset expects."""
    n = check_action_repeat(repeat)
    if _Lazy.repeat is None:
        from stable_baselines3.common.vec_env import VecEnvWrapper

        class _ActionRepeatVecEnv(VecEnvWrapper):
            def __init__(self, venv: Any, n: int) -> None:
                super().__init__(venv)
                self.repeat = n
                self._actions: np.ndarray | None = None

            def reset(self):
                return self.venv.reset()

            def step_async(self, actions: np.ndarray) -> None:
                self._actions = actions

            def step_wait(self):
                if self._actions is None:
                    raise RuntimeError("ActionRepeatVecEnv: step_wait() before step_async()")
                total = np.zeros(self.num_envs, dtype=np.float32)
                ended = np.zeros(self.num_envs, dtype=bool)
                infos: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]
                for _ in range(self.repeat):
                    self.venv.step_async(self._actions)
                    obs, rew, done, info = self.venv.step_wait()
                    total += np.where(ended, 0.0, rew).astype(np.float32)
                    for i in range(self.num_envs):
                        if not ended[i]:
                            infos[i] = info[i]
                    ended |= done
                return obs, total, ended, infos

        _Lazy.repeat = _ActionRepeatVecEnv
    return _Lazy.repeat(venv, n)


def ResidualVecEnv(venv: Any, command: Any):
    """Lanes of the landing task whose action is a residual on a scripted rule: the env flies
    ``command.actions(obs, a)`` (:class:`~flutter_gym.controllers.residual.ResidualCommand`);
    an auto-reset lane restarts the rule's clock. The task and its reward are unchanged."""
    if _Lazy.residual is None:
        from stable_baselines3.common.vec_env import VecEnvWrapper

        class _ResidualVecEnv(VecEnvWrapper):
            def __init__(self, venv: Any, command: Any) -> None:
                super().__init__(venv)
                self.command = command
                self.command.lanes(venv.num_envs)
                self._obs: Any = None

            def reset(self):
                self._obs = self.venv.reset()
                self.command.restart(np.arange(self.num_envs))
                return self._obs

            def step_async(self, actions: np.ndarray) -> None:
                if self._obs is None:
                    raise RuntimeError("ResidualVecEnv: step_async() before reset()")
                act = self.command.actions(self._obs, np.asarray(actions).reshape(self.num_envs, -1)[:, 0])
                self.venv.step_async(act.reshape(-1, 1).astype(np.float32))

            def step_wait(self):
                obs, rew, done, info = self.venv.step_wait()
                self.command.restart(np.flatnonzero(done))
                self._obs = obs
                return obs, rew, done, info

        _Lazy.residual = _ResidualVecEnv
    return _Lazy.residual(venv, command)
