"""The evaluation harness and flutter-gym evaluate: the small-cycle judgement, returns equal to
the scalar env's, seed ranges, the documented --json schema, the demonstrator as a row."""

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
from flutter_gym.evaluation.harness import (
    SMALL_LCO_THRESHOLD,
    overlapping_seed_ranges,
    run_episodes,
    small_lco_amplitude,
)

pytest.importorskip("rainflow")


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
    b = run_episodes(
        lambda o, k, tau: np.full(len(seeds), pol.action(tau, cfg.n_min, cfg.n_max)), seeds, kw, level_time=6.0
    )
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
        for key in (
            "name",
            "kind",
            "observes",
            "mean_return",
            "small_lco_fraction",
            "turn_met_fraction",
            "return_ci95",
            "chaotic_time_fraction",
            "max_abs_w",
            "fatigue_damage",
        ):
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


def test_evaluate_can_add_the_demonstrator_as_a_scripted_row():
    from flutter_gym.evaluation.harness import evaluate

    rows, batches = evaluate(episodes=2, scripted=[], learned=[], expert=True)
    assert [(r["kind"], r["family"]) for r in rows] == [("scripted", "phase_timed")]
    assert rows[0]["params"] == {"n_peak": 2.0, "impulse_factor": 1.05, "margin": 3}
    assert rows[0]["small_lco_fraction"] == 1.0


def test_every_row_is_paired_with_the_best_open_loop_scripted_row():
    """The paired column: the baseline is the best grid-searched family (not the demonstrator),
    the difference is the difference of the means on the same episodes, and the verdict
    follows its interval."""
    from flutter_gym.evaluation.harness import SMALL_LCO_THRESHOLD, evaluate, format_table

    rows, batches = evaluate(episodes=6, learned=[], expert=True)
    open_loop = [r for r in rows if r["kind"] == "scripted" and r["family"] != "phase_timed"]
    base = max(open_loop, key=lambda r: r["mean_return"])
    assert "paired_with_best_scripted" not in base
    for r in rows:
        if r is base:
            continue
        p = r["paired_with_best_scripted"]
        assert p["baseline"] == base["name"]
        d = p["return"]["mean"]
        assert d["point"] == pytest.approx(r["mean_return"] - base["mean_return"], abs=1e-12)
        assert d["low"] <= d["point"] <= d["high"]
        assert p["return"]["verdict"] == ("beats" if d["low"] > 0 else "behind" if d["high"] < 0 else "tie")
        lco = np.mean(batches[r["name"]].small_amplitude < SMALL_LCO_THRESHOLD)
        assert p["small_lco"]["mean"]["point"] == pytest.approx(lco - base["small_lco_fraction"], abs=1e-12)
    demo = next(r for r in rows if r["family"] == "phase_timed")
    # the demonstrator lands every episode of the exact model, the best constant does not
    assert demo["paired_with_best_scripted"]["small_lco"]["mean"]["point"] > 0
    table = format_table(rows)
    assert f"return minus {base['name']}" in table and "(baseline)" in table
