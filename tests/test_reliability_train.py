"""Training resumes without loss: a signal saves a checkpoint, a damaged newest checkpoint
falls back to the previous one, the EvalCallback keeps its best score and history, and
run.json keeps the whole curve and the total wall time."""

from __future__ import annotations

import hashlib
import importlib.util
import json
import os
import signal
import threading
import time
from pathlib import Path

import pytest
import yaml

pytestmark = pytest.mark.skipif(importlib.util.find_spec("stable_baselines3") is None, reason="needs the train extra")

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
    kw = dict(hyperparams=_small_yml(tmp_path), out=out, seed=1, eval_freq=128, eval_episodes=2,
              checkpoint_freq=128, progress_bar=False)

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
