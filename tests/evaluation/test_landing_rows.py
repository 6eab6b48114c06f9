"""``flutter-gym evaluate --task landing``'s rows: both scripted families are grid-searched on
training episodes and flown on the same test episodes, and every other row is paired with the
better of them."""

from __future__ import annotations

from flutter_gym.evaluation.landing import CONSTANTS, DELAYED_FEEDBACK_GRID, format_landing_table, landing_rows


def test_the_scripted_rows_are_the_grid_searched_constant_and_delayed_feedback():
    rows = landing_rows(4, 3_000_000, [], grid_episodes=4)
    names = [r["name"] for r in rows]
    assert names[0].startswith("constant(") and names[1].startswith("delayed_feedback(")
    assert names[2].startswith("phase_timed")
    feedback = rows[1]
    assert (feedback["kind"], feedback["observes"]) == ("scripted", "sensors")
    assert len(feedback["grid_search"]["grid"]) == len(DELAYED_FEEDBACK_GRID)
    assert len(rows[0]["grid_search"]["grid"]) == len(CONSTANTS)
    best = max((r for r in rows if r["kind"] == "scripted"), key=lambda r: (r["landing_fraction"], r["mean_return"]))
    assert all(r["best_scripted"] == best["name"] for r in rows)
    assert all("landing_vs_best_scripted" in r for r in rows if r is not best)
    assert rows[2]["kind"] == "reference"  # the phase-timed rule reads the true state
    assert all(len(r["landed"]) == 4 for r in rows)
    assert "delayed_feedback(" in format_landing_table(rows)


def test_the_robustness_sweep_has_the_delayed_feedback_at_every_point():
    from flutter_gym.evaluation.landing import landing_robustness_rows
    from flutter_gym.evaluation.landing_learned import DELTAS, NOISES

    rows = landing_robustness_rows([], 2, 3_000_000)
    assert {r["policy"] for r in rows} == {rows[0]["policy"]} and rows[0]["policy"].startswith("delayed_feedback(")
    assert [(r["param"], r["scale"]) for r in rows] == [("delta", float(d)) for d in DELTAS] + [
        ("noise", float(s)) for s in NOISES
    ]
    assert all(r["episodes"] == 2 and r["task"] == "landing" for r in rows)
