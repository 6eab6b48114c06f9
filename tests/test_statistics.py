"""Benchmark statistics: coverage of the bootstrap intervals, pairing, wins, verdicts."""

from __future__ import annotations

import numpy as np
import pytest

from flutter_gym.evaluation import statistics as S


def test_mean_interval_covers_the_true_mean_at_the_nominal_rate():
    rng = np.random.default_rng(1)
    trials, hits = 150, 0
    for i in range(trials):
        x = rng.normal(2.0, 3.0, 60)
        est = S.interval_estimates(x, reps=300, seed=i)["mean"]
        hits += est.low <= 2.0 <= est.high
    assert 0.88 <= hits / trials <= 0.99


def test_runs_and_episodes_both_widen_the_interval():
    # five runs with a per-run offset (a training seed shifts every episode): drawing whole
    # runs puts that spread into the interval
    rng = np.random.default_rng(2)
    episodes = rng.normal(0.0, 1.0, 200)
    same = np.tile(episodes, (5, 1))
    spread = same + rng.normal(0.0, 2.0, (5, 1))
    w_same = S.interval_estimates(same, reps=500)["mean"]
    w_spread = S.interval_estimates(spread, reps=500)["mean"]
    assert (w_spread.high - w_spread.low) > 1.5 * (w_same.high - w_same.low)


def test_paired_interval_is_narrower_than_unpaired_on_correlated_rows():
    rng = np.random.default_rng(3)
    common = rng.normal(-60.0, 8.0, 256)  # the episode's difficulty, shared by both rows
    a = common + 0.5 + rng.normal(0.0, 1.0, 256)
    b = common + rng.normal(0.0, 1.0, 256)
    paired = S.paired_difference(a, b, reps=1000)["mean"]
    unpaired = S.unpaired_difference(a, b, reps=1000)["mean"]
    assert paired.point == pytest.approx(np.mean(a) - np.mean(b))
    assert (paired.high - paired.low) < 0.3 * (unpaired.high - unpaired.low)
    assert S.verdict(paired) == "beats"  # 0.5 with a paired sd of ~1.4 / sqrt(256)
    assert S.verdict(unpaired) == "tie"  # lost in the episodes' common spread
    assert paired.low <= 0.5 <= paired.high


def test_win_fraction_and_verdicts():
    a = np.array([1.0, 2.0, 3.0, 4.0])
    b = np.array([0.0, 2.0, 5.0, 1.0])
    assert S.win_fraction(a, b) == pytest.approx((1 + 0.5 + 0 + 1) / 4)
    assert S.verdict(S.Interval(0.1, -0.2, 0.4)) == "tie"
    assert S.verdict(S.Interval(-1.0, -1.5, -0.5)) == "behind"
    # a one-run row is paired with every run of a many-run row
    runs = np.stack([a, a + 10.0])
    assert S.win_fraction(runs, b) == pytest.approx((2.5 + 4) / 8)


def test_iqm_is_rliables_and_the_seed_fixes_the_interval():
    from rliable import metrics

    x = np.random.default_rng(5).normal(size=(3, 100))
    est = S.interval_estimates(x, reps=200, seed=7)
    assert est["iqm"].point == pytest.approx(metrics.aggregate_iqm(x))
    assert S.interval_estimates(np.arange(100.0), reps=20)["iqm"].point == pytest.approx(49.5)
    assert est == S.interval_estimates(x, reps=200, seed=7)
    state = np.random.get_state()[1].copy()
    S.interval_estimates(x, reps=50, seed=3)
    assert np.array_equal(np.random.get_state()[1], state)  # the global generator is restored


def test_bad_inputs_name_the_value():
    with pytest.raises(ValueError, match="at least 2 episodes"):
        S.interval_estimates([1.0])
    with pytest.raises(ValueError, match="same episodes"):
        S.paired_difference(np.zeros(5), np.zeros(6))
    with pytest.raises(ValueError, match="finite"):
        S.interval_estimates([1.0, np.nan])
    with pytest.raises(ValueError, match="cannot be paired"):
        S.paired_difference(np.zeros((2, 5)), np.zeros((3, 5)))


def test_row_statistics_is_json_ready():
    rng = np.random.default_rng(4)
    base = rng.normal(0.0, 1.0, 64)
    out = S.row_statistics(base + 0.01, base, reps=200)
    assert out["runs"] == 1 and out["episodes"] == 64
    assert out["paired"]["verdict"] == "beats" and out["paired"]["win_fraction"] == 1.0
    assert set(out["mean"]) == {"point", "low", "high"}
