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
