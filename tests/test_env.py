"""PanelFlutterPullUp-v0: API checks, seeding, scalar == vector, autoreset, SB3, rendering,
bad input, and the physics of the reward terms."""

from __future__ import annotations

import importlib.util
import subprocess
import sys
import warnings

import gymnasium as gym
import numpy as np
import pytest

import flutter_gym as fg
from flutter_gym.envs import PRESETS, PanelFlutterPullUpEnv, PanelFlutterPullUpVectorEnv, make_sb3_vec_env
from flutter_gym.envs.config import panel_time_scale
from flutter_gym.envs.core import attractor_samples

SHORT = dict(maneuver_window=2.0, coast_window=1.0)  # 30 steps


def _rollout(env, seed: int, actions: np.ndarray):
    obs, _ = env.reset(seed=seed)
    out = [obs]
    for a in actions:
        obs, r, term, trunc, info = env.step(a)
        out.append((obs, r, term, trunc, info["panel_state"], info["reward_terms"]))
        if term or trunc:
            break
    return out


def test_make_without_prior_import_registers():
    code = ("import gymnasium as gym; e = gym.make('flutter_gym:PanelFlutterPullUp-v0'); e.reset(seed=0); "
            "print(type(e.unwrapped).__name__)")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert res.stdout.strip() == "PanelFlutterPullUpEnv"
    spec = gym.spec("PanelFlutterPullUp-v0")
    assert spec.max_episode_steps is None and spec.vector_entry_point is not None and spec.entry_point is not None


def test_gymnasium_and_sb3_check_env_without_warnings():
    from gymnasium.utils.env_checker import check_env
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    for kw in ({}, {"observation": "sensors"}):
        env = gym.make("PanelFlutterPullUp-v0", **kw)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            check_env(env.unwrapped)  # both raise on a broken contract
            sb3_check_env(env.unwrapped, warn=True)
        assert [str(w.message) for w in caught] == []


def test_spaces_and_info_contract():
    env = gym.make("PanelFlutterPullUp-v0")
    assert env.action_space == gym.spaces.Box(-1.0, 1.0, (1,), np.float32)
    obs, info = env.reset(seed=3)
    assert obs.dtype == np.float32 and obs.shape == (16,)
    assert env.observation_space.contains(obs)
    obs, r, term, trunc, info = env.step(np.array([0.5], np.float32))
    assert type(r) is float and type(term) is bool and type(trunc) is bool
    for key in ("panel_state", "load_factor", "turn_progress", "reward_terms", "w_min", "w_max", "chaos", "reason"):
        assert key in info
    assert info["panel_state"].dtype == np.float64 and info["panel_state"].shape == (12,)
    assert sum(info["reward_terms"].values()) == r
    assert info["w_min"] <= info["w_max"]
    assert isinstance(env.unwrapped.params, fg.PanelParams)
    # the load factor follows the command at the g-onset limit: 15 g/s * 0.0243 s per tau * 0.1 tau
    cfg = env.unwrapped.cfg
    assert info["load_factor"] == pytest.approx(1.0 + cfg.rate_per_tau * 0.1, rel=1e-12)
    assert cfg.tau_seconds == pytest.approx(panel_time_scale(), rel=1e-15)
    assert 0.024 < cfg.tau_seconds < 0.0245


def test_same_seed_bit_identical_episode():
    acts = np.random.default_rng(5).uniform(-1, 1, (40, 1)).astype(np.float32)
    a = _rollout(PanelFlutterPullUpEnv(**SHORT), 11, acts)
    b = _rollout(PanelFlutterPullUpEnv(**SHORT), 11, acts)
    c = _rollout(PanelFlutterPullUpEnv(**SHORT), 12, acts)
    assert np.array_equal(a[0], b[0]) and not np.array_equal(a[0], c[0])
    assert len(a) == len(b) == 31
    for x, y in zip(a[1:], b[1:]):
        assert np.array_equal(x[0], y[0]) and x[1] == y[1] and x[2:4] == y[2:4]
        assert np.array_equal(x[4], y[4]) and x[5] == y[5]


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


def test_terminated_on_structural_limit_with_reason():
    env = PanelFlutterPullUpEnv(structural_limit=0.3, **SHORT)
    env.reset(seed=0)
    _, r, term, trunc, info = env.step(np.array([0.0], np.float32))
    assert term and not trunc and info["reason"] == "structural_limit"
    assert info["reward_terms"]["termination"] == -100.0
    assert info["reward_terms"]["turn"] < 0.0  # the turn was missed too
    assert sum(info["reward_terms"].values()) == r


def test_bad_actions_raise_and_out_of_box_is_clipped():
    env = PanelFlutterPullUpEnv(**SHORT)
    env.reset(seed=0)
    for bad in (np.array([np.nan]), np.array([np.inf]), np.array([0.1, 0.2]), np.zeros((1, 1)), 0.3, "x",
                np.array(["x"]), np.array([None])):
        with pytest.raises(ValueError, match="action"):
            env.step(bad)
    e1, e2 = PanelFlutterPullUpEnv(**SHORT), PanelFlutterPullUpEnv(**SHORT)
    e1.reset(seed=1), e2.reset(seed=1)
    o1 = e1.step(np.array([7.0], np.float32))
    o2 = e2.step(np.array([1.0], np.float32))
    assert np.array_equal(o1[0], o2[0]) and o1[1] == o2[1]
    venv = PanelFlutterPullUpVectorEnv(num_envs=3, **SHORT)
    venv.reset(seed=0)
    with pytest.raises(ValueError, match="finite"):
        venv.step(np.array([[0.0], [np.nan], [0.0]]))
    with pytest.raises(ValueError, match="shape"):
        venv.step(np.zeros((2, 1)))


@pytest.mark.parametrize(
    "kw, match",
    [
        ({"start": "middle"}, "middle"),
        ({"n_max": 0.5}, "0.5"),
        ({"dt": 0.02}, "0.02"),
        ({"control_interval": 0.0105}, "0.0105"),
        ({"w_chaos": -1.0}, "-1.0"),
        ({"observation": "pixels"}, "pixels"),
        ({"sensor_points": (0.5, 1.5)}, "1.5"),
        ({"maneuver_window": float("nan")}, "nan"),
        ({"required_turn": 0.0}, "0.0"),
    ],
)
def test_bad_kwargs_raise_value_error_naming_the_value(kw, match):
    with pytest.raises(ValueError, match=match):
        gym.make("PanelFlutterPullUp-v0", **kw)


def test_unknown_kwarg_raises():
    with pytest.raises(TypeError, match="lamda"):
        PanelFlutterPullUpEnv(lamda=3.0)


def test_starting_states_on_the_two_limit_cycles():
    """The large cycle has |w/h| max 0.641, the small one 0.365 (lead's facts, this model)."""
    p = PanelParams_default()
    big = attractor_samples(p, 1e-3, "large_lco")
    small = attractor_samples(p, 1e-3, "small_lco")
    s = fg.coefficients(p).sensor
    assert np.max(np.abs(big[:, :6] @ s)) == pytest.approx(0.641, abs=2e-3)
    assert np.max(np.abs(small[:, :6] @ s)) == pytest.approx(0.365, abs=2e-3)
    # exactly one period: the first and last samples are one step apart on the orbit
    assert 600 < big.shape[0] < 800
    env = PanelFlutterPullUpEnv()
    starts = {tuple(env.reset(seed=s)[1]["panel_state"]) for s in range(5)}
    assert len(starts) == 5  # random phase
    assert env.reset(seed=0, options={"start": "paper"})[1]["panel_state"][6] == 1.0


def PanelParams_default() -> fg.PanelParams:
    return PanelFlutterPullUpEnv().params


def test_chaos_estimate_separates_periodic_from_chaotic():
    """Online FTLE (5 tau EMA) stays near 0 on the limit cycle, clearly > 0 in the chaotic
    preset (numbers of experiments/env_defaults/study_env_defaults.py)."""
    def run(kw, steps=300):
        env = PanelFlutterPullUpEnv(maneuver_window=100.0, coast_window=0.0, **kw)
        env.reset(seed=0)
        vals = []
        for _ in range(steps):
            _, _, _, _, info = env.step(np.array([-1.0], np.float32))
            vals.append(info["chaos"])
        return np.array(vals[150:])

    periodic = run({})
    chaotic = run(PRESETS["chaotic"])
    assert np.abs(periodic).max() < 0.5
    assert chaotic.mean() > 1.0


def test_turn_impulse_is_exact_for_a_rate_limited_ramp():
    env = PanelFlutterPullUpEnv(**SHORT)
    env.reset(seed=0)
    r = env.cfg.rate_per_tau
    total = 0.0
    n = 1.0
    for _ in range(10):
        _, _, _, _, info = env.step(np.array([1.0], np.float32))
    # n ramps from 1 at rate r for 1 tau (never reaching 6): J = r t^2 / 2
    assert info["load_factor"] == pytest.approx(1.0 + r * 1.0, rel=1e-12)
    assert info["turn_impulse"] == pytest.approx(0.5 * r * 1.0**2, rel=1e-12)
    del total, n


def test_env_matches_simulate_with_the_same_load_history():
    """The env's trajectory equals fg.simulate with the piecewise-linear n(tau) it flew."""
    env = PanelFlutterPullUpEnv(**SHORT)
    _, info = env.reset(seed=2)
    x0 = info["panel_state"]
    times, loads, n = [0.0], [1.0], 1.0
    r = env.cfg.rate_per_tau
    for k, a in enumerate([1.0, 1.0, -1.0, 0.2, 0.2]):
        _, _, _, _, info = env.step(np.array([a], np.float32))
        target = 1.0 + (a + 1.0) * 2.5
        tr = abs(target - n) / r
        if tr < 0.1:
            times += [k * 0.1 + tr, (k + 1) * 0.1]
            loads += [target, target]
        else:
            times.append((k + 1) * 0.1)
            loads.append(info["load_factor"])
        n = info["load_factor"]
    t_arr = np.array(times)
    keep = np.concatenate(([True], np.diff(t_arr) > 1e-12))
    man = fg.ScheduledPullUp(tuple(t_arr[keep]), tuple(np.array(loads)[keep]))
    traj = fg.simulate(env.params, man, 0.5, dt=1e-3, x0=x0)
    np.testing.assert_allclose(np.concatenate((traj.a[-1], traj.adot[-1])), info["panel_state"], rtol=0, atol=1e-8)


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


def test_render_rgb_array(tmp_path):
    env = gym.make("PanelFlutterPullUp-v0", render_mode="rgb_array")
    env.reset(seed=0)
    for _ in range(5):
        env.step(np.array([0.5], np.float32))
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3
    assert frame.std() > 5  # something was drawn
    env.close()


@pytest.mark.skipif(importlib.util.find_spec("moviepy") is None, reason="moviepy not installed")
def test_record_video(tmp_path):
    env = gym.make("PanelFlutterPullUp-v0", render_mode="rgb_array", **SHORT)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        env = gym.wrappers.RecordVideo(env, str(tmp_path), episode_trigger=lambda e: True, disable_logger=True)
        env.reset(seed=0)
        done = False
        while not done:
            _, _, term, trunc, _ = env.step(np.array([0.0], np.float32))
            done = term or trunc
        env.close()
    assert list(tmp_path.glob("*.mp4"))


def test_presets_construct_and_step():
    for name, kw in PRESETS.items():
        env = PanelFlutterPullUpEnv(**kw)
        env.reset(seed=0)
        _, r, _, _, _ = env.step(np.array([0.0], np.float32))
        assert np.isfinite(r), name


def test_sensor_observation_and_explicit_initial_state():
    env = PanelFlutterPullUpEnv(observation="sensors")
    obs, _ = env.reset(seed=0, options={"x0": np.r_[0.1, np.zeros(11)]})
    assert obs.shape == (10,) == env.observation_space.shape
    # w/h = 0.1 sin(pi z) at z = 0.25, 0.5, 0.75
    np.testing.assert_allclose(obs[:3], 0.1 * np.sin(np.pi * np.array([0.25, 0.5, 0.75])), rtol=1e-6)
    with pytest.raises(ValueError, match="x0"):
        env.reset(options={"x0": np.zeros(3)})
    with pytest.raises(ValueError, match="middle"):
        env.reset(options={"start": "middle"})
