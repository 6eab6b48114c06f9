"""Training: the hyperparameter files are RL Zoo blocks; train runs and resumes; a signal saves a
checkpoint, a damaged newest checkpoint falls back to the previous one, the EvalCallback keeps
its best score and history, run.json keeps the whole curve and the total wall time; every number
train reports is the unshaped task return; a bad --ship name is refused before training."""

from __future__ import annotations

import hashlib
import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

pytest.importorskip("stable_baselines3")

import flutter_gym  # noqa: E402, F401
from flutter_gym.cli import main  # noqa: E402
from flutter_gym.envs import make_sb3_vec_env  # noqa: E402
from flutter_gym.training.train import load_hyperparams, split_hyperparams, train  # noqa: E402


def test_hyperparams_are_rl_zoo_blocks():
    for algo in ("ppo", "sac", "td3"):
        hp = load_hyperparams(algo)
        model, run = split_hyperparams(hp)
        assert "n_timesteps" in run and "policy" in model
        assert "n_envs" not in model and "env_wrapper" not in model


@pytest.mark.slow
def test_train_runs_and_resumes(tmp_path):
    cmd = [
        sys.executable,
        "-m",
        "flutter_gym.cli",
        "train",
        "--algo",
        "ppo",
        "--timesteps",
        "2048",
        "--n-envs",
        "8",
        "--eval-freq",
        "1024",
        "--eval-episodes",
        "4",
        "--checkpoint-freq",
        "1024",
        "--no-progress-bar",
        "--out",
        str(tmp_path / "run"),
        "--seed",
        "3",
    ]
    subprocess.run(cmd, check=True, capture_output=True, timeout=600)
    run = json.loads((tmp_path / "run" / "run.json").read_text())
    assert run["seed"] == 3 and run["timesteps"] >= 2048
    assert (tmp_path / "run" / "vecnormalize.pkl").is_file()
    assert list((tmp_path / "run" / "checkpoints").glob("model_*_steps.zip"))
    out = subprocess.run(
        cmd[: cmd.index("2048")] + ["4096"] + cmd[cmd.index("2048") + 1 :] + ["--resume"],
        check=True,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert "resumed from" in out.stderr
    assert json.loads((tmp_path / "run" / "run.json").read_text())["timesteps"] >= 4096


def test_train_ship_name_checked_before_training(capsys, tmp_path):
    pytest.importorskip("stable_baselines3")
    rc = main(["train", "--ship", "../x", "--timesteps", "8", "--out", str(tmp_path / "r")])
    assert rc == 2 and "--ship name" in capsys.readouterr().err and not (tmp_path / "r").exists()


def _small_yml(tmp_path: Path) -> Path:
    from flutter_gym.training.train import hyperparams_path

    hp = yaml.safe_load(hyperparams_path(None, "ppo").read_text())
    block = hp["PanelFlutterPullUp-v0"]
    block.update(n_envs=4, n_steps=32, batch_size=64, n_epochs=1)
    yml = tmp_path / "tiny.yml"
    yml.write_text(yaml.safe_dump(hp))
    return yml


def _sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def test_ship_name_is_checked_before_training(tmp_path):
    from flutter_gym.training.train import train

    with pytest.raises(ValueError, match="--ship name"):
        train("ppo", hyperparams=_small_yml(tmp_path), out=tmp_path / "run", timesteps=8, ship="../evil")
    assert not (tmp_path / "run").exists()


@pytest.mark.slow
def test_interrupt_then_resume_keeps_everything(tmp_path):
    from flutter_gym.training.train import _checkpoints, train

    out = tmp_path / "run"
    kw = dict(
        hyperparams=_small_yml(tmp_path),
        out=out,
        seed=1,
        eval_freq=128,
        eval_episodes=2,
        checkpoint_freq=128,
        progress_bar=False,
    )

    def interrupt_after_two_checkpoints() -> None:
        deadline = time.time() + 300
        while time.time() < deadline and len(_checkpoints(out / "checkpoints")) < 2:
            time.sleep(0.05)
        os.kill(os.getpid(), signal.SIGTERM)

    threading.Thread(target=interrupt_after_two_checkpoints, daemon=True).start()
    rec1 = train("ppo", timesteps=1_000_000, **kw)
    # SIGTERM: a final checkpoint at the step training stopped, no torn files, no final model
    assert rec1["interrupted"] == "SIGTERM"
    ckpts = _checkpoints(out / "checkpoints")
    assert ckpts[0][1] == rec1["timesteps"] and len(ckpts) >= 2
    assert not list(out.rglob("*.tmp")) and not (out / "model.zip").exists()
    state1 = json.loads((out / "train_state.json").read_text())
    curve1 = rec1["eval_curve"]
    assert len(curve1["timesteps"]) >= 2
    best1 = state1["best_mean_reward"]
    assert best1 == pytest.approx(max(curve1["mean_return"]))
    best_zip = _sha(out / "best_model.zip")

    # a kill during the save of the newest checkpoint: torn zip
    newest = ckpts[0][0]
    newest.write_bytes(newest.read_bytes()[: newest.stat().st_size // 2])
    prev_steps = ckpts[1][1]
    with pytest.warns(UserWarning, match=rf"checkpoint .*{newest.name} is damaged"):
        rec2 = train("ppo", timesteps=prev_steps + 512, resume=True, **kw)
    assert rec2["interrupted"] is None and rec2["resumed_from"].endswith(f"model_{prev_steps}_steps.zip")
    assert rec2["timesteps"] >= prev_steps + 512 and (out / "model.zip").is_file()

    # the whole curve: the first run's evaluations up to the checkpoint, then the new ones
    t2, m2 = rec2["eval_curve"]["timesteps"], rec2["eval_curve"]["mean_return"]
    kept = [(t, m) for t, m in zip(curve1["timesteps"], curve1["mean_return"]) if t <= prev_steps]
    assert list(zip(t2, m2))[: len(kept)] == kept and kept
    new = [m for t, m in zip(t2, m2) if t > prev_steps]
    assert new and t2 == sorted(t2)
    # best_model changes only when a new evaluation beats the old best
    if max(new) > best1:
        assert rec2["best_mean_return"] == pytest.approx(max(new), rel=1e-6)
        assert _sha(out / "best_model.zip") != best_zip
    else:
        assert rec2["best_mean_return"] == pytest.approx(best1, rel=1e-6) and _sha(out / "best_model.zip") == best_zip
    # wall time of both runs
    assert rec2["wall_seconds"] >= state1["wall_seconds"] + rec2["wall_seconds_this_run"] - 0.5
    assert json.loads((out / "run.json").read_text())["wall_seconds"] == rec2["wall_seconds"]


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

    hp = tmp_path / "shaped.yml"
    hp.write_text(YML)
    rec = train(
        "ppo",
        seed=0,
        hyperparams=hp,
        out=tmp_path / "run",
        eval_freq=32,
        eval_episodes=2,
        checkpoint_freq=10**6,
        progress_bar=False,
    )
    curve = np.array(rec["eval_curve"]["mean_return"])
    # on the small cycle in level flight the shaping would add >= 50 per step and 1000 at the
    # end: the task return of these 25-step episodes is a few units below zero
    assert curve.size >= 1 and np.all(curve < 0.0) and np.all(curve > -50.0)
    saved = json.loads((tmp_path / "run" / "run.json").read_text())["eval_curve"]["mean_return"]
    assert saved == rec["eval_curve"]["mean_return"]
    env = VecMonitor(
        make_sb3_vec_env(2, seed=50_000, start="small_lco", maneuver_window=0.5, coast_window=2.0, required_turn=0.01)
    )
    model = PPO.load(str(tmp_path / "run" / "best_model.zip"), device="cpu")
    task_return, _ = evaluate_policy(model, env, n_eval_episodes=2, deterministic=True)
    assert task_return < 0.0
