"""The native vector env and the SB3 adapter: lane i equals a scalar env step for step, NEXT_STEP
and same-step autoreset, the serial / parallel / auto kernels give the same numbers, SB3 learns
on it, and its input checks (action dtypes, step before reset, reset_mask)."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numba
import numpy as np
import pytest

import flutter_gym  # noqa: F401  (registers the env)
from flutter_gym.envs import PanelFlutterPullUpEnv, PanelFlutterPullUpVectorEnv, make_sb3_vec_env
from flutter_gym.envs.kernel_chooser import FastestKernelChooser
from tests.helpers import SHORT, needs


@pytest.mark.parametrize("k", [1, 5, 20])
def test_vector_equals_scalar_envs_step_for_step(k):
    """Lane i of the native vector env == a scalar env reset with seed + i (with autoreset)."""
    venv = gym.make_vec("PanelFlutterPullUp-v0", num_envs=k, **SHORT)
    assert isinstance(venv.unwrapped, PanelFlutterPullUpVectorEnv)
    envs = [gym.make("PanelFlutterPullUp-v0", **SHORT) for _ in range(k)]
    obs, _ = venv.reset(seed=7)
    assert np.array_equal(obs, np.stack([e.reset(seed=7 + i)[0] for i, e in enumerate(envs)]))
    rng = np.random.default_rng(0)
    pending = [False] * k
    for _ in range(65):  # two episodes and the start of a third
        acts = rng.uniform(-1.3, 1.3, (k, 1)).astype(np.float32)
        o, r, te, tr, info = venv.step(acts)
        for i, e in enumerate(envs):
            if pending[i]:
                oi, ii = e.reset()
                ri, tei, tri = 0.0, False, False
            else:
                oi, ri, tei, tri, ii = e.step(acts[i])
            assert np.array_equal(o[i], oi) and r[i] == ri and te[i] == tei and tr[i] == tri
            assert np.array_equal(info["panel_state"][i], ii["panel_state"])
            assert info["reward_terms"]["deflection"][i] == ii["reward_terms"]["deflection"]
            pending[i] = tei or tri


def test_next_step_autoreset_semantics():
    venv = PanelFlutterPullUpVectorEnv(num_envs=2, max_episode_steps=5, **SHORT)
    assert venv.metadata["autoreset_mode"] == gym.vector.AutoresetMode.NEXT_STEP
    venv.reset(seed=0)
    a = np.zeros((2, 1), np.float32)
    for _ in range(4):
        _, _, te, tr, _ = venv.step(a)
        assert not tr.any() and not te.any()
    _, _, te, tr, info = venv.step(a)
    assert tr.all() and not te.any() and list(info["reason"]) == ["time_limit"] * 2
    obs, r, te, tr, info = venv.step(a)  # the reset step
    assert (r == 0.0).all() and not te.any() and not tr.any()
    assert np.allclose(info["time"], 0.0) and (obs[:, -1] == 1.0).all()


def test_sb3_adapter_terminal_observation_and_time_limit():
    venv = make_sb3_vec_env(3, seed=4, max_episode_steps=4, **SHORT)
    obs = venv.reset()
    scalar = PanelFlutterPullUpEnv(**SHORT)
    assert np.array_equal(obs[1], scalar.reset(seed=5)[0])
    a = np.zeros((3, 1), np.float32)
    for _ in range(3):
        venv.step_async(a)
        obs, rew, dones, infos = venv.step_wait()
        assert not dones.any() and rew.dtype == np.float32
    o_last = scalar.step(a[1])
    for _ in range(3):
        o_last = scalar.step(a[1])
    venv.step_async(a)
    obs, rew, dones, infos = venv.step_wait()
    assert dones.all()
    assert all(info["TimeLimit.truncated"] for info in infos)
    assert np.array_equal(infos[1]["terminal_observation"], o_last[0])
    assert rew[1] == np.float32(o_last[1])
    assert obs[1, -1] == 1.0  # already reset: full episode left


def test_sb3_ppo_and_sac_smoke_run_updates_their_networks():
    """A smoke test, not a learning curve: PPO and SAC run on the batched VecEnv without a
    warning, take gradient steps (the weights move), store the env's finite rewards, and
    act inside the action space."""
    import torch
    from stable_baselines3 import PPO, SAC

    torch.set_num_threads(1)
    venv = make_sb3_vec_env(4, seed=0, **SHORT)

    def weights(model):
        return torch.cat([p.detach().flatten().clone() for p in model.policy.parameters()])

    with warnings.catch_warnings():
        warnings.simplefilter("error", UserWarning)
        ppo = PPO("MlpPolicy", venv, n_steps=16, batch_size=32, n_epochs=1, seed=0, device="cpu")
        before = weights(ppo)
        ppo.learn(128)
        sac = SAC("MlpPolicy", venv, learning_starts=8, batch_size=16, seed=0, device="cpu")
        sac_before = weights(sac)
        sac.learn(48)
    assert ppo.num_timesteps == 128 and sac.num_timesteps == 48
    assert not torch.equal(before, weights(ppo)) and not torch.equal(sac_before, weights(sac))
    rewards = sac.replay_buffer.rewards[: sac.replay_buffer.pos]
    assert rewards.shape == (12, 4) and np.all(np.isfinite(rewards)) and np.any(rewards != 0.0)
    for model in (ppo, sac):
        act, _ = model.predict(venv.reset(), deterministic=True)
        assert act.shape == (4, 1) and np.all(np.abs(act) <= 1.0)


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


@pytest.mark.parametrize("dtype", [np.float16, np.longdouble, np.dtype(">f8"), np.dtype(">f4"), np.int64])
def test_vector_env_accepts_other_action_dtypes(dtype):
    venv = PanelFlutterPullUpVectorEnv(num_envs=2, **SHORT)
    venv.reset(seed=1)
    ref = PanelFlutterPullUpVectorEnv(num_envs=2, **SHORT)
    ref.reset(seed=1)
    a = np.array([[0.5], [-1.0]]) if dtype is not np.int64 else np.array([[1], [-1]])
    out = venv.step(a.astype(dtype))
    exp = ref.step(a.astype(np.float64))
    np.testing.assert_array_equal(out[0], exp[0])
    np.testing.assert_array_equal(out[1], exp[1])


def test_vector_env_step_before_reset_raises():
    venv = PanelFlutterPullUpVectorEnv(num_envs=2, **SHORT)
    with pytest.raises(RuntimeError, match="reset"):
        venv.step(np.zeros((2, 1)))


@needs("stable_baselines3")
def test_sb3_step_before_reset_raises():
    venv = make_sb3_vec_env(2, seed=0, **SHORT)
    with pytest.raises(RuntimeError, match="reset"):
        venv.step(np.zeros((2, 1)))


def test_vector_env_reset_mask_must_be_bool():
    venv = PanelFlutterPullUpVectorEnv(num_envs=3, **SHORT)
    venv.reset(seed=0)
    with pytest.raises(ValueError, match="reset_mask must be a bool array"):
        venv.reset(options={"reset_mask": np.array([1, 0, 1])})
    with pytest.raises(ValueError, match="reset_mask"):
        venv.reset(options={"reset_mask": np.array([True, False])})
    venv.reset(options={"reset_mask": np.array([True, False, True])})
    fresh = PanelFlutterPullUpVectorEnv(num_envs=3, **SHORT)
    with pytest.raises(ValueError, match="first reset"):
        fresh.reset(options={"reset_mask": np.array([True, False, True])})
