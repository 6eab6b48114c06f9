"""Evaluation on the randomized task: returns are the env's, final classes, the level-flight
reference, the grid search, the --json rows and the robustness schema."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import flutter_gym as fg  # noqa: F401  (registers the envs)
from flutter_gym.controllers.scripted import ScriptedPolicy
from flutter_gym.envs.randomized import parse_randomized
from flutter_gym.evaluation.randomized import (
    CLASSES,
    ScriptedController,
    final_classes,
    grid_search_randomized,
    run_randomized,
    summarize_randomized,
)
from tests import helpers
from tests.helpers import RID

SHORT = dict(helpers.SHORT, transient=5.0)


def test_run_randomized_returns_are_the_scalar_envs_returns():
    _, cfg = parse_randomized(SHORT)
    pol = ScriptedPolicy("constant", {"n": 3.0})
    seeds = [11, 12, 13]
    ep = run_randomized(ScriptedController([pol], 3, cfg), seeds, SHORT, classify=False)
    for i, s in enumerate(seeds):
        env = gym.make(RID, **SHORT)
        _, info = env.reset(seed=s)
        assert info["context"]["lam"] == ep.contexts[i, 0]
        total, done, k = 0.0, False, 0
        while not done:
            a = np.array([pol.action(k * cfg.control_interval, cfg.n_min, cfg.n_max)], dtype=np.float32)
            _, r, te, tr, _ = env.step(a)
            total += r
            done = te or tr
            k += 1
        assert total == pytest.approx(ep.returns[i], rel=1e-12)
        assert ep.turn_progress[i] > 0.0


def test_final_classes_of_the_two_base_case_cycles_and_a_fixed_point():
    from flutter_gym.envs.core import attractor_samples

    p = fg.PanelParams(lam=150.0, rx=-3.0 * np.pi**2)
    large = attractor_samples(p, 1e-3, "large_lco")[0]
    small = attractor_samples(p, 1e-3, "small_lco")[0]
    flat = fg.PanelParams(lam=100.0)  # below the flutter boundary: the flat plate is stable
    x = np.stack([large, small, small])
    codes, amp = final_classes([p, p, flat], x, np.ones(3), 0.365, 1e-3, 30.0)
    assert [CLASSES[c] for c in codes] == ["large_lco", "small_lco", "fixed_point"]
    assert amp[0] == pytest.approx(0.641, abs=0.01) and amp[1] == pytest.approx(0.365, abs=0.01)


def test_level_flight_reference_is_one_and_classes_cover_the_box():
    _, cfg = parse_randomized({})
    seeds = list(range(2_000_000, 2_000_048))
    lvl = run_randomized(ScriptedController([ScriptedPolicy("constant", {"n": 1.0})], 48, cfg), seeds)
    row = summarize_randomized("level", "reference", lvl, lvl)
    assert row["fatigue_vs_level"] == pytest.approx(1.0)
    assert row["turn_met_fraction"] == 0.0
    fr = row["final_class_fractions"]
    assert sum(fr[c] > 0 for c in CLASSES) == 4  # every class occurs among 48 contexts
    assert sum(d["episodes"] for d in row["per_context_class"].values()) == 48


def test_grid_search_picks_the_best_mean_return():
    res = grid_search_randomized(
        "constant", n_seeds=4, seed=20_000, env_kwargs={**SHORT, "maneuver_window": 6.0, "required_turn": 2.0}
    )
    means = [g["mean_return"] for g in res["grid"]]
    assert res["best"]["mean_return"] == max(means)
    assert len(set(np.round(means, 6))) > 3  # members really differ


def test_grid_search_refuses_an_empty_grid():
    with pytest.raises(ValueError, match="meets the turn"):
        grid_search_randomized("constant", n_seeds=2, env_kwargs=SHORT)


def _cli(argv):
    import contextlib
    import io
    import json

    from flutter_gym.cli import main

    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        rc = main(argv)
    return rc, json.loads(out.getvalue())


def test_evaluate_randomized_json_rows_carry_the_task(tmp_path):
    rc, data = _cli(["evaluate", "--task", "randomized", "--json", "--episodes", "2", "--plots", str(tmp_path)])
    assert rc == 0
    rows = data["policies"]
    assert {r["task"] for r in rows} == {"randomized"}
    assert {r["kind"] for r in rows} <= {"scripted", "learned", "reference"}
    assert {r["family"] for r in rows if r["kind"] == "scripted"} == {"constant", "sinusoidal", "trapezoid"}
    nominal = [r for r in rows if r.get("trained_on") == "PanelFlutterPullUp-v0"]
    assert nominal, "the nominal shipped policies are evaluated on the randomized task as they are"
    # they read the true modal state, which the randomized task does not give: references
    assert {(r["kind"], r["observes"]) for r in nominal} == {("reference", "full_state")}
    sac = next(r for r in rows if r["name"] == "sac_randomized")
    assert (sac["kind"], sac["observes"]) == ("learned", "sensors")  # its actor is blind to the context
    assert sac["trained_on"] == "PanelFlutterPullUpRandomized-v1"
    assert {r["observes"] for r in rows if r["kind"] == "scripted"} == {"sensors"}
    for r in rows:
        assert r["episodes"] == 2 and 0.0 <= r["small_lco_fraction"] <= 1.0
        assert set(r["final_class_fractions"]) == {
            "fixed_point",
            "small_lco",
            "large_lco",
            "chaotic",
            "diverged_or_terminated",
        }
    assert (tmp_path / "randomized" / "randomized_profiles.png").is_file()


@pytest.mark.slow
def test_robustness_json_schema():
    rc, data = _cli(["evaluate", "--robustness", "--json", "--robustness-episodes", "1", "--plots", ""])
    assert rc == 0
    rows = data["robustness"]
    assert {r["param"] for r in rows} == {"lam", "noise"}
    scales = {r["scale"] for r in rows if r["param"] == "lam"}
    assert {0.98, 0.999, 1.0, 1.001, 1.02} <= scales
    for r in rows:
        assert {"policy", "param", "scale", "mean_return", "small_lco_fraction", "turn_met_fraction"} <= set(r)
    nominal = [r for r in rows if r["policy"] == "ppo_phase_timed" and r["scale"] == 1.0 and r["param"] == "lam"]
    assert nominal and nominal[0]["small_lco_fraction"] == 1.0
