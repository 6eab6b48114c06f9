"""Training-time reward shaping for ``PanelFlutterPullUp-v0`` (the task itself is unchanged).

The default reward scores the episode only; whether the panel *stays* on the small limit
cycle afterwards is worth little inside it (the coast window is 10 tau), so a policy that
parks the panel on the buckled fixed point at n ~ 3 (deflection cost ~ that of the small
cycle) and lets the forced ramp-down of the coast window decide the final cycle scores as
well. ``SmallCycleBonus`` adds, at the end of a (truncated) episode, ``bonus`` when the
sensor deflection stayed below ``threshold`` (0.5; small cycle 0.365, large 0.641) during
the last ``window`` tau -- a proxy of the evaluation's "ended on the small limit cycle".

Two forms with the same semantics: :class:`SmallCycleBonusWrapper` (a Gymnasium wrapper of
the scalar env, for RL Zoo's ``env_wrapper``) and :class:`SmallCycleBonusVecEnv` (an SB3
``VecEnvWrapper`` of :func:`flutter_gym.envs.make_sb3_vec_env`, used by ``flutter-gym train``).
"""

from __future__ import annotations

from collections import deque
from typing import Any

import gymnasium as gym
import numpy as np

__all__ = ["SmallCycleBonusVecEnv", "SmallCycleBonusWrapper", "VEC_WRAPPERS"]


class SmallCycleBonusWrapper(gym.Wrapper):
    """Gymnasium form: ``reward += bonus`` on truncation if ``max |w/h| < threshold`` over the
    last ``window`` tau (from ``info["w_min"]``, ``info["w_max"]`` of each step)."""

    def __init__(self, env: gym.Env, bonus: float = 30.0, window: float = 3.0, threshold: float = 0.5) -> None:
        super().__init__(env)
        self.bonus = float(bonus)
        self.threshold = float(threshold)
        self.m = max(1, int(round(window / env.unwrapped.cfg.control_interval)))
        self._amax: deque[float] = deque(maxlen=self.m)

    def reset(self, **kwargs: Any):
        self._amax.clear()
        return self.env.reset(**kwargs)

    def step(self, action: Any):
        obs, reward, terminated, truncated, info = self.env.step(action)
        self._amax.append(max(abs(info["w_min"]), abs(info["w_max"])))
        if truncated and not terminated and len(self._amax) == self.m and max(self._amax) < self.threshold:
            reward = float(reward) + self.bonus
            info = {**info, "small_cycle_bonus": self.bonus}
        return obs, reward, terminated, truncated, info


def _vec_env_wrapper_base():
    from stable_baselines3.common.vec_env import VecEnvWrapper

    return VecEnvWrapper


class _Lazy:
    cls = None


def SmallCycleBonusVecEnv(venv: Any, bonus: float = 30.0, window: float = 3.0, threshold: float = 0.5):
    """SB3 form over :func:`~flutter_gym.envs.make_sb3_vec_env` (reads the per-step sensor
    min/max the batch kernel already reduces)."""
    if _Lazy.cls is None:
        base = _vec_env_wrapper_base()

        class _SmallCycleBonusVecEnv(base):  # type: ignore[misc, valid-type]
            def __init__(self, venv: Any, bonus: float, window: float, threshold: float) -> None:
                super().__init__(venv)
                core = venv.core
                self.core = core
                self.bonus = float(bonus)
                self.threshold = float(threshold)
                self.m = max(1, int(round(window / core.cfg.control_interval)))
                self.ring = np.full((venv.num_envs, self.m), np.inf)
                self.count = np.zeros(venv.num_envs, dtype=np.int64)

            def reset(self):
                self.ring[:] = np.inf
                self.count[:] = 0
                return self.venv.reset()

            def step_wait(self):
                obs, rewards, dones, infos = self.venv.step_wait()
                st = self.core.stats
                amax = np.maximum(np.abs(st[:, 1]), np.abs(st[:, 2]))
                self.ring[np.arange(self.num_envs), self.count % self.m] = amax
                self.count += 1
                for i in np.flatnonzero(dones):
                    if infos[i].get("TimeLimit.truncated") and self.count[i] >= self.m and \
                            np.max(self.ring[i]) < self.threshold:
                        rewards[i] += self.bonus
                        infos[i]["small_cycle_bonus"] = self.bonus
                    self.ring[i] = np.inf
                    self.count[i] = 0
                return obs, rewards, dones, infos

        _Lazy.cls = _SmallCycleBonusVecEnv
    return _Lazy.cls(venv, bonus, window, threshold)


#: Gymnasium wrapper name (as written in an RL-Zoo ``env_wrapper``) -> its VecEnv form.
VEC_WRAPPERS = {
    "flutter_gym.evaluation.wrappers.SmallCycleBonusWrapper": SmallCycleBonusVecEnv,
}
