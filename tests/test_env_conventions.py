"""Conventions of the env package: ``max_episode_steps`` is honoured or refused, never
capped; ``make_sb3_vec_env(parallel=...)``; presets and params as plain numbers."""

from __future__ import annotations

import gymnasium as gym
import numba
import numpy as np
import pytest

import flutter_gym  # noqa: F401  (registers the env)
from flutter_gym.envs import PRESETS, PanelFlutterPullUpVectorEnv, make_sb3_vec_env
from flutter_gym.envs.kernel_chooser import FastestKernelChooser
from flutter_gym.params import PanelParams

SHORT = dict(maneuver_window=2.0, coast_window=1.0)  # 30 steps
ACT = np.array([0.4], dtype=np.float32)


def _episode_length(env) -> tuple[int, str]:
    env.reset(seed=0)
    for k in range(1, 10_000):
        _, _, term, trunc, info = env.step(ACT)
        if term or trunc:
            return k, info["reason"]
    raise AssertionError("no episode end")


def test_gym_make_episode_ends_with_its_windows():
    assert _episode_length(gym.make("PanelFlutterPullUp-v0", **SHORT)) == (30, "time_limit")
    env = gym.make("PanelFlutterPullUp-v0", maneuver_window=2.0, coast_window=3.0)
    assert _episode_length(env) == (50, "time_limit")


def test_gym_make_max_episode_steps_is_gymnasiums_time_limit():
    """gym.make's max_episode_steps is gymnasium's TimeLimit: up to the episode length it
    ends episodes earlier; beyond it the env's own end comes first (gymnasium gives the env
    no way to see the wrapper's limit, so it cannot refuse it)."""
    env = gym.make("PanelFlutterPullUp-v0", max_episode_steps=12, **SHORT)
    assert _episode_length(env)[0] == 12
    assert _episode_length(gym.make("PanelFlutterPullUp-v0", max_episode_steps=30, **SHORT)) == (30, "time_limit")
    assert _episode_length(gym.make("PanelFlutterPullUp-v0", max_episode_steps=31, **SHORT)) == (30, "time_limit")
    rnd = gym.make("PanelFlutterPullUpRandomized-v1", max_episode_steps=9, transient=1.0, **SHORT)
    assert _episode_length(rnd)[0] == 9
    assert gym.spec("PanelFlutterPullUpRandomized-v1").max_episode_steps is None


def test_env_max_episode_steps_honoured_or_refused():
    """The envs' own max_episode_steps: the env ends the episode there itself (reason
    "time_limit", as at the end of its windows); beyond the episode length a ValueError."""
    from flutter_gym.envs import PanelFlutterPullUpEnv, PanelFlutterPullUpRandomizedEnv

    assert _episode_length(PanelFlutterPullUpEnv(max_episode_steps=12, **SHORT)) == (12, "time_limit")
    assert _episode_length(PanelFlutterPullUpEnv(max_episode_steps=30, **SHORT)) == (30, "time_limit")
    with pytest.raises(ValueError, match=r"PanelFlutterPullUpEnv: max_episode_steps=31 is beyond the episode's 30"):
        PanelFlutterPullUpEnv(max_episode_steps=31, **SHORT)
    with pytest.raises(ValueError, match=r"max_episode_steps=400 is beyond the episode's 300 steps"):
        PanelFlutterPullUpEnv(max_episode_steps=400)
    with pytest.raises(ValueError, match=r"PanelFlutterPullUpRandomizedEnv: max_episode_steps=31 is beyond"):
        PanelFlutterPullUpRandomizedEnv(max_episode_steps=31, transient=1.0, **SHORT)
    rnd = PanelFlutterPullUpRandomizedEnv(max_episode_steps=9, transient=1.0, **SHORT)
    assert _episode_length(rnd) == (9, "time_limit")
    with pytest.raises(ValueError, match="max_episode_steps must be an int >= 1 or None"):
        PanelFlutterPullUpEnv(max_episode_steps=0, **SHORT)


def test_vector_and_sb3_max_episode_steps():
    with pytest.raises(ValueError, match="beyond the episode"):
        PanelFlutterPullUpVectorEnv(2, max_episode_steps=31, **SHORT)
    with pytest.raises(ValueError, match="beyond the episode"):
        gym.make_vec("PanelFlutterPullUp-v0", num_envs=2, vectorization_mode="vector_entry_point",
                     max_episode_steps=400)
    with pytest.raises(ValueError, match="beyond the episode"):
        make_sb3_vec_env(2, max_episode_steps=31, **SHORT)
    with pytest.raises(ValueError, match="int >= 1"):
        make_sb3_vec_env(2, max_episode_steps=0, **SHORT)
    venv = PanelFlutterPullUpVectorEnv(2, max_episode_steps=7, **SHORT)
    venv.reset(seed=0)
    truncs = [venv.step(np.full((2, 1), 0.4))[3][0] for _ in range(7)]
    assert truncs == [False] * 6 + [True]
    sb = make_sb3_vec_env(2, seed=0, max_episode_steps=30, **SHORT)
    sb.reset()
    dones = [sb.step(np.full((2, 1), 0.4))[2][0] for _ in range(30)]
    assert dones == [False] * 29 + [True]


def test_sb3_parallel_switch_same_numbers():
    n = 20  # > 16 panels: more than one block
    envs = {p: make_sb3_vec_env(n, seed=3, parallel=p, **SHORT) for p in (False, True, "auto")}
    mod = envs[False].core.mod
    assert envs[False].core.fn is mod.env_step
    if numba.get_num_threads() > 1:
        assert envs[True].core.fn is mod.env_step_parallel
        assert isinstance(envs["auto"].core.fn, FastestKernelChooser)
    obs = {p: e.reset() for p, e in envs.items()}
    acts = np.random.default_rng(0).uniform(-1, 1, size=(12, n, 1))
    for a in acts:
        out = {p: e.step(a) for p, e in envs.items()}
        for p in (True, "auto"):
            assert np.array_equal(out[p][0], out[False][0]) and np.array_equal(out[p][1], out[False][1])
    assert all(np.array_equal(o, obs[False]) for o in obs.values())
    with pytest.raises(ValueError, match="parallel must be True, False or 'auto'"):
        make_sb3_vec_env(2, parallel="yes", **SHORT)


def test_presets_by_name_and_params_as_numbers():
    env = gym.make("PanelFlutterPullUp-v0", preset="chaotic").unwrapped
    ref = gym.make("PanelFlutterPullUp-v0", **PRESETS["chaotic"]).unwrapped
    assert env.cfg == ref.cfg and env.params.lam == 200.0 and env.cfg.start == "paper"
    num = gym.make("PanelFlutterPullUp-v0", params={"lam": 200.0, "rx": -4.0 * np.pi**2}, start="paper").unwrapped
    assert num.cfg == ref.cfg
    # a dict replaces fields of the default flight condition (lam 150, Rx -3 pi^2)
    params = gym.make("PanelFlutterPullUp-v0", params={"lam": 160}).unwrapped.params
    assert params == PanelParams(lam=160.0, rx=-3.0 * np.pi**2)
    # an explicit keyword wins over the preset's
    assert gym.make("PanelFlutterPullUp-v0", preset="chaotic", start="random").unwrapped.cfg.start == "random"
    for name in PRESETS:
        assert gym.make("PanelFlutterPullUp-v0", preset=name).unwrapped.cfg == gym.make(
            "PanelFlutterPullUp-v0", **PRESETS[name]).unwrapped.cfg
    v = make_sb3_vec_env(2, preset="maneuver_induced_flutter", **SHORT)
    assert v.params.lam == 355.0 and v.params.pressure == 60.0
    with pytest.raises(ValueError, match="preset must be one of"):
        gym.make("PanelFlutterPullUp-v0", preset="windy")
    with pytest.raises(ValueError, match=r"params has unknown field\(s\) \['lambda'\]"):
        gym.make("PanelFlutterPullUp-v0", params={"lambda": 200})
    with pytest.raises(TypeError, match="params must be a PanelParams or a dict"):
        gym.make("PanelFlutterPullUp-v0", params=200)
