"""Behaviour cloning of the phase-timed demonstrator: the clone fits and loads for evaluation;
train clones, then trains on."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

import flutter_gym  # noqa: F401
from flutter_gym.envs import make_sb3_vec_env
from flutter_gym.evaluation.harness import load_learned, run_episodes
from flutter_gym.paths import hyperparams_file


@pytest.mark.slow
def test_behaviour_cloning_fits_the_demonstrator_and_loads_for_evaluation(expert, tmp_path):
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecNormalize

    from flutter_gym.training.imitation import behaviour_clone
    from flutter_gym.training.wrappers import DiscreteActionsVecEnv

    values = np.array([expert.a_level, expert.a_peak])
    env = VecNormalize(DiscreteActionsVecEnv(make_sb3_vec_env(4, seed=0), values), norm_reward=False)
    model = PPO("MlpPolicy", env, n_steps=16, batch_size=64, seed=0, device="cpu")
    rec = behaviour_clone(
        model,
        expert,
        expert.cfg,
        values,
        list(range(100, 148)),
        episodes=16,
        dagger_rounds=1,
        epochs=16,
        log=lambda m: None,
    )
    assert [r["epochs"] for r in rec["rounds"]] == [16, 8]
    assert rec["rounds"][-1]["train_accuracy"] > 0.98
    assert rec["rounds"][1]["samples"] > rec["rounds"][0]["samples"]
    assert env.obs_rms.count > 1000 and np.all(env.obs_rms.var > 0)
    model.save(str(tmp_path / "m.zip"))
    env.save(str(tmp_path / "vn.pkl"))
    with pytest.raises(ValueError, match="discrete action space; its action_values"):
        load_learned(tmp_path / "m.zip", tmp_path / "vn.pkl")
    (tmp_path / "run.json").write_text(json.dumps({"action_values": values.tolist()}))
    pol = load_learned(tmp_path / "m.zip", tmp_path / "vn.pkl")
    a = pol.action_fn()(np.zeros((3, 16), np.float32), 0, 0.0)
    assert set(np.unique(a)) <= set(values)


@pytest.mark.slow
def test_train_clones_the_demonstrator_then_trains_on(tmp_path):
    """ppo_expert.yml's path with small numbers: cloning, its evaluation as the first best
    model, frozen statistics, then PPO; run.json carries the action values for evaluate."""
    import yaml

    hp = yaml.safe_load(hyperparams_file("ppo_expert").read_text())
    block = hp["PanelFlutterPullUp-v0"]
    block["behaviour_cloning"] = {"episodes": 8, "dagger_rounds": 1, "epochs": 2}
    yml = tmp_path / "small.yml"
    yml.write_text(yaml.safe_dump(hp))
    cmd = [
        sys.executable,
        "-m",
        "flutter_gym.cli",
        "train",
        "--algo",
        "ppo",
        "--hyperparams",
        str(yml),
        "--timesteps",
        "512",
        "--n-envs",
        "4",
        "--eval-freq",
        "100000",
        "--eval-episodes",
        "2",
        "--no-progress-bar",
        "--out",
        str(tmp_path / "run"),
    ]
    out = subprocess.run(cmd, check=True, capture_output=True, text=True, timeout=600)
    assert "behaviour cloning: round 1" in out.stderr and "saved as the first best model" in out.stderr
    run = json.loads((tmp_path / "run" / "run.json").read_text())
    assert run["action_values"] == [-1.0, -0.6] and run["expert"]["name"] == "phase_timed"
    assert [r["epochs"] for r in run["behaviour_cloning"]["rounds"]] == [2, 1]
    pol = load_learned(tmp_path / "run" / "best_model.zip", tmp_path / "run" / "best_vecnormalize.pkl")
    b = run_episodes(pol.action_fn(), [1_000_000], {}, level_time=6.0)
    assert np.nanmax(b.load_factor[0]) <= 2.0 + 1e-9  # only the two commands: n never exceeds 2
    with pytest.raises(ValueError, match="action_values .* need --algo ppo, got 'sac'"):
        from flutter_gym.training.train import train

        train("sac", hyperparams=yml, out=tmp_path / "sac", timesteps=8)
