"""The phase-timed demonstrator, the discrete-action form of the env, and behaviour cloning."""

from __future__ import annotations

import json

import numpy as np
import pytest

from flutter_gym.controllers.phase_timed import PhaseTimedPullUp
from flutter_gym.envs.config import EnvConfig
from flutter_gym.evaluation.harness import load_learned, run_episodes, summarize


@pytest.fixture(scope="module")
def expert() -> PhaseTimedPullUp:
    return PhaseTimedPullUp(EnvConfig())


def test_expert_times_the_phase_and_lands_on_the_small_cycle(expert):
    cfg = expert.cfg
    # the trapezoid: J = 1.05 J_req in all, the ramp down (dn^2 / 2 rate) after the stop
    dn, rate = 1.0, cfg.rate_per_tau
    assert expert.stop_progress == pytest.approx((10.5 - 0.5 * dn * dn / rate - 0.05) / 10.0)
    assert expert.hold_until == pytest.approx(10.5)
    assert 20 <= expert.arc_samples <= 40          # about 0.026 tau of the 0.692 tau cycle
    assert expert.half_width == expert.arc_samples // 2 - 3
    r = summarize("e", "expert", run_episodes(expert.action_fn(), list(range(1_000_000, 1_000_008))))
    assert r["small_lco_fraction"] == 1.0 and r["turn_met_fraction"] == 1.0
    assert r["mean_return"] > -40.0                # the fixed-point optimum of PPO is -38.6


def test_expert_refuses_what_it_cannot_fly():
    with pytest.raises(ValueError, match="needs observation='full', got 'sensors'"):
        PhaseTimedPullUp(EnvConfig(observation="sensors"))
    with pytest.raises(ValueError, match=r"n_peak must lie in \(1.0, 6.0\], got 7.0"):
        PhaseTimedPullUp(EnvConfig(), n_peak=7.0)
    with pytest.raises(ValueError, match="ramps alone deliver more than"):
        PhaseTimedPullUp(EnvConfig(), n_peak=5.0)


def test_discrete_actions_command_the_exact_box_values():
    from flutter_gym.envs import make_sb3_vec_env
    from flutter_gym.training.wrappers import DiscreteActionsVecEnv

    venv = DiscreteActionsVecEnv(make_sb3_vec_env(3, seed=0), [-1.0, -0.6, 1.0])
    assert venv.action_space.n == 3
    venv.reset()
    venv.step(np.array([2, 0, 1]))
    np.testing.assert_array_equal(venv.venv.core.act, np.float32([1.0, -1.0, -0.6]).astype(float))
    with pytest.raises(ValueError, match="action_values must be >= 2 distinct finite numbers in"):
        DiscreteActionsVecEnv(make_sb3_vec_env(1), [0.5, 0.5])


@pytest.mark.slow
def test_behaviour_cloning_fits_the_demonstrator_and_loads_for_evaluation(expert, tmp_path):
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecNormalize

    from flutter_gym.envs import make_sb3_vec_env
    from flutter_gym.training.imitation import behaviour_clone
    from flutter_gym.training.wrappers import DiscreteActionsVecEnv

    values = np.array([expert.a_level, expert.a_peak])
    env = VecNormalize(DiscreteActionsVecEnv(make_sb3_vec_env(4, seed=0), values), norm_reward=False)
    model = PPO("MlpPolicy", env, n_steps=16, batch_size=64, seed=0, device="cpu")
    rec = behaviour_clone(model, expert, expert.cfg, values, list(range(100, 148)), episodes=16,
                          dagger_rounds=1, epochs=16, log=lambda m: None)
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


def test_evaluate_can_add_the_demonstrator_as_a_scripted_row():
    from flutter_gym.evaluation.harness import evaluate

    rows, batches = evaluate(episodes=2, scripted=[], learned=[], expert=True)
    assert [(r["kind"], r["family"]) for r in rows] == [("scripted", "phase_timed")]
    assert rows[0]["params"] == {"n_peak": 2.0, "impulse_factor": 1.05, "margin": 3}
    assert rows[0]["small_lco_fraction"] == 1.0
