"""Learned policies: the shipped policy loads and flies, a manifest's paths and algorithm names
are checked, a normalized policy needs its VecNormalize, and the decider takes a decision every
``action_repeat`` steps with a frame stack restarted at each episode."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest

import flutter_gym  # noqa: F401
from flutter_gym.evaluation.harness import load_learned, load_manifest, run_episodes
from flutter_gym.evaluation.learned import policy_env_kwargs
from flutter_gym.paths import policies_dir

pytest.importorskip("stable_baselines3")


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


def test_a_normalized_policy_without_its_vecnormalize_is_refused(tmp_path):
    """A zip evaluated without the VecNormalize it was trained with would act on unscaled
    observations (a trained phase-timed policy then flies level: return -106): refused,
    naming the pickle to pass; nothing is loaded that the user did not name."""
    import shutil

    from flutter_gym.evaluation.learned import load_learned
    from flutter_gym.paths import policies_dir as shipped_dir

    src = shipped_dir() / "ppo_pullup.zip"
    run = tmp_path / "run"
    run.mkdir()
    shutil.copy(src, run / "best_model.zip")
    (run / "run.json").write_text(json.dumps({"normalize": "{'norm_obs': True}"}))
    with pytest.raises(ValueError, match="was trained with VecNormalize; name its pickle"):
        load_learned(run / "best_model.zip")
    ship = tmp_path / "ship"
    ship.mkdir()
    shutil.copy(src, ship / "mine.zip")
    shutil.copy(shipped_dir() / "ppo_pullup_vecnormalize.pkl", ship / "mine_vecnormalize.pkl")
    with pytest.raises(ValueError, match=r"--policy .*mine\.zip:.*mine_vecnormalize\.pkl"):
        load_learned(ship / "mine.zip")
    pol = load_learned(ship / "mine.zip", ship / "mine_vecnormalize.pkl")
    assert pol.obs_mean is not None and pol.obs_mean.shape == pol.obs_var.shape
    (run / "run.json").write_text(json.dumps({"normalize": False}))
    assert load_learned(run / "best_model.zip").obs_mean is None  # trained on raw observations


# ---- manifest paths and algorithm names ----------------------------------------------------
def _manifest(d: Path, **entry) -> None:
    base = {
        "file": "p.zip",
        "algo": "PPO",
        "env_id": "PanelFlutterPullUp-v0",
        "env_kwargs": {},
        "vecnormalize": None,
        "train_command": "",
        "seed": 0,
    }
    base.update(entry)
    (d / "manifest.json").write_text(json.dumps([base]))


@pytest.mark.parametrize(
    "field,value",
    [
        ("vecnormalize", "../outside.pkl"),
        ("vecnormalize", "/tmp/outside.pkl"),
        ("file", "../p.zip"),
        ("file", "/etc/passwd"),
        ("vecnormalize", "link.pkl"),
    ],
)
def test_manifest_paths_must_stay_inside_the_policy_dir(tmp_path, field, value):
    pytest.importorskip("stable_baselines3")
    from flutter_gym.evaluation.harness import load_manifest

    d = tmp_path / "policies"
    d.mkdir()
    (d / "p.zip").write_bytes(b"not loaded")
    (tmp_path / "outside.pkl").write_bytes(b"would run code")
    os.symlink(tmp_path / "outside.pkl", d / "link.pkl")
    _manifest(d, **{field: value})
    with pytest.raises(ValueError, match=rf"manifest {field} must resolve inside"):
        load_manifest(d)


@pytest.mark.parametrize("algo", ["os", "load", "common", "HerReplayBuffer", ""])
def test_manifest_algo_is_whitelisted(tmp_path, algo):
    pytest.importorskip("stable_baselines3")
    from flutter_gym.evaluation.harness import load_manifest

    d = tmp_path / "policies"
    d.mkdir()
    (d / "p.zip").write_bytes(b"not loaded")
    _manifest(d, algo=algo)
    with pytest.raises(ValueError, match="algo must be one of"):
        load_manifest(d)
    with pytest.raises(ValueError, match="algo must be one of"):
        load_learned(d / "p.zip", d / "p.zip", algo=algo)


@pytest.mark.parametrize("text", ["{not json", "[1, 2]", '{"file": "p.zip"}'])
def test_garbage_manifest_is_a_value_error(tmp_path, text):
    pytest.importorskip("stable_baselines3")
    from flutter_gym.evaluation.harness import load_manifest

    (tmp_path / "manifest.json").write_text(text)
    with pytest.raises(ValueError, match="manifest"):
        load_manifest(tmp_path)


def test_learned_controller_decides_every_k_steps():
    from flutter_gym.evaluation.harness import LearnedPolicy
    from flutter_gym.evaluation.randomized import LearnedController

    class Model:
        policy = object()
        calls = 0

        def predict(self, obs, deterministic=True):
            Model.calls += 1
            return np.full((obs.shape[0], 1), 0.01 * Model.calls, dtype=np.float32), None

    pol = LearnedPolicy("m", Model(), {}, entry={"action_repeat": 4})
    ctrl = LearnedController(pol)

    class Venv:
        num_envs = 2

    ctrl.reset(Venv())
    acts = [ctrl.act(np.zeros((2, 3)), k, 0.1 * k)[0] for k in range(10)]
    assert Model.calls == 3  # decisions at k = 0, 4, 8
    np.testing.assert_allclose(acts, [0.01] * 4 + [0.02] * 4 + [0.03] * 2, rtol=1e-6)


def test_action_fn_restarts_its_stack_and_decisions_at_each_episode():
    """The nominal harness's ``action_fn`` is the same decider: a frame stack of zeros and a
    fresh decision at k = 0 of every episode."""
    from flutter_gym.evaluation.learned import LearnedPolicy

    seen = []

    class Model:
        policy = object()

        def predict(self, obs, deterministic=True):
            seen.append(obs.copy())
            return np.zeros((obs.shape[0], 1), dtype=np.float32), None

    fn = LearnedPolicy("m", Model(), {}, entry={"action_repeat": 2, "frame_stack": 2}).action_fn()
    for episode in range(2):
        for k in range(4):
            fn(np.full((1, 1), 10.0 * episode + k, dtype=np.float32), k, 0.1 * k)
    # decisions at k = 0, 2 of each episode; the stack holds the decision-time observations
    np.testing.assert_array_equal(np.concatenate(seen), [[0, 0], [0, 2], [0, 10], [10, 12]])


def test_a_named_zip_of_a_train_run_flies_as_the_run_trained_it(tmp_path):
    """``evaluate --policy RUN/best_model.zip:...`` reads the run's ``run.json``: the shipped
    phase-timed clone (a categorical head over two exact commands) copied into a run directory
    flies the shipped policy's returns, named after the run; a checkpoint one level down too."""
    import shutil

    from flutter_gym.evaluation.learned import load_named_zip

    src = policies_dir()
    entry = next(e for e in json.loads((src / "manifest.json").read_text()) if e["file"] == "ppo_phase_timed.zip")
    run = tmp_path / "my_run"
    (run / "checkpoints").mkdir(parents=True)
    shutil.copy(src / entry["file"], run / "best_model.zip")
    shutil.copy(src / entry["file"], run / "checkpoints" / "model_100_steps.zip")
    shutil.copy(src / entry["vecnormalize"], run / "best_vecnormalize.pkl")
    record = {"algo": "PPO", "env_id": entry["env_id"], "env_kwargs": {}, "seed": 0}
    (run / "run.json").write_text(json.dumps({**record, "action_values": entry["action_values"]}))
    seeds = [1_000_000, 1_000_001]
    shipped = next(p for p in load_manifest() if p.name == "ppo_phase_timed")
    want = run_episodes(shipped.action_fn(), seeds, {}, level_time=6.0).returns
    best = load_named_zip(run / "best_model.zip", run / "best_vecnormalize.pkl")
    ckpt = load_named_zip(run / "checkpoints" / "model_100_steps.zip", run / "best_vecnormalize.pkl")
    assert (best.name, ckpt.name) == ("my_run", "my_run/model_100_steps")
    for pol in (best, ckpt):
        np.testing.assert_array_equal(run_episodes(pol.action_fn(), seeds, {}, level_time=6.0).returns, want)
    (run / "run.json").write_text(json.dumps(record))  # the same zip without its action values
    with pytest.raises(ValueError, match="discrete action space; its action_values"):
        load_named_zip(run / "best_model.zip", run / "best_vecnormalize.pkl")


def test_a_named_zip_of_a_sensor_run_flies_on_the_sensors(tmp_path):
    """A run trained on ``observation: sensors`` keeps that observation when named by
    ``--policy`` on the nominal task (the task's default is the full state)."""
    import shutil

    from flutter_gym.evaluation.learned import load_named_zip

    run = tmp_path / "sensor_run"
    run.mkdir()
    shutil.copy(policies_dir() / "ppo_pullup.zip", run / "best_model.zip")
    (run / "run.json").write_text(
        json.dumps(
            {"algo": "PPO", "env_id": "PanelFlutterPullUp-v0", "env_kwargs": {"observation": "sensors"}, "seed": 0}
        )
    )
    pol = load_named_zip(run / "best_model.zip", policies_dir() / "ppo_pullup_vecnormalize.pkl")
    assert pol.env_kwargs == {"observation": "sensors"}
    assert pol.observes(policy_env_kwargs({}, pol.env_kwargs), "full") == "sensors"
