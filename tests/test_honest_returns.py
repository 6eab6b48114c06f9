"""Every number train reports is the unshaped task return, whatever the training shaping."""

from __future__ import annotations

import json

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from flutter_gym.training.train import train  # noqa: E402

YML = """
PanelFlutterPullUp-v0:
  n_envs: 2
  n_timesteps: 64
  env_kwargs:
    start: small_lco
    maneuver_window: 0.5
    coast_window: 2.0
    required_turn: 0.01
  env_wrapper:
    - flutter_gym.training.wrappers.SmallCycleBonusWrapper:
        bonus: 1000.0
        per_step: 50.0
        window: 0.5
  policy: 'MlpPolicy'
  n_steps: 32
  batch_size: 64
  n_epochs: 1
"""


@pytest.mark.slow
def test_eval_curve_and_best_model_use_the_task_return(tmp_path):
    from stable_baselines3 import PPO
    from stable_baselines3.common.evaluation import evaluate_policy
    from stable_baselines3.common.vec_env import VecMonitor

    from flutter_gym.envs import make_sb3_vec_env

    hp = tmp_path / "shaped.yml"
    hp.write_text(YML)
    rec = train("ppo", seed=0, hyperparams=hp, out=tmp_path / "run", eval_freq=32, eval_episodes=2,
                checkpoint_freq=10**6, progress_bar=False)
    curve = np.array(rec["eval_curve"]["mean_return"])
    # on the small cycle in level flight the shaping would add >= 50 per step and 1000 at the
    # end: the task return of these 25-step episodes is a few units below zero
    assert curve.size >= 1 and np.all(curve < 0.0) and np.all(curve > -50.0)
    saved = json.loads((tmp_path / "run" / "run.json").read_text())["eval_curve"]["mean_return"]
    assert saved == rec["eval_curve"]["mean_return"]
    env = VecMonitor(make_sb3_vec_env(2, seed=50_000, start="small_lco", maneuver_window=0.5, coast_window=2.0,
                                      required_turn=0.01))
    model = PPO.load(str(tmp_path / "run" / "best_model.zip"), device="cpu")
    task_return, _ = evaluate_policy(model, env, n_eval_episodes=2, deterministic=True)
    assert task_return < 0.0
