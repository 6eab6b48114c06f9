"""The asymmetric SAC policy: its actor never sees the context; its critics do."""

from __future__ import annotations

import numpy as np
import pytest
import torch as th

from flutter_gym.envs import make_sb3_vec_env

pytest.importorskip("stable_baselines3")


def _model():
    from stable_baselines3 import SAC

    from flutter_gym.training.policies import POLICY_ALIAS

    env = make_sb3_vec_env(2, seed=0, randomized=True, context_in_obs=True)
    return SAC(POLICY_ALIAS, env, seed=0, learning_starts=10, policy_kwargs={"net_arch": [16, 16]}, device="cpu"), env


def test_the_actor_ignores_the_context_and_the_critic_reads_it(tmp_path):
    from stable_baselines3 import SAC

    model, env = _model()
    obs = env.reset()
    assert obs.shape[1] == model.actor.features_extractor.keep + 3
    other = obs.copy()
    other[:, -3:] = np.array([0.9, -0.7, 0.3], dtype=np.float32)
    a1, _ = model.predict(obs, deterministic=True)
    a2, _ = model.predict(other, deterministic=True)
    np.testing.assert_array_equal(a1, a2)
    act = th.zeros((2, 1))
    q1 = model.critic(th.as_tensor(obs), act)[0]
    q2 = model.critic(th.as_tensor(other), act)[0]
    assert not th.allclose(q1, q2)
    model.learn(64)  # trains without error, and the actor stays blind
    a1, _ = model.predict(obs, deterministic=True)
    a2, _ = model.predict(other, deterministic=True)
    np.testing.assert_array_equal(a1, a2)
    model.save(tmp_path / "m.zip")
    back = SAC.load(tmp_path / "m.zip", device="cpu")
    np.testing.assert_array_equal(back.predict(other, deterministic=True)[0], a1)


def test_the_policy_refuses_a_shared_extractor_and_a_short_observation():
    from gymnasium import spaces

    from flutter_gym.training.policies import HiddenContextExtractor

    with pytest.raises(ValueError, match="longer than n_hidden=3"):
        HiddenContextExtractor(spaces.Box(-1.0, 1.0, (3,)))
    model, env = _model()
    from stable_baselines3 import SAC

    with pytest.raises(ValueError, match="share_features_extractor must be False"):
        SAC("HiddenContextMlpPolicy", env, policy_kwargs={"share_features_extractor": True}, device="cpu")


def test_train_refuses_the_policy_for_another_algorithm(tmp_path):
    from flutter_gym.training.train import train

    hp = tmp_path / "hp.yml"
    hp.write_text(
        "PanelFlutterPullUpRandomized-v1:\n  n_envs: 2\n  n_timesteps: 64\n  policy: 'HiddenContextMlpPolicy'\n"
    )
    with pytest.raises(ValueError, match="is for --algo sac, got --algo ppo"):
        train("ppo", seed=0, hyperparams=hp, out=tmp_path / "run")


def test_with_stacked_frames_the_actor_ignores_every_frames_context(tmp_path):
    from stable_baselines3 import SAC
    from stable_baselines3.common.vec_env import VecFrameStack

    from flutter_gym.training.policies import POLICY_ALIAS

    env = VecFrameStack(make_sb3_vec_env(2, seed=0, randomized=True, context_in_obs=True), 4)
    model = SAC(
        POLICY_ALIAS, env, seed=0, learning_starts=10, device="cpu", policy_kwargs={"net_arch": [16, 16], "frames": 4}
    )
    ex = model.actor.features_extractor
    assert (ex.frames, ex.width, ex.keep) == (4, ex.width, ex.width - 3) and ex.features_dim == 4 * ex.keep
    obs = env.reset()
    for _ in range(3):
        obs, *_ = env.step(np.zeros((2, 1), dtype=np.float32))
    other = obs.copy().reshape(2, 4, -1)
    other[:, :, -3:] = np.array([0.9, -0.7, 0.3], dtype=np.float32)
    other = other.reshape(2, -1)
    a1, _ = model.predict(obs, deterministic=True)
    np.testing.assert_array_equal(model.predict(other, deterministic=True)[0], a1)
    sensors = obs.copy()
    sensors[:, 0] += 0.5  # the oldest frame's first sensor: the actor does read the history
    assert not np.array_equal(model.predict(sensors, deterministic=True)[0], a1)
    model.save(tmp_path / "m.zip")
    back = SAC.load(tmp_path / "m.zip", device="cpu")
    assert back.actor.features_extractor.frames == 4
    np.testing.assert_array_equal(back.predict(other, deterministic=True)[0], a1)


def test_the_extractor_refuses_frames_that_do_not_divide_the_observation():
    from gymnasium import spaces

    from flutter_gym.training.policies import HiddenContextExtractor

    with pytest.raises(ValueError, match="of 3 equal frames"):
        HiddenContextExtractor(spaces.Box(-1.0, 1.0, (20,)), frames=3)
    with pytest.raises(ValueError, match="frames must be an int >= 1, got 0"):
        HiddenContextExtractor(spaces.Box(-1.0, 1.0, (20,)), frames=0)


def test_train_refuses_frames_that_differ_from_the_frame_stack(tmp_path):
    from flutter_gym.training.train import train

    hp = tmp_path / "hp.yml"
    hp.write_text(
        "PanelFlutterPullUpRandomized-v1:\n  n_envs: 2\n  n_timesteps: 64\n  frame_stack: 4\n"
        "  env_kwargs:\n    context_in_obs: true\n"
        "  policy: 'HiddenContextMlpPolicy'\n  policy_kwargs: \"dict(frames=2)\"\n"
    )
    with pytest.raises(ValueError, match=r"frames equal to frame_stack \(4\), got frames=2"):
        train("sac", seed=0, hyperparams=hp, out=tmp_path / "run")


def test_train_flies_the_landing_task_on_its_own_lanes(tmp_path):
    from flutter_gym.envs.landing import PanelFlutterPullUpLandingVectorEnv
    from flutter_gym.training.train import hyperparams_env_id, train

    hp = tmp_path / "hp.yml"
    hp.write_text(
        "PanelFlutterPullUpLanding-v0:\n  n_envs: 2\n  n_timesteps: 40\n  action_repeat: 5\n"
        "  env_kwargs:\n    context_in_obs: true\n    window: 2.0\n    coast_window: 0.0\n"
        "  policy: 'HiddenContextMlpPolicy'\n  learning_starts: 10\n  buffer_size: 1000\n"
        '  policy_kwargs: "dict(net_arch=[8, 8])"\n'
    )
    assert hyperparams_env_id(hp, "sac") == "PanelFlutterPullUpLanding-v0"
    # `window` is a keyword of the landing task only: v0's lanes would refuse it
    run = train("sac", seed=0, hyperparams=hp, out=tmp_path / "run", eval_freq=20, eval_episodes=2, progress_bar=False)
    assert run["env_id"] == "PanelFlutterPullUpLanding-v0" and run["timesteps"] >= 40
    # a 2 tau window cannot deliver the turn J >= 10: every evaluated episode pays the missed
    # turn (-50) and cannot be rescued by the landing term (+50 at most)
    assert run["eval_curve"]["mean_return"] and max(run["eval_curve"]["mean_return"]) < 0.0
    lanes = make_sb3_vec_env(2, seed=0, env_id="PanelFlutterPullUpLanding-v0", context_in_obs=True).lanes
    assert isinstance(lanes, PanelFlutterPullUpLandingVectorEnv)
