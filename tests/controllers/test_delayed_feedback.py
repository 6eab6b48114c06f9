"""Time-delayed feedback descent of the landing task: the feedback term vanishes on an orbit
of the small cycle's period and acts on a deviation from it; on training episodes it lands
more often than the same descent without feedback."""

from __future__ import annotations

import numpy as np
import pytest

from flutter_gym.controllers.delayed_feedback import SMALL_CYCLE_PERIOD, DelayedFeedbackDescent
from flutter_gym.envs.landing import PanelFlutterPullUpLandingVectorEnv
from flutter_gym.evaluation.landing_references import fly_landing
from flutter_gym.splits import grid_seeds


@pytest.fixture(scope="module")
def cfg():
    return PanelFlutterPullUpLandingVectorEnv(1).cfg


def commands(ctrl, cfg, period, tau_end=30.0, amplitude=0.4):
    """Load factors the controller commands on a sensed ``amplitude sin(2 pi t / period)``."""
    ctrl.lanes(1)
    k_mid, k = ctrl.i_w, len(cfg.sensor_points)
    out = []
    for step in range(int(round(tau_end / cfg.control_interval))):
        t = step * cfg.control_interval
        obs = np.zeros((1, 2 * k + 4), dtype=np.float32)
        obs[0, k_mid] = amplitude * np.sin(2 * np.pi * t / period)
        obs[0, k + k_mid] = amplitude * 2 * np.pi / period * np.cos(2 * np.pi * t / period) / 10.0
        out.append((t, float(cfg.load_factor_of(ctrl.act(obs, step, t))[0])))
    return np.array(out)


def test_the_feedback_vanishes_on_an_orbit_of_the_small_cycles_period(cfg):
    fb = commands(DelayedFeedbackDescent(cfg, -3.0, 0.2), cfg, SMALL_CYCLE_PERIOD)
    ref = commands(DelayedFeedbackDescent(cfg, 0.0, 0.2), cfg, SMALL_CYCLE_PERIOD)
    descending = fb[:, 0] > 14.0 + (4.0 - 2.75) / cfg.rate_per_tau
    assert descending.sum() > 50
    # what is left is the interpolation error of the delayed sample (cubic Hermite over samples
    # 0.1 tau apart, 1.5 rad of this orbit): gain 3 times about 0.5 % of the amplitude, against
    # 3 x 0.78 for an orbit of a period 30 % longer (the next test)
    assert np.max(np.abs(fb[descending, 1] - ref[descending, 1])) < 0.01
    # the reference: settle at 4, then down at 0.2 per tau from 2.75 towards level flight
    assert ref[0, 1] == pytest.approx(4.0, abs=1e-5)
    t_fast = 14.0 + (4.0 - 2.75) / cfg.rate_per_tau
    i = np.searchsorted(ref[:, 0], t_fast + 5.0)
    assert ref[i, 1] == pytest.approx(2.75 - 0.2 * (ref[i, 0] - t_fast), abs=1e-4)


def test_the_feedback_acts_on_a_deviation_from_that_period(cfg):
    period = 1.3 * SMALL_CYCLE_PERIOD
    fb = commands(DelayedFeedbackDescent(cfg, -1.0, 0.2), cfg, period)
    ref = commands(DelayedFeedbackDescent(cfg, 0.0, 0.2), cfg, period)
    descending = fb[:, 0] > 14.0 + (4.0 - 2.75) / cfg.rate_per_tau + 1.0
    diff = fb[descending, 1] - ref[descending, 1]
    # gain (w(t) - w(t - T)) with w = 0.4 sin: amplitude 0.8 |sin(pi T / period)| = 0.78
    assert np.max(np.abs(diff)) == pytest.approx(0.8 * abs(np.sin(np.pi * SMALL_CYCLE_PERIOD / period)), rel=0.03)


def test_on_training_episodes_the_feedback_lands_more_than_the_bare_descent():
    seeds = grid_seeds("PanelFlutterPullUpLanding-v0", 64, owner="test")
    venv = PanelFlutterPullUpLandingVectorEnv(len(seeds))
    with_fb = fly_landing(DelayedFeedbackDescent(venv.cfg, -3.0, 0.2), seeds, venv=venv)
    bare = fly_landing(DelayedFeedbackDescent(venv.cfg, 0.0, 0.2), seeds, venv=venv)
    assert with_fb.turn_met.all() and bare.turn_met.all()
    assert np.mean(with_fb.landed) > np.mean(bare.landed) + 0.1  # 0.34 against 0.13 on these episodes


@pytest.mark.parametrize(
    ("kwargs", "names"),
    [
        ({"gain": -3.0, "rate": 0.0}, "rate"),
        ({"gain": float("nan"), "rate": 0.2}, "gain"),
        ({"gain": -3.0, "rate": 0.2, "period": 0.05}, "period"),
        ({"gain": -3.0, "rate": 0.2, "n_fast": 5.0}, "n_fast"),
    ],
)
def test_bad_settings_are_refused_by_name(cfg, kwargs, names):
    with pytest.raises(ValueError, match=names):
        DelayedFeedbackDescent(cfg, **kwargs)


def test_a_full_state_task_is_refused():
    full = PanelFlutterPullUpLandingVectorEnv(1, observation="full").cfg
    with pytest.raises(ValueError, match="observation='sensors'"):
        DelayedFeedbackDescent(full, -3.0, 0.2)


def test_each_lane_keeps_its_own_clock(cfg):
    """An auto-reset lane restarts alone: its commands are those of a fresh controller."""
    rng = np.random.default_rng(0)
    k = len(cfg.sensor_points)
    obs = rng.normal(0.0, 0.3, (400, 2, 2 * k + 4)).astype(np.float32)
    two, fresh = DelayedFeedbackDescent(cfg, -3.0, 0.2), DelayedFeedbackDescent(cfg, -3.0, 0.2)
    two.lanes(2)
    fresh.lanes(1)
    for step in range(400):
        if step == 150:
            two.restart(np.array([1]))
        n, _ = two.command(obs[step])
        if step >= 150:
            m, _ = fresh.command(obs[step, 1:])
            assert n[1] == m[0]
    assert two.k.tolist() == [400, 250]
