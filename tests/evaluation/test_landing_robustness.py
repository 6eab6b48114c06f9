"""Robustness rows of the landing task: every point flies the same episodes, and the sensor
noise sweep is given only to controllers that read the sensors."""

from __future__ import annotations

import numpy as np
import pytest

from flutter_gym.evaluation.landing_learned import landing_robustness
from flutter_gym.evaluation.landing_references import ConstantController

SEEDS = [3_000_000, 3_000_001]


class TrueStateConstant(ConstantController):
    """The constant pull-up, declared as reading the true state (as the robust MPC does)."""

    observes = "full_state"


@pytest.mark.parametrize(
    ("cls", "params"),
    [
        (ConstantController, [("delta", -0.04), ("delta", 0.0), ("noise", 0.0), ("noise", 0.1)]),
        (TrueStateConstant, [("delta", -0.04), ("delta", 0.0)]),
    ],
)
def test_rows_per_point_and_noise_only_for_sensor_readers(cls, params):
    seen = []
    rows = landing_robustness(
        lambda cfg: cls(cfg, 2.5), "probe", SEEDS, deltas=(-0.04, 0.0), noises=(0.0, 0.1), done=seen.append
    )
    assert [(r["param"], r["scale"]) for r in rows] == params
    assert seen == rows  # handed out point by point, so a caller saves as it goes
    for r in rows:
        assert r["episodes"] == len(SEEDS)
        assert r["turn_met_fraction"] == 1.0  # n = 2.5 over 40 tau: J = 60 >= 10
        assert np.isfinite(r["mean_return"])
    # an open-loop profile ignores the sensors: its noise rows equal each other
    if cls is ConstantController:
        assert rows[2]["mean_return"] == pytest.approx(rows[3]["mean_return"], rel=0, abs=1e-9)


class Recorder(ConstantController):
    """Records the nominal lam it is built with and the lam its episodes fly."""

    seen: list[tuple[float, float]] = []

    def reset(self, venv):
        super().reset(venv)
        Recorder.seen.append((self.cfg.params.lam, venv.lanes.params(0).lam))


def test_a_delta_point_flies_the_perturbed_lam_with_the_nominal_model_kept():
    Recorder.seen = []
    landing_robustness(lambda cfg: Recorder(cfg, 2.5), "probe", SEEDS[:1], deltas=(-0.04, 0.02), noises=())
    assert Recorder.seen == [(150.0, pytest.approx(144.0)), (150.0, pytest.approx(153.0))]


def test_the_nominal_sweep_refuses_a_landing_policy_by_name():
    import dataclasses

    pytest.importorskip("stable_baselines3")
    from flutter_gym.evaluation.learned import load_manifest
    from flutter_gym.evaluation.robustness import robustness_rows

    shipped = load_manifest()[0]
    landing = dataclasses.replace(
        shipped, name="lander", entry={**shipped.entry, "env_id": "PanelFlutterPullUpLanding-v0"}
    )
    with pytest.raises(ValueError, match=r"'lander' is a PanelFlutterPullUpLanding-v0 policy.*--task landing"):
        robustness_rows([shipped, landing], episodes=1)


def test_a_learned_policy_flies_the_landing_rows_in_lanes_of_its_observation(tmp_path):
    """A policy trained with ``context_in_obs`` (an asymmetric critic's extra columns) and a
    training-only reward weight flies the landing table in lanes with the context appended and
    the task's own reward: the same episodes as every other row."""
    pytest.importorskip("stable_baselines3")
    import gymnasium as gym
    from stable_baselines3 import PPO

    from flutter_gym.envs.registration import LANDING_ENV_ID
    from flutter_gym.evaluation.landing import landing_rows
    from flutter_gym.evaluation.learned import load_learned, observation_kwargs

    kw = {"context_in_obs": True, "w_deflection": 0.0}
    assert observation_kwargs(kw) == {"context_in_obs": True}
    PPO("MlpPolicy", gym.make(LANDING_ENV_ID, **kw), seed=0).save(tmp_path / "ctx.zip")
    pol = load_learned(tmp_path / "ctx.zip", name="ctx", algo="PPO", env_kwargs=kw, entry={"env_id": LANDING_ENV_ID})
    rows = landing_rows(2, SEEDS[0], [pol], grid_episodes=2)
    row = next(r for r in rows if r["name"] == "ctx")
    assert row["episodes"] == 2 and row["kind"] == "learned"
    assert row["mean_return"] < 0.0  # the task's deflection term, which the training kwargs switched off
