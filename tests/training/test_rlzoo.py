"""RL Zoo: every preset fits in a hyperparameter YAML, RL Zoo reads the shipped hyperparameter
file (slow), and (slow) ``-optimize`` from two processes sharing one sqlite Optuna storage, then
``enjoy --no-render`` on the best trial."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import yaml

import flutter_gym  # noqa: F401  (registers the env)
from flutter_gym.envs import PRESETS
from flutter_gym.paths import hyperparams_file
from tests.helpers import ROOT, SHORT


@pytest.mark.parametrize("name", sorted(PRESETS))
def test_every_preset_fits_in_a_yaml(name):
    doc = yaml.safe_load(f"PanelFlutterPullUp-v0:\n  env_kwargs:\n    preset: {name}\n")
    env = gym.make("PanelFlutterPullUp-v0", **doc["PanelFlutterPullUp-v0"]["env_kwargs"]).unwrapped
    assert env.cfg == gym.make("PanelFlutterPullUp-v0", **PRESETS[name]).unwrapped.cfg
    # the same preset as plain numbers
    kw = dict(PRESETS[name])
    if "params" in kw:
        p = kw["params"]
        kw["params"] = {"lam": p.lam, "rx": p.rx, "pressure": p.pressure}
    text = yaml.safe_dump({"env_kwargs": kw})
    numbers = yaml.safe_load(text)["env_kwargs"]
    assert gym.make("PanelFlutterPullUp-v0", **numbers).unwrapped.cfg == env.cfg


def _env() -> dict[str, str]:
    path = os.environ.get("PYTHONPATH", "")
    return {**os.environ, "PYTHONPATH": str(ROOT) + (os.pathsep + path if path else "")}


@pytest.mark.slow
def test_optimize_two_workers_one_sqlite_study_then_enjoy(tmp_path):
    optuna = pytest.importorskip("optuna")
    hp = tmp_path / "ppo.yml"
    hp.write_text(
        yaml.safe_dump(
            {
                "PanelFlutterPullUp-v0": {
                    "n_envs": 1,
                    "n_timesteps": 128,
                    "policy": "MlpPolicy",
                    "n_epochs": 1,
                    "env_kwargs": {"preset": "chaotic", **SHORT},
                }
            }
        )
    )
    storage = f"sqlite:///{tmp_path / 'study.db'}"
    optuna.create_study(storage=storage, study_name="flutter", direction="maximize")  # once, before the workers
    eval_kwargs = ["--eval-env-kwargs", "preset:'chaotic'"] + [f"{k}:{v}" for k, v in SHORT.items()]
    workers = [
        subprocess.Popen(
            [
                sys.executable,
                "-m",
                "rl_zoo3.train",
                "--algo",
                "ppo",
                "--env",
                "PanelFlutterPullUp-v0",
                "--gym-packages",
                "flutter_gym",
                "--conf-file",
                str(hp),
                "--log-folder",
                str(tmp_path / f"logs{w}"),
                "-optimize",
                "--n-trials",
                "1",
                "--n-jobs",
                "1",
                "--sampler",
                "random",
                "--pruner",
                "none",
                "--n-evaluations",
                "1",
                "--eval-episodes",
                "2",
                "--storage",
                storage,
                "--study-name",
                "flutter",
                "--optimization-log-path",
                str(tmp_path / "trials"),
                "--no-optim-plots",
                "--seed",
                str(w),
                *eval_kwargs,
            ],
            env=_env(),
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
        )
        for w in (1, 2)
    ]
    outs = [p.communicate(timeout=900)[0] for p in workers]
    for p, out in zip(workers, outs):
        assert p.returncode == 0, out[-3000:]
        assert "Writing report to" in out
    study = optuna.load_study(storage=storage, study_name="flutter")
    assert [t.state.name for t in study.trials] == ["COMPLETE", "COMPLETE"]
    assert len(list(tmp_path.glob("logs*/ppo/report_*.csv"))) == 2  # pandas
    best = study.best_trial
    # enjoy the best trial's model (RL Zoo's layout: <folder>/<algo>/best_model.zip)
    (tmp_path / "best" / "ppo").mkdir(parents=True)
    shutil.copy(tmp_path / "trials" / f"trial_{best.number}" / "best_model.zip", tmp_path / "best" / "ppo")
    res = subprocess.run(
        [
            sys.executable,
            "-m",
            "rl_zoo3.enjoy",
            "--algo",
            "ppo",
            "--env",
            "PanelFlutterPullUp-v0",
            "--gym-packages",
            "flutter_gym",
            "-f",
            str(tmp_path / "best"),
            "--exp-id",
            "-1",
            "--load-best",
            "--no-render",
            "-n",
            "60",
            "--env-kwargs",
            *eval_kwargs[1:],
        ],
        env=_env(),
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-3000:]
    lengths = [int(v) for v in re.findall(r"Episode Length (\d+)", res.stdout)]
    mean = float(re.search(r"Mean reward: (-?[\d.]+)", res.stdout).group(1))
    assert lengths == [30, 30]
    # the chaotic preset starts from the paper's state: deterministic episodes, so enjoy
    # scores what the trial's evaluation scored
    assert np.isclose(mean, best.value, atol=0.006)


@pytest.mark.slow
def test_rl_zoo_reads_the_hyperparameter_file(tmp_path):
    cmd = [
        sys.executable,
        "-m",
        "rl_zoo3.train",
        "--algo",
        "ppo",
        "--env",
        "PanelFlutterPullUp-v0",
        "--gym-packages",
        "flutter_gym",
        "--conf-file",
        str(hyperparams_file("ppo")),
        "-n",
        "2000",
        "--log-folder",
        str(tmp_path),
        "--eval-freq",
        "-1",
        "--seed",
        "1",
        "--hyperparams",
        "n_envs:2",
        "n_steps:500",
        "batch_size:250",
    ]
    subprocess.run(cmd, check=True, capture_output=True, timeout=900)
    assert list(Path(tmp_path).rglob("PanelFlutterPullUp-v0.zip"))
