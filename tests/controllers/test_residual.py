"""A residual policy on the delayed feedback descent: a zero correction flies the rule exactly
(through the training wrapper and through the harness's learned controller alike), a full one
moves the command by ``scale`` once the feedback descent has begun, and bad specs are refused
by name."""

from __future__ import annotations

import numpy as np
import pytest

from flutter_gym.controllers.delayed_feedback import DelayedFeedbackDescent
from flutter_gym.controllers.residual import ResidualCommand, ResidualSpec
from flutter_gym.envs.landing import PanelFlutterPullUpLandingVectorEnv
from flutter_gym.evaluation.landing_learned import LearnedLandingController
from flutter_gym.evaluation.landing_references import fly_landing
from flutter_gym.evaluation.learned import LearnedPolicy

SPEC = {"base": "delayed_feedback", "gain": -3.0, "rate": 0.2, "scale": 0.4}
SEEDS = [3_000_000, 3_000_001, 3_000_002]


@pytest.fixture(scope="module")
def cfg():
    return PanelFlutterPullUpLandingVectorEnv(1).cfg


def test_the_correction_moves_the_command_only_in_the_feedback_descent(cfg):
    rng = np.random.default_rng(1)
    obs = rng.normal(0.0, 0.3, (300, 1, 10)).astype(np.float32)
    zero, full = ResidualCommand(cfg, ResidualSpec.parse(SPEC)), ResidualCommand(cfg, ResidualSpec.parse(SPEC))
    rule = DelayedFeedbackDescent(cfg, -3.0, 0.2)
    for c in (zero, full, rule):
        c.lanes(1)
    for step in range(300):
        n_rule = float(cfg.load_factor_of(rule.act(obs[step], step, 0.0))[0])
        a0 = zero.actions(obs[step], np.zeros(1))
        a1 = full.actions(obs[step], np.ones(1))
        assert float(cfg.load_factor_of(a0)[0]) == pytest.approx(n_rule, abs=1e-12)
        moved = float(cfg.load_factor_of(a1)[0]) - n_rule
        if step * cfg.control_interval < rule.t_fast:
            assert moved == pytest.approx(0.0, abs=1e-12)
        else:
            assert moved == pytest.approx(min(0.4, cfg.n_max - n_rule), abs=1e-9)


class ZeroModel:
    """A stand-in SB3 model whose every action is 0."""

    policy = object()

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        return np.zeros((obs.shape[0], 1), dtype=np.float32), None


def test_a_zero_residual_policy_flies_the_rule_in_the_harness():
    pol = LearnedPolicy("zero", ZeroModel(), {}, entry={"frame_stack": 8, "action_repeat": 1, "residual": SPEC})
    venv = PanelFlutterPullUpLandingVectorEnv(len(SEEDS))
    flown = fly_landing(LearnedLandingController(pol), SEEDS, venv=venv)
    rule = fly_landing(DelayedFeedbackDescent(venv.cfg, -3.0, 0.2), SEEDS, venv=venv)
    np.testing.assert_array_equal(flown.returns, rule.returns)
    np.testing.assert_array_equal(flown.landed, rule.landed)


def test_the_training_wrapper_flies_the_rule_on_its_lanes_and_restarts_them(cfg):
    pytest.importorskip("stable_baselines3")
    from flutter_gym.envs import make_sb3_vec_env
    from flutter_gym.training.wrappers import ResidualVecEnv

    lanes = make_sb3_vec_env(len(SEEDS), seed=SEEDS[0], env_id="PanelFlutterPullUpLanding-v0", reseed=True)
    env = ResidualVecEnv(lanes, ResidualCommand(cfg, ResidualSpec.parse(SPEC)))
    env.reset()
    returns, landed = np.zeros(len(SEEDS)), None
    for _ in range(cfg.episode_steps):
        _, rew, done, infos = env.step(np.zeros((len(SEEDS), 1), dtype=np.float32))
        returns += rew
        if done.any():
            assert done.all()
            landed = np.array([info["landed"] for info in infos])
            break
    rule = fly_landing(DelayedFeedbackDescent(cfg, -3.0, 0.2), SEEDS)
    np.testing.assert_allclose(returns, rule.returns, rtol=1e-5)  # float32 rewards
    np.testing.assert_array_equal(landed, rule.landed)
    assert env.command.rule.k.tolist() == [0, 0, 0]  # the done lanes restarted the rule's clock


@pytest.mark.parametrize(
    ("spec", "names"),
    [
        ({**SPEC, "base": "constant"}, "base"),
        ({**SPEC, "scale": 0.0}, "scale"),
        ({k: v for k, v in SPEC.items() if k != "gain"}, "gain"),
        ([1, 2], "mapping"),
    ],
)
def test_a_bad_spec_is_refused_by_name(spec, names):
    with pytest.raises(ValueError, match=names):
        ResidualSpec.parse(spec)


def test_the_shipped_residual_policy_flies_from_the_manifest_and_lands():
    """``residual_landing`` (manifest entry with its rule) flies through the harness's learned
    controller; on the first 16 test episodes it lands far more often than its rule alone."""
    pytest.importorskip("stable_baselines3")
    from flutter_gym.evaluation.learned import load_manifest

    shipped = next(p for p in load_manifest() if p.name == "residual_landing")
    assert ResidualSpec.parse(shipped.entry["residual"]).base == "delayed_feedback"
    seeds = list(range(3_000_000, 3_000_016))
    venv = PanelFlutterPullUpLandingVectorEnv(len(seeds))
    flown = fly_landing(LearnedLandingController(shipped), seeds, venv=venv)
    rule = fly_landing(DelayedFeedbackDescent(venv.cfg, -3.0, 0.2), seeds, venv=venv)
    assert flown.turn_met.all()
    assert np.mean(flown.landed) >= 0.6 and np.mean(flown.landed) > np.mean(rule.landed) + 0.25
