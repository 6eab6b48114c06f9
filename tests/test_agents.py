"""Scripted pull-ups meet the turn, the grid search returns its best member, the shaping
wrapper's two forms agree, the shipped policy loads and flies, training runs and resumes."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import flutter_gym  # noqa: F401
from flutter_gym.controllers.scripted import FAMILIES, ScriptedPolicy, family_grid, flown_impulse
from flutter_gym.envs import make_sb3_vec_env
from flutter_gym.envs.panel_env import parse_config
from flutter_gym.evaluation.grid_search import grid_search, load_best
from flutter_gym.evaluation.harness import load_learned, load_manifest, run_episodes
from flutter_gym.paths import hyperparams_file, policies_dir, scripted_dir
from flutter_gym.training.train import load_hyperparams, split_hyperparams


def test_every_grid_member_is_built_to_meet_the_turn():
    cfg = parse_config({})
    for fam in FAMILIES:
        grid = family_grid(fam, cfg)
        assert len(grid) >= 10
        assert all(flown_impulse(p, cfg) >= cfg.required_turn for p in grid)


def test_scripted_best_members_meet_the_turn_in_the_env():
    cfg = parse_config({})
    best = load_best()
    assert [p.family for p in best] == list(FAMILIES)
    seeds = [3, 4]
    for p in best:
        b = run_episodes(lambda o, k, tau, p=p: np.full(2, p.action(tau, cfg.n_min, cfg.n_max)), seeds, {},
                         level_time=6.0)
        assert np.all(b.turn_progress >= 1.0), p.name
        # the exact impulse of the flown (rate-limited) profile is the env's
        assert b.turn_progress[0] * cfg.required_turn == pytest.approx(flown_impulse(p, cfg), rel=1e-9)


def test_trapezoid_respects_the_g_onset_limit():
    cfg = parse_config({})
    for p in family_grid("trapezoid", cfg):
        t = np.linspace(0, cfg.maneuver_window, 20001)
        slope = np.abs(np.diff(p.command(t))) / np.diff(t)
        assert slope.max() <= cfg.rate_per_tau * (1 + 1e-6)


def test_constant_turn_by_hand():
    # constant n: ramp at rate r to n, then hold: J = (n-1) (T - (n-1)/(2r))
    cfg = parse_config({})
    n = 2.0
    r = cfg.rate_per_tau
    assert flown_impulse(ScriptedPolicy("constant", {"n": n}), cfg) == pytest.approx(
        (n - 1) * (cfg.maneuver_window - (n - 1) / (2 * r)), rel=1e-6)  # float32 action
    with pytest.raises(ValueError):
        ScriptedPolicy("constant", {})
    with pytest.raises(ValueError):
        ScriptedPolicy("loop", {"n": 2})


def test_grid_search_returns_its_best_member():
    grid = [ScriptedPolicy("constant", {"n": n}) for n in (1.75, 3.25, 6.0)]
    res = grid_search("constant", n_seeds=2, grid=grid)
    returns = [r["mean_return"] for r in res["grid"]]
    assert res["best"]["name"] == res["grid"][int(np.argmax(returns))]["name"]
    assert res["best"]["mean_return"] == max(returns)


def test_shipped_best_json_is_the_argmax_of_its_grid():
    best = json.loads((scripted_dir() / "best.json").read_text())
    for fam in FAMILIES:
        grid = json.loads((scripted_dir() / f"grid_{fam}.json").read_text())["grid"]
        top = max(grid, key=lambda r: r["mean_return"])
        assert best[fam]["name"] == top["name"]
        assert all(r["turn_met_fraction"] == 1.0 for r in grid)


def test_small_cycle_bonus_gym_and_vec_forms_agree():
    from flutter_gym.training.wrappers import (
        SmallCycleBonusVecEnv,
        SmallCycleBonusWrapper,
    )

    kw = {"maneuver_window": 2.0, "coast_window": 4.0, "start": "small_lco"}
    cfg = parse_config(kw)
    env = SmallCycleBonusWrapper(gym.make("PanelFlutterPullUp-v0", max_episode_steps=cfg.episode_steps, **kw),
                                 bonus=7.0, per_step=0.25, window=1.0)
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


def test_hyperparams_are_rl_zoo_blocks():
    for algo in ("ppo", "sac", "td3"):
        hp = load_hyperparams(algo)
        model, run = split_hyperparams(hp)
        assert "n_timesteps" in run and "policy" in model
        assert "n_envs" not in model and "env_wrapper" not in model


def test_shipped_policy_loads_and_flies_an_episode():
    manifest = json.loads((policies_dir() / "manifest.json").read_text())
    assert manifest, "the shipped manifest.json lists no policy"
    for e in manifest:
        assert set(e) >= {"file", "algo", "env_id", "env_kwargs", "vecnormalize", "train_command", "seed"}
        assert (policies_dir() / e["file"]).is_file()
    pols = load_manifest()
    b = run_episodes(pols[0].action_fn(), [1_000_000], {}, level_time=6.0)
    assert np.isfinite(b.returns[0]) and not b.terminated[0]
    assert b.turn_progress[0] >= 1.0


@pytest.mark.slow
def test_train_runs_and_resumes(tmp_path):
    cmd = [sys.executable, "-m", "flutter_gym.cli", "train", "--algo", "ppo", "--timesteps", "2048",
           "--n-envs", "8", "--eval-freq", "1024", "--eval-episodes", "4", "--checkpoint-freq", "1024",
           "--no-progress-bar", "--out", str(tmp_path / "run"), "--seed", "3"]
    subprocess.run(cmd, check=True, capture_output=True, timeout=600)
    run = json.loads((tmp_path / "run" / "run.json").read_text())
    assert run["seed"] == 3 and run["timesteps"] >= 2048
    assert (tmp_path / "run" / "vecnormalize.pkl").is_file()
    assert list((tmp_path / "run" / "checkpoints").glob("model_*_steps.zip"))
    out = subprocess.run(cmd[:cmd.index("2048")] + ["4096"] + cmd[cmd.index("2048") + 1:] + ["--resume"],
                         check=True, capture_output=True, text=True, timeout=600)
    assert "resumed from" in out.stderr
    assert json.loads((tmp_path / "run" / "run.json").read_text())["timesteps"] >= 4096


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
    cmd = [sys.executable, "-m", "flutter_gym.cli", "train", "--algo", "ppo", "--hyperparams", str(yml),
           "--timesteps", "512", "--n-envs", "4", "--eval-freq", "100000", "--eval-episodes", "2",
           "--no-progress-bar", "--out", str(tmp_path / "run")]
    out = subprocess.run(cmd, check=True, capture_output=True, text=True, timeout=600)
    assert "behaviour cloning: round 1" in out.stderr and "saved as the first best model" in out.stderr
    run = json.loads((tmp_path / "run" / "run.json").read_text())
    assert run["action_values"] == [-1.0, -0.6] and run["expert"]["name"] == "phase_timed"
    assert [r["epochs"] for r in run["behaviour_cloning"]["rounds"]] == [2, 1]
    pol = load_learned(tmp_path / "run" / "best_model.zip", tmp_path / "run" / "best_vecnormalize.pkl")
    b = run_episodes(pol.action_fn(), [1_000_000], {}, level_time=6.0)
    assert np.nanmax(b.load_factor[0]) <= 2.0 + 1e-9      # only the two commands: n never exceeds 2
    with pytest.raises(ValueError, match="action_values .* need --algo ppo, got 'sac'"):
        from flutter_gym.training.train import train

        train("sac", hyperparams=yml, out=tmp_path / "sac", timesteps=8)


@pytest.mark.slow
def test_rl_zoo_reads_the_hyperparameter_file(tmp_path):
    cmd = [sys.executable, "-m", "rl_zoo3.train", "--algo", "ppo", "--env", "PanelFlutterPullUp-v0",
           "--gym-packages", "flutter_gym", "--conf-file", str(hyperparams_file("ppo")),
           "-n", "2000", "--log-folder", str(tmp_path), "--eval-freq", "-1", "--seed", "1",
           "--hyperparams", "n_envs:2", "n_steps:500", "batch_size:250"]
    subprocess.run(cmd, check=True, capture_output=True, timeout=900)
    assert list(Path(tmp_path).rglob("PanelFlutterPullUp-v0.zip"))
