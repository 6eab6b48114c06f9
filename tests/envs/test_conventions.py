"""Conventions of the env package: registration, the Gymnasium and SB3 checkers, spaces and the info
contract, ``max_episode_steps`` honoured or refused (never capped), presets and params as plain
numbers, and bad actions, kwargs and initial states refused naming the value."""

from __future__ import annotations

import subprocess
import sys
import warnings

import gymnasium as gym
import numpy as np
import pytest

import flutter_gym  # noqa: F401  (registers the env)
import flutter_gym as fg
from flutter_gym.envs import PRESETS, PanelFlutterPullUpEnv, PanelFlutterPullUpVectorEnv, make_sb3_vec_env
from flutter_gym.envs.config import panel_time_scale
from flutter_gym.params import PanelParams
from tests.helpers import SHORT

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
        gym.make_vec(
            "PanelFlutterPullUp-v0", num_envs=2, vectorization_mode="vector_entry_point", max_episode_steps=400
        )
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
        assert (
            gym.make("PanelFlutterPullUp-v0", preset=name).unwrapped.cfg
            == gym.make("PanelFlutterPullUp-v0", **PRESETS[name]).unwrapped.cfg
        )
    v = make_sb3_vec_env(2, preset="maneuver_induced_flutter", **SHORT)
    assert v.params.lam == 355.0 and v.params.pressure == 60.0
    with pytest.raises(ValueError, match="preset must be one of"):
        gym.make("PanelFlutterPullUp-v0", preset="windy")
    with pytest.raises(ValueError, match=r"params has unknown field\(s\) \['lambda'\]"):
        gym.make("PanelFlutterPullUp-v0", params={"lambda": 200})
    with pytest.raises(TypeError, match="params must be a PanelParams or a dict"):
        gym.make("PanelFlutterPullUp-v0", params=200)


def test_make_without_prior_import_registers():
    code = (
        "import gymnasium as gym; e = gym.make('flutter_gym:PanelFlutterPullUp-v0'); e.reset(seed=0); "
        "print(type(e.unwrapped).__name__)"
    )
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


def test_bad_actions_raise_and_out_of_box_is_clipped():
    env = PanelFlutterPullUpEnv(**SHORT)
    env.reset(seed=0)
    for bad in (
        np.array([np.nan]),
        np.array([np.inf]),
        np.array([0.1, 0.2]),
        np.zeros((1, 1)),
        0.3,
        "x",
        np.array(["x"]),
        np.array([None]),
    ):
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


def test_action_scaling_maps_the_load_factor_range_onto_the_box():
    from flutter_gym.envs.config import EnvConfig

    cfg = EnvConfig(n_min=1.0, n_max=6.0)
    n = np.array([1.0, 1.25, 3.5, 6.0])
    np.testing.assert_allclose(cfg.action_of(n), [-1.0, -0.9, 0.0, 1.0], atol=1e-15)
    np.testing.assert_allclose(cfg.load_factor_of(cfg.action_of(n)), n, rtol=0, atol=1e-15)
    assert cfg.load_factor_of(0.2) == 4.0
