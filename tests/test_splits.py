"""Fixed seed splits per task, train's refusal of held-out seeds, and the row labels."""

from __future__ import annotations

import gymnasium as gym
import pytest

import flutter_gym  # noqa: F401
from flutter_gym.controllers.mpc import NominalMPC, OracleMPC
from flutter_gym.controllers.phase_timed import PhaseTimedPullUp
from flutter_gym.envs.randomized import parse_randomized
from flutter_gym.evaluation.labels import row_kind
from flutter_gym.evaluation.randomized import ScriptedController
from flutter_gym.splits import SPLITS, check_training_seeds, split_of


def test_every_registered_task_has_disjoint_splits():
    tasks = [k for k, s in gym.registry.items() if str(s.entry_point).startswith("flutter_gym.")]
    for env_id in tasks:
        sp = split_of(env_id)
        ranges = sorted((r.start, r.stop) for r in (sp.train, sp.validation, sp.test))
        assert all(a[1] <= b[0] for a, b in zip(ranges, ranges[1:])), env_id
        assert sp.grid.start >= sp.train.start and sp.grid.stop <= sp.train.stop
    for env_id in ("PanelFlutterPullUpRandomized-v0", "PanelFlutterPullUpRandomized-v1"):
        assert SPLITS[env_id].test.size >= 1024  # episodes differ in their flight condition
    assert split_of("PanelFlutterPullUp-v0").test.seeds() == list(range(1_000_000, 1_000_030))
    with pytest.raises(ValueError, match="no fixed splits for 'Nope-v0'"):
        split_of("Nope-v0")
    with pytest.raises(ValueError, match="exceed the split's 256"):
        split_of("PanelFlutterPullUpRandomized-v1").validation.seeds(257)


def test_training_seeds_in_a_held_out_split_are_refused():
    check_training_seeds("PanelFlutterPullUpRandomized-v1", 0, 8)
    with pytest.raises(ValueError, match="seed 3000000 lies in the test split of PanelFlutterPullUpRandomized-v1"):
        check_training_seeds("PanelFlutterPullUpRandomized-v1", 3_000_000, 8)
    with pytest.raises(ValueError, match="seed 3000000 lies in the test split"):
        check_training_seeds("PanelFlutterPullUpRandomized-v1", 2_999_996, 8)  # the lanes reach it
    with pytest.raises(ValueError, match="seed 50000 lies in the validation split"):
        check_training_seeds("PanelFlutterPullUp-v0", 50_000, 1)
    with pytest.raises(ValueError, match="must stay at most 20000"):
        check_training_seeds("PanelFlutterPullUp-v0", 19_999, 2)


def test_train_refuses_a_test_seed_before_training(tmp_path):
    pytest.importorskip("stable_baselines3")
    from flutter_gym.training.train import train

    with pytest.raises(ValueError, match="seed 1000000 lies in the test split of PanelFlutterPullUp-v0"):
        train("ppo", seed=1_000_000, out=tmp_path / "run", progress_bar=False)
    with pytest.raises(ValueError, match="eval_episodes=33 exceeds the 32 episodes of the validation split"):
        train("ppo", seed=0, out=tmp_path / "run", eval_episodes=33, progress_bar=False)
    assert not (tmp_path / "run" / "checkpoints").exists()


def test_labels_come_from_the_controllers():
    _, cfg = parse_randomized({})
    assert (ScriptedController.kind, ScriptedController.observes) == ("scripted", "sensors")
    oracle, nominal = OracleMPC(cfg), NominalMPC(cfg)
    assert (oracle.kind, oracle.observes) == ("reference", "full_state+context")
    assert (nominal.kind, nominal.observes) == ("reference", "full_state")  # the true state on a sensor task
    assert (PhaseTimedPullUp.kind, PhaseTimedPullUp.observes) == ("scripted", "full_state")
    # a rule on the nominal task's own (full) observation stays scripted; on the sensor task it is a reference
    assert row_kind("scripted", "full_state", "full_state") == "scripted"
    assert row_kind("scripted", "full_state", "sensors") == "reference"
    assert row_kind("learned", "sensors", "sensors") == "learned"
    assert row_kind("learned", "sensors+context", "sensors") == "reference"
    with pytest.raises(ValueError, match="observes must be one of"):
        row_kind("learned", "pixels", "sensors")


def test_grid_searches_stay_in_the_train_split():
    from flutter_gym.splits import grid_seeds

    assert grid_seeds("PanelFlutterPullUpRandomized-v1", 64)[:2] == [20_000, 20_001]
    assert grid_seeds("PanelFlutterPullUpRandomized-v1", 64, 24_000)[-1] == 24_063
    with pytest.raises(ValueError, match="leave the train split"):
        grid_seeds("PanelFlutterPullUpRandomized-v1", 64, 3_000_000)
    with pytest.raises(ValueError, match="leave the train split"):
        grid_seeds("PanelFlutterPullUp-v0", 32, 49_990)
