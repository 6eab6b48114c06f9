"""flutter-gym evaluate: rainflow/Miner damage by hand, the small-cycle judgement, the
harness against the scalar env, and the documented --json schema."""

from __future__ import annotations

import contextlib
import io
import json
import math

import gymnasium as gym
import numpy as np
import pytest

import flutter_gym  # noqa: F401  (registers the env)
from flutter_gym.controllers.scripted import ScriptedPolicy
from flutter_gym.envs.panel_env import parse_config
from flutter_gym.evaluation.fatigue import (
    DEFAULT_SN,
    SNCurve,
    miner_damage,
    rainflow_cycles,
    stress_per_unit_w,
)
from flutter_gym.evaluation.harness import (
    SMALL_LCO_THRESHOLD,
    overlapping_seed_ranges,
    run_episodes,
    small_lco_amplitude,
)

pytest.importorskip("rainflow")


def test_stress_scaling_is_first_mode_bending():
    # E/(1-nu^2) * pi^2/2 * (h/a)^2 = 70e9/0.91 * 4.9348 * 6.4e-5 = 24.29 MPa per unit w/h
    assert stress_per_unit_w() == pytest.approx(70e9 / 0.91 * 0.5 * math.pi**2 * 0.008**2)
    assert stress_per_unit_w() / 1e6 == pytest.approx(24.29, abs=0.01)


def test_rainflow_pure_sine_counts_and_damage_by_hand():
    # 10 periods of A sin(2 pi t) from 0 to 0: turning points 0, +A, -A, ..., -A, 0, i.e. 21
    # ranges: 19 half cycles of range 2A (= 9.5 cycles) and two half cycles of range A.
    a = 0.5
    t = np.linspace(0.0, 10.0, 10001)
    ranges, counts = rainflow_cycles(a * np.sin(2 * np.pi * t))
    full = np.isclose(ranges, 2 * a)
    assert counts[full].sum() == pytest.approx(9.5)
    assert counts[np.isclose(ranges, a)].sum() == pytest.approx(1.0)
    assert counts.sum() == pytest.approx(10.5)
    k = 24.0e6  # Pa per unit w/h (explicit, not the default)
    sn = SNCurve(sigma_f=900e6, b=-0.102)
    n_full = 0.5 * (k * a / 900e6) ** (1 / -0.102)          # amplitude k A
    n_half = 0.5 * (k * a / 2 / 900e6) ** (1 / -0.102)      # amplitude k A / 2
    expected = 9.5 / n_full + 1.0 / n_half
    assert miner_damage(a * np.sin(2 * np.pi * t), sn, k) == pytest.approx(expected, rel=1e-9)
    # Basquin: doubling the amplitude multiplies the damage by 2^(1/0.102) ~ 890
    d2 = miner_damage(2 * a * np.sin(2 * np.pi * t), sn, k)
    assert d2 / expected == pytest.approx(2 ** (1 / 0.102), rel=1e-9)


def test_sn_curve_reversals():
    # sigma_a = sigma_f (2N)^b  <=>  N = 0.5 (sigma_a/sigma_f)^(1/b); at sigma_f: half a cycle
    assert DEFAULT_SN.cycles_to_failure(DEFAULT_SN.sigma_f) == pytest.approx(0.5)
    assert miner_damage(np.zeros(100)) == 0.0


def test_small_cycle_judgement_on_the_two_cycles():
    from flutter_gym.envs.core import attractor_samples

    cfg = parse_config({})
    big = attractor_samples(cfg.params, cfg.dt, "large_lco")[0]
    small = attractor_samples(cfg.params, cfg.dt, "small_lco")[0]
    amp = small_lco_amplitude(cfg, np.stack([big, small]), np.array([1.0, 1.0]), level_time=10.0)
    assert amp[0] == pytest.approx(0.641, abs=0.01)
    assert amp[1] == pytest.approx(0.365, abs=0.01)
    assert amp[0] > SMALL_LCO_THRESHOLD > amp[1]


def test_harness_returns_equal_the_scalar_env():
    pol = ScriptedPolicy("trapezoid", {"n_hold": 2.5, "t_start": 1.0, "t_hold": 2.0, "rate": 0.3})
    kw = {"maneuver_window": 8.0, "coast_window": 2.0}
    cfg = parse_config(kw)
    seeds = [7, 8]
    b = run_episodes(lambda o, k, tau: np.full(len(seeds), pol.action(tau, cfg.n_min, cfg.n_max)), seeds, kw,
                     level_time=6.0)
    env = gym.make("PanelFlutterPullUp-v0", max_episode_steps=cfg.episode_steps, **kw)
    for i, s in enumerate(seeds):
        env.reset(seed=s)
        ret, k, done = 0.0, 0, False
        while not done:
            a = np.array([pol.action(k * cfg.control_interval, cfg.n_min, cfg.n_max)], dtype=np.float32)
            _, r, term, trunc, info = env.step(a)
            ret += r
            k += 1
            done = term or trunc
        assert b.returns[i] == pytest.approx(ret, rel=1e-12, abs=1e-12)
        np.testing.assert_allclose(b.final_state[i], info["panel_state"], rtol=0, atol=0)


def test_seed_ranges_are_reported():
    assert overlapping_seed_ranges(1_000_000, 30) == []
    assert overlapping_seed_ranges(0, 2)
    assert overlapping_seed_ranges(20_000, 5)


def _run_cli(argv):
    from flutter_gym.cli import main

    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        rc = main(argv)
    return rc, out.getvalue()


def test_evaluate_json_schema_two_seeds(tmp_path):
    rc, text = _run_cli(["evaluate", "--json", "--episodes", "2", "--plots", str(tmp_path)])
    assert rc == 0
    data = json.loads(text)
    assert set(data) == {"policies"}
    pols = data["policies"]
    kinds = {p["kind"] for p in pols}
    assert kinds <= {"scripted", "learned", "reference"}
    # the nominal task observes the full state: nothing there is a reference
    assert {p["kind"] for p in pols if p["task"] == "nominal"} <= {"scripted", "learned"}
    assert {p.get("family") for p in pols if p["kind"] == "scripted"} == {"constant", "sinusoidal", "trapezoid"}
    assert any(p["kind"] == "learned" for p in pols), "the shipped policy must be evaluated"
    for p in pols:
        for key in ("name", "kind", "observes", "mean_return", "small_lco_fraction", "turn_met_fraction",
                    "return_ci95", "chaotic_time_fraction", "max_abs_w", "fatigue_damage"):
            assert key in p, key
        assert isinstance(p["name"], str) and math.isfinite(p["mean_return"])
        for key in ("small_lco_fraction", "turn_met_fraction", "chaotic_time_fraction"):
            assert 0.0 <= p[key] <= 1.0
        assert p["episodes"] == 2
        if p["kind"] == "scripted":
            assert p["turn_met_fraction"] == 1.0
    assert sorted(p.name for p in tmp_path.glob("*.png")) == ["profiles.png", "returns.png"]


def test_evaluate_bad_input():
    rc, _ = _run_cli(["evaluate", "--episodes", "0", "--plots", ""])
    assert rc == 2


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
