"""Training-time wrappers: ``action_repeat`` (a decision every k control steps, the task's reward
summed over them), the small-cycle bonus in its gym and vec forms, discrete actions."""

from __future__ import annotations

import json

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from stable_baselines3.common.vec_env import VecMonitor  # noqa: E402

import flutter_gym  # noqa: E402, F401
from flutter_gym.envs import make_sb3_vec_env  # noqa: E402
from flutter_gym.envs.panel_env import parse_config  # noqa: E402
from flutter_gym.training.wrappers import ActionRepeatVecEnv, check_action_repeat  # noqa: E402

KW = dict(maneuver_window=1.0, coast_window=1.0, transient=1.0, required_turn=0.5)


def _actions(num: int, j: int) -> np.ndarray:
    return np.full((num, 1), -0.8 + 0.3 * np.sin(j), dtype=np.float32)


def test_repeat_sums_the_task_reward_and_holds_the_action():
    k, n = 5, 3
    plain = make_sb3_vec_env(n, seed=7, randomized=True, **KW)
    rep = ActionRepeatVecEnv(VecMonitor(make_sb3_vec_env(n, seed=7, randomized=True, **KW)), k)
    plain.reset()
    rep.reset()
    steps = 20  # episode = 2 tau = 20 control steps = 4 decisions
    want = np.zeros(n)
    for j in range(steps):
        _, r, done, _ = plain.step(_actions(n, j // k))
        want += r
    got = np.zeros(n)
    for j in range(steps // k):
        obs, r, done, info = rep.step(_actions(n, j))
        got += r
    np.testing.assert_allclose(got, want, rtol=1e-5)
    assert done.all()
    # the Monitor below records the task return of the finished episode
    np.testing.assert_allclose([i["episode"]["r"] for i in info], want, rtol=1e-5)
    assert [i["episode"]["l"] for i in info] == [steps] * n
    assert all("terminal_observation" in i for i in info)


@pytest.mark.parametrize("bad", [0, -1, 2.5, True, "3"])
def test_action_repeat_rejects_bad_values(bad):
    with pytest.raises(ValueError, match="action_repeat must be an int >= 1"):
        check_action_repeat(bad)


@pytest.mark.slow
def test_train_records_the_decision_rate(tmp_path):
    """A short PPO run with action_repeat: run.json carries it, and the evaluation reads the
    Monitor below the repeat: whole task episodes of 20 control steps (4 decisions)."""

    import yaml

    from flutter_gym.training.train import train

    block = {
        "env_kwargs": dict(KW),
        "n_envs": 2,
        "n_timesteps": 16,
        "action_repeat": 5,
        "policy": "MlpPolicy",
        "normalize": False,
        "n_steps": 8,
        "batch_size": 8,
        "n_epochs": 1,
    }
    yml = tmp_path / "rep.yml"
    yml.write_text(yaml.safe_dump({"PanelFlutterPullUpRandomized-v1": block}))
    train("ppo", hyperparams=yml, out=tmp_path / "run", eval_freq=8, eval_episodes=2, progress_bar=False)
    run = json.loads((tmp_path / "run" / "run.json").read_text())
    assert run["action_repeat"] == 5 and run["timesteps"] == 16
    ev = np.load(tmp_path / "run" / "eval" / "evaluations.npz")
    assert ev["ep_lengths"].min() == ev["ep_lengths"].max() == 20
    assert np.all(ev["results"] < 0.0)


def test_small_cycle_bonus_gym_and_vec_forms_agree():
    from flutter_gym.training.wrappers import (
        SmallCycleBonusVecEnv,
        SmallCycleBonusWrapper,
    )

    kw = {"maneuver_window": 2.0, "coast_window": 4.0, "start": "small_lco"}
    cfg = parse_config(kw)
    env = SmallCycleBonusWrapper(
        gym.make("PanelFlutterPullUp-v0", max_episode_steps=cfg.episode_steps, **kw),
        bonus=7.0,
        per_step=0.25,
        window=1.0,
    )
    venv = SmallCycleBonusVecEnv(make_sb3_vec_env(1, seed=11, **kw), bonus=7.0, per_step=0.25, window=1.0)
    env.reset(seed=11)
    venv.reset()
    a = np.array([-1.0], dtype=np.float32)  # level flight: stays on the small cycle
    tot_g = tot_v = 0.0
    for _ in range(cfg.episode_steps):
        _, r, _term, trunc, info = env.step(a)
        _, rv, dv, iv = venv.step(a[None, :])
        tot_g += r
        tot_v += float(rv[0])
    assert trunc and dv[0]
    assert info.get("small_cycle_bonus") == 7.25 and iv[0].get("small_cycle_bonus") == 7.25
    assert tot_g == pytest.approx(tot_v, rel=1e-6)
    # the level-flight condition: at n = 3 the buckled fixed point (|w/h| < 0.5) earns nothing
    venv = SmallCycleBonusVecEnv(make_sb3_vec_env(1, seed=11, **kw), bonus=7.0, per_step=0.25, window=1.0)
    venv.reset()
    for _ in range(cfg.episode_steps - 1):
        _, _, dv, iv = venv.step(np.array([[-0.2]], dtype=np.float32))
        assert "small_cycle_bonus" not in iv[0] or iv[0]["load_factor"] == 1.0


def test_discrete_actions_command_the_exact_box_values():
    from flutter_gym.envs import make_sb3_vec_env
    from flutter_gym.training.wrappers import DiscreteActionsVecEnv

    venv = DiscreteActionsVecEnv(make_sb3_vec_env(3, seed=0), [-1.0, -0.6, 1.0])
    assert venv.action_space.n == 3
    venv.reset()
    venv.step(np.array([2, 0, 1]))
    np.testing.assert_array_equal(venv.venv.core.act, np.float32([1.0, -1.0, -0.6]).astype(float))
    with pytest.raises(ValueError, match="action_values must be >= 2 distinct finite numbers in"):
        DiscreteActionsVecEnv(make_sb3_vec_env(1), [0.5, 0.5])
