"""Continuation of periodic orbits: the Hopf-born flat-plate branch, a fold and a period
doubling located and cross-checked by brute-force simulation on both sides, the other
parameters, executors, and bad input."""

from __future__ import annotations

import concurrent.futures as cf
import math
from dataclasses import replace

import numpy as np
import pytest

import flutter_gym as fg
from flutter_gym.analysis import OrbitBranch, continue_many, continue_orbits, hopf_point, periodic_orbit
from tests.helpers import BASE, SMALL_X0


@pytest.fixture(scope="module")
def flat_branch() -> OrbitBranch:
    return continue_orbits(fg.PanelParams(), None, "lam", 400.0, from_hopf=True, max_points=60, ds_max=0.05)


def returning_period(
    params: fg.PanelParams,
    x0: np.ndarray,
    load_factor: float = 1.0,
    t_transient: float = 600.0,
    t_measure: float = 30.0,
) -> tuple[float, float]:
    """Brute force: (period, max |w|) after a long simulation -- the time to the first later
    maximum of w whose state is within 1e-3 of the first one's."""
    traj = fg.simulate(params, fg.ConstantPullUp(load_factor), t_end=t_transient + t_measure, dt=1e-3, x0=x0)
    keep = traj.t >= t_transient
    x, t = traj.x[keep], traj.t[keep]
    wd = traj.adot[keep] @ fg.coefficients(params).sensor
    idx = np.flatnonzero((wd[:-1] > 0) & (wd[1:] <= 0))
    frac = wd[idx] / (wd[idx] - wd[idx + 1])
    states = x[idx] + frac[:, None] * (x[idx + 1] - x[idx])
    times = t[idx] + frac * 1e-3
    d = np.linalg.norm(states[1:] - states[0], axis=1)
    k = 1 + int(np.flatnonzero(d < 1e-3)[0])
    return float(times[k] - times[0]), float(np.abs(traj.w[keep]).max())


def test_hopf_branch_square_root_law(flat_branch):
    lam_c = fg.flutter_boundary(fg.PanelParams())
    assert flat_branch.hopf[0] == pytest.approx(lam_c, abs=1e-6)
    assert flat_branch.stop_reason == "stop" and flat_branch.values[-1] == pytest.approx(400.0)
    near = flat_branch.values - lam_c < 3.0
    assert near.sum() >= 3
    ratio = flat_branch.amplitude[near] / np.sqrt(flat_branch.values[near] - lam_c)
    assert np.ptp(ratio) < 0.03 * ratio.mean()  # A = c sqrt(lam - lam_c)
    # the linear fit of A^2 in lam extrapolates to A = 0 at lam_c
    slope, icpt = np.polyfit(flat_branch.values[near], flat_branch.amplitude[near] ** 2, 1)
    assert -icpt / slope == pytest.approx(lam_c, abs=0.05)
    # the period starts at 2 pi / omega of the critical pair; supercritical: stable cycles
    assert flat_branch.period[0] == pytest.approx(2 * math.pi / flat_branch.hopf[1], rel=1e-3)
    assert flat_branch.stable.all() and np.all(np.diff(flat_branch.amplitude) > 0)


def test_hopf_branch_matches_simulation(flat_branch):
    i = int(np.argmin(np.abs(flat_branch.values - 380.0)))
    p, _ = flat_branch.system_at(i)
    period, amp = returning_period(p, None, t_transient=300.0)
    assert period == pytest.approx(flat_branch.period[i], abs=1e-4)
    assert amp == pytest.approx(flat_branch.amplitude[i], abs=1e-4)


def test_points_are_orbits(flat_branch):
    orb = flat_branch.orbit(len(flat_branch) // 2)
    assert orb.iterations <= 1
    np.testing.assert_allclose(orb.x0, flat_branch.x0[len(flat_branch) // 2], atol=1e-8)


def test_fold_located_and_checked_by_simulation(large):
    """The symmetric (large) cycle folds back at lam = 190.078: below the fold the panel
    stays on it; just above, from the same state, it leaves for another attractor."""
    branch = continue_orbits(BASE, large, "lam", 250.0, max_points=25)
    folds = [v for k, v in branch.bifurcations if k == "fold"]
    assert folds and folds[0] == pytest.approx(190.0782, abs=2e-3)
    fold = folds[0]
    i = branch.bifurcation_points[0]["index"]
    assert branch.values[i] < fold and branch.values[i + 1] < fold  # turned back
    assert branch.stable[i] != branch.stable[i + 1]  # stability changes at it
    below = continue_orbits(BASE, large, "lam", fold - 0.2)
    assert below.stable[-1]
    state = below.x0[-1]
    _, amp_below = returning_period(replace(BASE, lam=fold - 0.2), state, t_transient=300.0)
    assert amp_below == pytest.approx(below.amplitude[-1], abs=1e-4)
    traj = fg.simulate(replace(BASE, lam=fold + 0.2), t_end=320.0, dt=1e-3, x0=state)
    assert abs(np.abs(traj.w[traj.t > 300.0]).max() - below.amplitude[-1]) > 0.1


@pytest.mark.slow
def test_fold_converges_under_bisection(large):
    """Two different step sizes give the same fold to 1e-4 relative."""
    a = continue_orbits(BASE, large, "lam", 250.0, max_points=25)
    b = continue_orbits(BASE, large, "lam", 250.0, max_points=150, ds=0.01, ds_max=0.05)
    fa = [v for k, v in a.bifurcations if k == "fold"][0]
    fb = [v for k, v in b.bifurcations if k == "fold"][0]
    assert fa == pytest.approx(fb, rel=1e-6)


@pytest.mark.slow
def test_period_doubling_at_n128_checked_by_simulation():
    """n = 1.28: the stable orbit at lam = 150 period-doubles at lam = 149.20 going down;
    simulation returns after one period above it and after two below it."""
    orb = periodic_orbit(BASE, 1.28, t_transient=1000.0, window=30.0)
    assert orb.stable and orb.period == pytest.approx(2.7707, abs=1e-3)
    branch = continue_orbits(BASE, orb, "lam", 148.8, load_factor=1.28, max_points=60)
    pds = [b for b in branch.bifurcation_points if b["kind"] == "period_doubling"]
    assert len(pds) == 1 and pds[0]["value"] == pytest.approx(149.1995, abs=2e-3)
    assert abs(pds[0]["multipliers"][0] + 1.0) < 1e-3
    lam_pd = pds[0]["value"]
    above = periodic_orbit(replace(BASE, lam=lam_pd + 0.2), 1.28, x0=orb.x0, period=orb.period)
    assert above.stable
    period, _ = returning_period(replace(BASE, lam=lam_pd + 0.2), orb.x0, 1.28)
    assert period == pytest.approx(above.period, abs=1e-3)
    below_branch = continue_orbits(BASE, orb, "lam", lam_pd - 0.2, load_factor=1.28, locate=False)
    assert not below_branch.stable[-1]
    period2, _ = returning_period(replace(BASE, lam=lam_pd - 0.2), orb.x0, 1.28)
    assert period2 == pytest.approx(2 * below_branch.period[-1], rel=0.01)


@pytest.mark.parametrize("parameter, stop", [("load_factor", 1.1), ("rx", -3.1 * math.pi**2), ("pressure", 2.0)])
def test_other_parameters(parameter, stop):
    small = periodic_orbit(BASE, x0=SMALL_X0)
    branch = continue_orbits(BASE, small, parameter, stop, max_points=40)
    assert branch.stop_reason == "stop" and branch.values[-1] == pytest.approx(stop)
    p, n = branch.system_at(len(branch) - 1)
    assert getattr(p, parameter, n) == pytest.approx(stop)
    orb = periodic_orbit(p, n, x0=branch.x0[-1], period=float(branch.period[-1]))
    assert orb.iterations <= 2 and orb.amplitude == pytest.approx(branch.amplitude[-1], abs=1e-7)


def test_small_cycle_born_at_the_hopf_point():
    """Continued down in lam, the small cycle shrinks onto the buckled equilibrium at the
    flutter boundary (a supercritical Hopf point) and the branch ends there."""
    small = periodic_orbit(BASE, x0=SMALL_X0)
    branch = continue_orbits(BASE, small, "lam", 100.0, max_points=80)
    assert branch.stop_reason == "hopf"
    kind, value = branch.bifurcations[-1]
    assert kind == "hopf" and value == pytest.approx(fg.flutter_boundary(BASE), abs=1e-3)
    assert branch.stable.all()


def test_continue_many_on_an_executor(large):
    tasks = [dict(params=BASE, orbit=large, parameter="lam", stop=s, max_points=10) for s in (148.0, 152.0)]
    with cf.ThreadPoolExecutor(2) as ex:
        out = continue_many(tasks, ex)
    here = continue_many(tasks)
    for a, b in zip(out, here):
        np.testing.assert_allclose(a.values, b.values, rtol=1e-12)
    assert out[0].values[-1] == pytest.approx(148.0) and out[1].values[-1] == pytest.approx(152.0)


def test_hopf_point_of_the_flat_plate():
    lam_c, x_eq, omega, v = hopf_point(fg.PanelParams())
    assert lam_c == pytest.approx(343.5902, abs=1e-3) and np.all(x_eq == 0.0) and omega > 0


def test_bad_input(large):
    with pytest.raises(ValueError, match="parameter"):
        continue_orbits(BASE, large, "mach", 1.5)
    with pytest.raises(ValueError, match="from_hopf"):
        continue_orbits(BASE, None, "rx", 0.0, from_hopf=True)
    with pytest.raises(TypeError, match="Orbit"):
        continue_orbits(BASE, "orbit", "lam", 160.0)
    with pytest.raises(ValueError, match="max_points"):
        continue_orbits(BASE, large, "lam", 160.0, max_points=1)
    with pytest.raises(ValueError, match="ds"):
        continue_orbits(BASE, large, "lam", 160.0, ds=-1.0)
    with pytest.raises(TypeError, match="executor"):
        continue_many([], executor="dask")


def test_cli_continuation(tmp_path, capsys):
    import json

    from flutter_gym.cli import main

    png, npz = tmp_path / "branch.png", tmp_path / "branch.npz"
    rc = main(
        [
            "sweep",
            "continuation",
            "--lam",
            "150",
            "--rx-over-pi2",
            "-3",
            "--stop",
            "195",
            "--max-points",
            "30",
            "--overlay-num",
            "5",
            "--plot",
            str(png),
            "--out",
            str(npz),
            "--json",
        ]
    )
    assert rc == 0
    out = json.loads(capsys.readouterr().out)
    assert out["sweep"] == "continuation" and out["parameter"] == "lam"
    folds = [b["value"] for b in out["bifurcations"] if b["kind"] == "fold"]
    assert folds and folds[0] == pytest.approx(190.0782, abs=2e-3)
    assert png.stat().st_size > 10_000
    data = np.load(npz)
    assert data["x0"].shape == (out["points"], 12) and data["floquet"].dtype == complex
    assert main(["sweep", "continuation", "--from-hopf", "--parameter", "rx", "--stop", "0"]) == 2
    with pytest.raises(SystemExit):
        main(["sweep", "continuation", "--parameter", "mach"])


def test_torus_located_and_checked_by_simulation(large):
    """In the load factor the large cycle loses stability at n = 1.897 through a complex pair
    of multipliers on the unit circle: below it the panel stays on the cycle, above it the
    motion drifts away from the (now unstable) cycle."""
    branch = continue_orbits(BASE, large, "load_factor", 1.95, max_points=60)
    kinds = [k for k, _ in branch.bifurcations]
    assert kinds == ["period_doubling", "period_doubling", "torus"]
    tor = branch.bifurcation_points[-1]
    assert tor["value"] == pytest.approx(1.8970, abs=2e-3)
    (mu,) = tor["multipliers"]
    assert abs(abs(mu) - 1.0) < 1e-6 and abs(mu.imag) > 0.5
    for n, stays in ((tor["value"] - 0.017, True), (tor["value"] + 0.013, False)):
        side = continue_orbits(BASE, large, "load_factor", n, max_points=60, locate=False)
        assert side.stable[-1] == stays
        traj = fg.simulate(BASE, fg.ConstantPullUp(n), t_end=500.0, dt=1e-3, x0=side.x0[-1] + 1e-4)
        late = traj.w[traj.t > 470.0]
        drift = max(abs(late.max() - side.w_max[-1]), abs(late.min() - side.w_min[-1]))
        assert (drift < 1e-4) if stays else (drift > 0.02)


def test_overlay_splits_at_the_bifurcation(large, tmp_path):
    """Stable and unstable pieces of a plotted branch meet at the located fold."""
    from flutter_gym.analysis.branch_plots import _split, overlay_branches

    branch = continue_orbits(BASE, large, "lam", 250.0, max_points=25)
    fold = branch.bifurcations[0][1]
    pieces = _split(branch, branch.w_max)
    assert [st for _, _, st in pieces] == [True, False]
    assert pieces[0][0][-1] == pytest.approx(fold) and pieces[1][0][0] == pytest.approx(fold)
    res = fg.analysis.bifurcation(BASE, lam=[150.0, 170.0, 190.0], t_transient=20.0, t_measure=5.0, progress=False)
    fig = overlay_branches(res, [branch], labels=["large cycle"])
    fig.savefig(tmp_path / "overlay.png")
    styles = {line.get_linestyle() for line in fig.axes[0].lines if line.get_color() == "C0"}
    assert {"-", "--"} <= styles


def test_base_case_hopf_branch_reaches_the_small_cycle():
    """From the Hopf point of the buckled case the branch arrives at lam = 150 on the small
    cycle that shooting finds from a1' = 0.05."""
    branch = continue_orbits(BASE, None, "lam", 150.0, from_hopf=True, max_points=100)
    assert branch.stop_reason == "stop"
    small = periodic_orbit(BASE, x0=SMALL_X0)
    assert branch.period[-1] == pytest.approx(small.period, abs=1e-6)
    assert branch.amplitude[-1] == pytest.approx(small.amplitude, abs=1e-6)


@pytest.mark.slow
def test_switch_branch_at_a_pitchfork(large):
    """The symmetric cycle's branch point at lam = 134.89 is a pitchfork: the crossing branch
    carries asymmetric cycles (w_min != -w_max), stable just below it where the symmetric
    cycle is unstable, and stays between the two branch points."""
    from flutter_gym.analysis import switch_branch

    sym = continue_orbits(BASE, large, "lam", 128.0, max_points=120, ds_max=0.05)
    (bp,) = [v for k, v in sym.bifurcations if k == "branch_point"]
    assert bp == pytest.approx(134.888, abs=2e-3)
    asym = switch_branch(sym, 0, max_points=40)
    assert np.all(np.abs(asym.w_max + asym.w_min)[1:] > 1e-3)
    assert np.all((asym.values > 121.3) & (asym.values < bp + 1e-6))
    near = asym.values > bp - 0.5
    assert near.any() and asym.stable[near].all()
    assert not sym.stable[-1]
