"""DAgger with MPC labels (flutter_gym.training.distill) and the learned landing evaluation."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from flutter_gym.controllers.landing_mpc import MPCSettings, oracle_mpc  # noqa: E402
from flutter_gym.envs.landing import PanelFlutterPullUpLandingVectorEnv  # noqa: E402
from flutter_gym.evaluation.landing_learned import (  # noqa: E402
    LearnedLandingController,
    StackController,
    bin_fractions,
    paired_difference,
)
from flutter_gym.evaluation.landing_references import fly_landing  # noqa: E402
from flutter_gym.evaluation.learned import load_learned  # noqa: E402
from flutter_gym.training.distill import (  # noqa: E402
    DistillConfig,
    FrameStack,
    distill,
    label_commands,
    mixed_rollout,
    new_student,
    student_fn,
)

SEEDS = [10_000, 10_001]


@pytest.fixture(scope="module")
def venv():
    return PanelFlutterPullUpLandingVectorEnv(len(SEEDS))


def test_labels_saturate_far_commands_and_put_level_below_the_box(venv):
    cfg = venv.cfg  # n in [1, 6]: a = 2 (n - 1) / 5 - 1
    n = np.array([1.0, 2.0, 1.3, 1.2])
    cmd = np.array([4.0, 1.5, 1.3, 1.0])
    a = label_commands(cmd, n, cfg, margin=0.3)
    # 1 -> 4: n + 0.3 = 1.3; 2 -> 1.5: 1.7; hold 1.3 exactly; level from 1.2: 0.9 (below the box)
    np.testing.assert_allclose(a, [2 * 0.3 / 5 - 1, 2 * 0.7 / 5 - 1, 2 * 0.3 / 5 - 1, 2 * -0.1 / 5 - 1], atol=1e-6)
    assert label_commands(np.array([1.0]), np.array([1.0]), cfg, 0.3)[0] < -1.0  # clipped: exactly level


def test_frame_stack_is_newest_last_with_zeros_before_the_first():
    st = FrameStack(2, 3, 3)
    st.push(np.ones((2, 3)))
    s = st.push(2 * np.ones((2, 3))).copy()
    np.testing.assert_array_equal(s[0], [0, 0, 0, 1, 1, 1, 2, 2, 2])


def test_config_refuses_overlapping_seeds_and_unknown_teachers():
    with pytest.raises(ValueError, match="overlap the validation"):
        DistillConfig(train_seed=50_000 - 10)
    with pytest.raises(ValueError, match="teacher must be one of"):
        DistillConfig(teacher="phase_timed")
    assert DistillConfig(beta0=0.5).beta(0) == 1.0 and DistillConfig(beta0=0.5).beta(2) == 0.25
    c = DistillConfig(first_episodes=3, episodes=2)
    assert c.round_seeds(0) == [10_000, 10_001, 10_002] and c.round_seeds(2) == [10_005, 10_006]


def test_teacher_only_rollout_is_the_teachers_own_flight(venv):
    settings = dataclasses.replace(MPCSettings(), plans=8)
    ref = fly_landing(oracle_mpc(venv.cfg, settings), SEEDS, venv=venv)
    roll = mixed_rollout(oracle_mpc(venv.cfg, settings), None, SEEDS, 4, 1.0, 0.3, np.random.default_rng(0), venv=venv)
    np.testing.assert_array_equal(roll["landed"], ref.landed)
    np.testing.assert_array_equal(roll["turn_met"], ref.turn_met)
    cfg = venv.cfg
    assert roll["obs"].shape == (len(SEEDS) * cfg.maneuver_steps, 4 * 10)
    assert roll["act"].shape == (len(SEEDS) * cfg.maneuver_steps, 1)
    # step 0: only the newest frame is filled; at step 3 the stack holds steps 0..3
    first = roll["obs"][: len(SEEDS)]
    assert np.all(first[:, :30] == 0.0) and np.any(first[:, 30:] != 0.0)
    # the turn is commanded: some label above level, and level labels below the box
    assert roll["act"].max() > -0.9 and roll["act"].min() < -1.0


def test_saved_student_flies_the_same_through_the_evaluation_loader(venv, tmp_path):
    conf = DistillConfig(frames=5, net_arch=(16,))
    model, vn = new_student(conf)
    rng = np.random.default_rng(0)
    vn.obs_rms.mean = rng.normal(0.0, 0.1, vn.obs_rms.mean.shape)
    vn.obs_rms.var = rng.uniform(0.5, 2.0, vn.obs_rms.var.shape)
    model.save(str(tmp_path / "m.zip"))
    vn.save(str(tmp_path / "vn.pkl"))
    a = fly_landing(StackController(student_fn(model, vn), conf.frames), SEEDS, venv=venv)
    pol = load_learned(tmp_path / "m.zip", tmp_path / "vn.pkl", algo="PPO", entry={"frame_stack": conf.frames})
    b = fly_landing(LearnedLandingController(pol), SEEDS, venv=venv)
    np.testing.assert_allclose(a.returns, b.returns, rtol=0, atol=1e-9)
    np.testing.assert_array_equal(a.landed, b.landed)


def test_bins_and_paired_differences():
    lam = 150.0 * (1 + np.array([-0.02, -0.0149, 0.0, 0.0049, 0.02]))
    landed = np.array([1, 0, 1, 1, 0], dtype=float)
    bins = bin_fractions(lam, landed)
    assert len(bins) == 8
    assert bins[0]["episodes"] == 1 and bins[0]["landing_fraction"] == 1.0  # -2 % in [-2, -1.5)
    assert bins[1]["episodes"] == 1 and bins[1]["landing_fraction"] == 0.0  # -1.49 % in [-1.5, -1)
    assert bins[4]["episodes"] == 2 and bins[4]["landing_fraction"] == 1.0  # 0 and 0.49 % in [0, 0.5)
    assert bins[7]["episodes"] == 1  # +2 % in the closed last bin
    d = paired_difference(np.ones(10), np.zeros(10))
    assert d == {"mean": 1.0, "low": 1.0, "high": 1.0, "episodes": 10}
    a = np.r_[np.ones(80), np.zeros(20)]
    b = np.r_[np.zeros(60), np.ones(20), np.zeros(20)]
    d = paired_difference(a, b)
    assert d["mean"] == pytest.approx(0.6) and 0.4 < d["low"] < 0.6 < d["high"] < 0.8


@pytest.mark.slow
def test_distill_saves_every_round_resumes_and_keeps_the_best(tmp_path):
    kw = {
        "teacher_plans": 8,
        "frames": 3,
        "first_episodes": 2,
        "episodes": 2,
        "validation_episodes": 2,
        "epochs": 1,
        "later_epochs": 1,
        "net_arch": (8,),
    }
    logs: list[str] = []
    distill(DistillConfig(rounds=0, **kw), tmp_path, log=logs.append)
    state = distill(DistillConfig(rounds=1, **kw), tmp_path, log=logs.append)
    assert logs[1].startswith("distill: resuming after round 0")
    assert [r["round"] for r in state["rounds"]] == [0, 1]
    assert state["rounds"][1]["samples"] == 2 * state["rounds"][0]["samples"] == 4 * 400
    best = max(state["rounds"], key=lambda r: r["validation"]["landing_fraction"])
    assert state["best"]["validation"] == best["validation"]
    run = json.loads((tmp_path / "run.json").read_text())
    assert run["frame_stack"] == 3 and "DAgger with MPC labels" in run["method"]
    with pytest.raises(ValueError, match="other settings"):
        distill(DistillConfig(rounds=1, **{**kw, "frames": 4}), tmp_path)


def test_finetune_scales_observations_with_the_frozen_statistics_and_freezes_the_actor():
    from types import SimpleNamespace

    from stable_baselines3.common.vec_env import VecFrameStack

    from flutter_gym.envs import make_sb3_vec_env
    from flutter_gym.training.finetune import FrozenObsNormalize, _freeze_actor

    frames = 2
    raw = VecFrameStack(make_sb3_vec_env(2, seed=10_000, env_id="PanelFlutterPullUpLanding-v0"), frames)
    d = raw.observation_space.shape[0]
    rms = SimpleNamespace(mean=np.full(d, 0.5), var=np.full(d, 4.0))
    env = FrozenObsNormalize(raw, rms, clip_obs=0.2, epsilon=0.0)
    o = env.reset()
    ref = VecFrameStack(make_sb3_vec_env(2, seed=10_000, env_id="PanelFlutterPullUpLanding-v0"), frames).reset()
    np.testing.assert_allclose(o, np.clip((ref - 0.5) / 2.0, -0.2, 0.2), atol=1e-7)
    model, _ = new_student(DistillConfig(frames=frames, net_arch=(8,)))
    _freeze_actor(model.policy, True)
    train = {n for n, p in model.policy.named_parameters() if p.requires_grad}
    assert train and all("value" in n for n in train)
    _freeze_actor(model.policy, False)
    assert all(p.requires_grad for p in model.policy.parameters())


def test_a_grid_teacher_commands_only_grid_values_and_labels_their_indices(venv):
    from flutter_gym.training.distill import _teacher

    grid = (1.0, 1.2, 1.4, 2.0, 3.0)
    conf = DistillConfig(teacher_plans=8, command_grid=grid)
    values = conf.action_values()
    np.testing.assert_allclose(values, [-1.0, -0.92, -0.84, -0.6, -0.2])  # 2 (n - 1) / 5 - 1
    roll = mixed_rollout(
        _teacher(venv.cfg, conf), None, SEEDS, 2, 1.0, 0.3, np.random.default_rng(0), venv=venv, values=values
    )
    idx = roll["act"][:, 0]
    assert np.all(idx == np.round(idx)) and idx.min() == 0 and idx.max() <= len(grid) - 1
    assert len(np.unique(idx)) >= 2  # level flight and at least one pull-up value
    with pytest.raises(ValueError, match="must start at n_min"):
        DistillConfig(command_grid=(1.5, 2.0)).action_values()
