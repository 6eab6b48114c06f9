"""Scripted pull-ups meet the turn (exactly, by hand and in the env), respect the g-onset limit,
and their grid search returns its best member; the shipped best.json is its grid's argmax."""

from __future__ import annotations

import json

import numpy as np
import pytest

import flutter_gym  # noqa: F401
from flutter_gym.controllers.scripted import FAMILIES, ScriptedPolicy, family_grid, flown_impulse
from flutter_gym.envs.panel_env import parse_config
from flutter_gym.evaluation.grid_search import grid_search, load_best
from flutter_gym.evaluation.harness import run_episodes
from flutter_gym.paths import scripted_dir


def test_every_grid_member_is_built_to_meet_the_turn():
    cfg = parse_config({})
    for fam in FAMILIES:
        grid = family_grid(fam, cfg)
        assert len(grid) >= 10
        assert all(flown_impulse(p, cfg) >= cfg.required_turn for p in grid)


def test_scripted_best_members_meet_the_turn_in_the_env():
    cfg = parse_config({})
    best = load_best()
    assert [p.family for p in best] == list(FAMILIES)
    seeds = [3, 4]
    for p in best:
        b = run_episodes(
            lambda o, k, tau, p=p: np.full(2, p.action(tau, cfg.n_min, cfg.n_max)), seeds, {}, level_time=6.0
        )
        assert np.all(b.turn_progress >= 1.0), p.name
        # the exact impulse of the flown (rate-limited) profile is the env's
        assert b.turn_progress[0] * cfg.required_turn == pytest.approx(flown_impulse(p, cfg), rel=1e-9)


def test_trapezoid_respects_the_g_onset_limit():
    cfg = parse_config({})
    for p in family_grid("trapezoid", cfg):
        t = np.linspace(0, cfg.maneuver_window, 20001)
        slope = np.abs(np.diff(p.command(t))) / np.diff(t)
        assert slope.max() <= cfg.rate_per_tau * (1 + 1e-6)


def test_constant_turn_by_hand():
    # constant n: ramp at rate r to n, then hold: J = (n-1) (T - (n-1)/(2r))
    cfg = parse_config({})
    n = 2.0
    r = cfg.rate_per_tau
    assert flown_impulse(ScriptedPolicy("constant", {"n": n}), cfg) == pytest.approx(
        (n - 1) * (cfg.maneuver_window - (n - 1) / (2 * r)), rel=1e-6
    )  # float32 action
    with pytest.raises(ValueError):
        ScriptedPolicy("constant", {})
    with pytest.raises(ValueError):
        ScriptedPolicy("loop", {"n": 2})


def test_grid_search_returns_its_best_member():
    grid = [ScriptedPolicy("constant", {"n": n}) for n in (1.75, 3.25, 6.0)]
    res = grid_search("constant", n_seeds=2, grid=grid)
    returns = [r["mean_return"] for r in res["grid"]]
    assert res["best"]["name"] == res["grid"][int(np.argmax(returns))]["name"]
    assert res["best"]["mean_return"] == max(returns)


def test_shipped_best_json_is_the_argmax_of_its_grid():
    best = json.loads((scripted_dir() / "best.json").read_text())
    for fam in FAMILIES:
        grid = json.loads((scripted_dir() / f"grid_{fam}.json").read_text())["grid"]
        top = max(grid, key=lambda r: r["mean_return"])
        assert best[fam]["name"] == top["name"]
        assert all(r["turn_met_fraction"] == 1.0 for r in grid)
