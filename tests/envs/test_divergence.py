"""No NaN reaches an agent: the diverged termination in the scalar, vector and SB3 envs."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

from flutter_gym.envs import PanelFlutterPullUpEnv, PanelFlutterPullUpVectorEnv, make_sb3_vec_env
from flutter_gym.params import PanelParams
from tests.helpers import needs

#: a pressure that blows the panel up within one control interval
BLOWUP = dict(structural_limit=1e9, start="paper", params=PanelParams(lam=150, rx=-3 * math.pi**2, pressure=3e6))


X_BIG = [100.0] + [0.0] * 11  # a_1 = 100: RK4 at dt = 1e-3 goes unstable on the cubic stiffness


def _info_numbers(info: dict) -> list[float]:
    out: list[float] = []
    for key, val in info.items():
        if key.startswith("_") or key == "reason":
            continue
        if isinstance(val, dict):
            out += [float(v) for v in np.ravel(list(val.values()))]
        else:
            out += [float(v) for v in np.ravel(val)]
    return out


def _check_diverged(obs, reward, term, trunc, info, space, x_before):
    assert term and not trunc and info["reason"] == "diverged"
    assert math.isfinite(reward)
    terms = info["reward_terms"]
    assert terms["termination"] == -100.0 and terms["deflection"] == 0.0
    # the finite terms before the divergence: effort of the command 1 -> 3.5 and the turn left
    assert terms["effort"] == pytest.approx(-0.1 * 0.5**2)
    assert -50.0 < terms["turn"] < -49.9
    assert reward == sum(terms.values())
    assert all(math.isfinite(v) for v in _info_numbers(info))
    assert -1e6 <= info["w_min"] <= info["w_max"] <= 1e6
    assert 0.0 <= info["w_mean_square"] <= 1e12
    assert np.all(np.isfinite(obs)) and space.contains(obs)
    assert np.all(np.isfinite(info["panel_state"]))
    if x_before is not None:  # the state blew up to inf/NaN: the last finite one is kept
        np.testing.assert_array_equal(info["panel_state"], x_before)


def test_scalar_env_diverged_pressure_is_finite():
    env = gym.make("PanelFlutterPullUp-v0", **BLOWUP)
    obs0, info0 = env.reset(seed=0)
    out = env.step(np.array([0.0], dtype=np.float32))
    _check_diverged(*out, env.observation_space, info0["panel_state"])
    np.testing.assert_array_equal(out[0][:12], obs0[:12])  # the last finite observation


def test_scalar_env_diverged_from_large_x0_is_finite():
    env = gym.make("PanelFlutterPullUp-v0")
    _, info0 = env.reset(seed=0, options={"x0": X_BIG})
    obs, *rest = env.step(np.array([0.0], dtype=np.float32))
    _check_diverged(obs, *rest, env.observation_space, info0["panel_state"])
    assert obs[0] == 10.0  # a_1 r^2 / 0.5 = 200, clipped


def test_vector_env_diverged_equals_scalar_bit_for_bit():
    venv = PanelFlutterPullUpVectorEnv(num_envs=3, **BLOWUP)
    venv.reset(seed=0)
    obs, rew, term, trunc, info = venv.step(np.zeros((3, 1), dtype=np.float32))
    assert np.all(term) and np.all(np.isfinite(rew)) and np.all(np.isfinite(obs))
    assert all(math.isfinite(v) for v in _info_numbers(info))
    env = PanelFlutterPullUpEnv(**BLOWUP)
    env.reset(seed=0)
    o1, r1, *_ = env.step(np.array([0.0], dtype=np.float32))
    assert rew[0] == r1 and np.array_equal(obs[0], o1)
    # the next step autoresets the lanes: finite again
    obs2, rew2, *_ = venv.step(np.zeros((3, 1), dtype=np.float32))
    assert np.all(rew2 == 0.0) and np.all(np.isfinite(obs2))


def test_vector_env_lane_from_large_x0():
    venv = PanelFlutterPullUpVectorEnv(num_envs=2)
    venv.reset(seed=0)
    venv.core.reset_lane(0, np.asarray(X_BIG))
    obs, rew, term, trunc, info = venv.step(np.zeros((2, 1), dtype=np.float32))
    assert term[0] and not term[1] and info["reason"][0] == "diverged"
    assert np.all(np.isfinite(rew)) and np.all(np.isfinite(obs))
    assert all(math.isfinite(v) for v in _info_numbers(info))
    assert rew[0] == pytest.approx(-100.0 - 0.025 + info["reward_terms"]["turn"][0])


@needs("stable_baselines3")
def test_sb3_adapter_diverged_is_finite():
    venv = make_sb3_vec_env(2, seed=0, **BLOWUP)
    venv.reset()
    venv.step_async(np.zeros((2, 1), dtype=np.float32))
    obs, rew, dones, infos = venv.step_wait()
    assert np.all(dones) and np.all(np.isfinite(rew)) and np.all(np.isfinite(obs))
    for info in infos:
        assert info["reason"] == "diverged" and np.all(np.isfinite(info["terminal_observation"]))
        assert np.all(np.isfinite(info["panel_state"]))
        assert all(math.isfinite(v) for v in info["reward_terms"].values())
