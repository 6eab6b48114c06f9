"""Response classes against the paper's cases (lam = 150, Rx = -3 pi^2) and a chaotic case."""

from __future__ import annotations

import numpy as np
import pytest

import flutter_gym as fg
from flutter_gym.analysis import classify
from flutter_gym.analysis._common import Stats
from flutter_gym.analysis.classify import CHAOS_LLE, classify_arrays, default_transient
from tests.helpers import BASE


def test_paper_base_case_is_three_orbit_snap_through():
    # Paper Fig. 3a: n = 1 from a_1' = 1 is periodic, "three orbits in evidence".
    r = classify(BASE, fg.ConstantPullUp(1.0))
    assert r.kind == "periodic"
    assert r.n_orbits == 3
    assert r.w_max == pytest.approx(0.641, abs=0.005)
    assert r.w_min == pytest.approx(-0.641, abs=0.005)  # snap-through: symmetric
    assert abs(r.lle) < 0.01
    assert r.period == pytest.approx(0.691, abs=0.005)


def test_two_orbits_at_n2():
    # Paper Fig. 10b: a steady n = 2 pull-up gives "a limit cycle with two orbits".
    r = classify(BASE, fg.ConstantPullUp(2.0))
    assert r.kind == "periodic" and r.n_orbits == 2


def test_large_load_factor_suppresses_motion():
    # Paper Fig. 3c reports a fixed point already at n = 3. This model, from the paper's
    # x0, still oscillates at n = 3 (a two-orbit cycle, w in [-0.539, -0.010]; a stable
    # buckled-down equilibrium coexists); the motion ceases at n = 4.
    r3 = classify(BASE, fg.ConstantPullUp(3.0))
    assert r3.kind == "periodic" and r3.n_orbits == 2
    assert r3.w_min == pytest.approx(-0.539, abs=0.005)
    r4 = classify(BASE, fg.ConstantPullUp(4.0))
    assert r4.kind == "fixed_point"
    assert r4.w_max - r4.w_min < 1e-6
    assert r4.lle == pytest.approx(-fg.coefficients(BASE).delta / 2.0, rel=0.05)
    assert r4.period is None and r4.n_orbits is None


def test_maneuver_makes_the_response_chaotic():
    # Chaos near n = 1.2 at lam = 140, Rx = -3 pi^2 (the paper: chaos at n = 1.28, lam = 150,
    # judged by eye; here lam = 150, n = 1.28 is an 8-orbit cycle).
    p = fg.PanelParams(lam=140.0, rx=-3.0 * np.pi**2)
    r = classify(p, fg.ConstantPullUp(1.2))
    assert r.kind == "chaotic"
    assert r.lle > 10 * CHAOS_LLE  # 0.90
    assert r.n_orbits is None
    # the same point without the maneuver is a simple (one-orbit) limit cycle
    r1 = classify(p, fg.ConstantPullUp(1.0))
    assert r1.kind == "periodic" and r1.n_orbits == 1


def test_rules_on_synthetic_sections():
    # quasi-periodic: section points on a closed curve; periodic: 3 repeated points.
    k, n = 200, 2
    theta = np.sqrt(2.0) * np.pi * np.arange(k)
    cross = np.full((3, k, 2 + 2 * n), np.nan)
    cross[:, :, 0] = np.arange(k)
    cross[0, :, 1] = np.cos(theta)
    cross[0, :, 2] = np.sin(theta)
    cross[0, :, 3] = 0.0
    pts = np.array([[0.5, 0.1, 0.0], [-0.5, 0.2, 0.1], [0.0, -0.3, 0.2]])
    cross[1, :, 1:4] = pts[np.arange(k) % 3]
    cross[2, :, 1:4] = 0.0
    unused = np.full(3, np.nan)  # the reductions the rules do not read
    stats = Stats(
        w_min=np.array([-1.0, -0.5, -0.5]),
        w_max=np.array([1.0, 0.5, 0.5]),
        w_mean=unused,
        w_rms=unused,
        n_peaks=np.zeros(3, dtype=int),
        peaks=np.full((3, 1), np.nan),
        n_cross=np.array([k, k, k]),
        cross=cross,
        x_final=np.zeros((3, 2 * n)),
        done=np.full(3, 10),
        n_steps=10,
    )
    codes, n_orb, period = classify_arrays(stats, np.array([0.0, 0.0, 0.3]), n)
    assert codes.tolist() == [2, 1, 3]
    assert n_orb[1] == 3 and period[1] == pytest.approx(3.0)


def test_transient_rule_and_validation():
    assert default_transient(BASE) == 300.0
    slow = fg.PanelParams(lam=5.0)
    assert default_transient(slow) == pytest.approx(100.0 / fg.coefficients(slow).delta)
    with pytest.raises(ValueError, match="max_points"):
        classify(BASE, None, 1.0, 1.0, max_points=1)
    with pytest.raises(TypeError, match="PanelParams"):
        classify("panel")


@pytest.mark.parametrize("load_factor", [1.0, 1.5])
def test_strong_compression_is_broadly_chaotic(load_factor):
    # Rx = -4 pi^2, lam in 120-220: chaos over most of the (lam, n) plane (the paper: "broadly";
    # experiments/analysis_figures/plot_analysis.py maps it). Here even level flight is chaotic (lle 1.73 at n = 1).
    r = classify(fg.PanelParams(lam=150.0, rx=-4.0 * np.pi**2), fg.ConstantPullUp(load_factor))
    assert r.kind == "chaotic"
    assert r.lle > 0.5


def test_quasi_periodic_torus():
    # lam = 170, Rx = -3 pi^2, n = 1.6: the Poincare points fill closed curves (a 2-torus,
    # experiments/analysis_figures/plot_analysis.py class map), the leading exponent is zero.
    r = classify(fg.PanelParams(lam=170.0, rx=-3.0 * np.pi**2), fg.ConstantPullUp(1.6))
    assert r.kind == "quasi_periodic"
    assert abs(r.lle) < 0.01 and r.period is None
    x = r.section[:, 2:8]
    d = np.linalg.norm(x[:, None, :] - x[None, :, :], axis=2)
    np.fill_diagonal(d, np.inf)
    # points never repeat (a periodic orbit repeats to ~1e-8)
    assert np.median(d.min(axis=1)) > 1e-5 * (r.w_max - r.w_min)
