"""The phase-timed demonstrator: it times the phase and lands on the small cycle, and refuses
what it cannot fly."""

from __future__ import annotations

import pytest

from flutter_gym.controllers.phase_timed import PhaseTimedPullUp
from flutter_gym.envs.config import EnvConfig
from flutter_gym.evaluation.harness import run_episodes, summarize


def test_expert_times_the_phase_and_lands_on_the_small_cycle(expert):
    cfg = expert.cfg
    # the trapezoid: J = 1.05 J_req in all, the ramp down (dn^2 / 2 rate) after the stop
    dn, rate = 1.0, cfg.rate_per_tau
    assert expert.stop_progress == pytest.approx((10.5 - 0.5 * dn * dn / rate - 0.05) / 10.0)
    assert expert.hold_until == pytest.approx(10.5)
    assert 20 <= expert.arc_samples <= 40  # about 0.026 tau of the 0.692 tau cycle
    assert expert.half_width == expert.arc_samples // 2 - 3
    r = summarize("e", "expert", run_episodes(expert.action_fn(), list(range(1_000_000, 1_000_008))))
    assert r["small_lco_fraction"] == 1.0 and r["turn_met_fraction"] == 1.0
    assert r["mean_return"] > -40.0  # the fixed-point optimum of PPO is -38.6


def test_expert_refuses_what_it_cannot_fly():
    with pytest.raises(ValueError, match="needs observation='full', got 'sensors'"):
        PhaseTimedPullUp(EnvConfig(observation="sensors"))
    with pytest.raises(ValueError, match=r"n_peak must lie in \(1.0, 6.0\], got 7.0"):
        PhaseTimedPullUp(EnvConfig(), n_peak=7.0)
    with pytest.raises(ValueError, match="ramps alone deliver more than"):
        PhaseTimedPullUp(EnvConfig(), n_peak=5.0)
