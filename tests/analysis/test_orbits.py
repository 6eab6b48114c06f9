"""Periodic orbits by Newton shooting: the base case's two cycles against long simulation,
return to x0, the trivial Floquet multiplier, an unstable orbit, and bad input."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

import flutter_gym as fg
from flutter_gym.analysis import Orbit, OrbitNotConverged, continue_orbits, periodic_orbit
from tests.helpers import BASE, SMALL_X0


@pytest.fixture(scope="module")
def small() -> Orbit:
    return periodic_orbit(BASE, x0=SMALL_X0, t_transient=200.0)


def simulated_cycle(x0: np.ndarray | None, t_transient: float = 400.0, t_measure: float = 40.0) -> tuple[float, float]:
    """(period, max |w|) from a long simulation: mean spacing of the upward zero crossings
    of w' that return to the first one's state, and the largest |w| recorded."""
    traj = fg.simulate(BASE, t_end=t_transient + t_measure, dt=1e-3, x0=x0)
    keep = traj.t >= t_transient
    w, t = traj.w[keep], traj.t[keep]
    sensor = fg.coefficients(BASE).sensor
    wd = traj.adot[keep] @ sensor
    idx = np.flatnonzero((wd[:-1] > 0) & (wd[1:] <= 0))
    frac = wd[idx] / (wd[idx] - wd[idx + 1])
    times = t[idx] + frac * 1e-3
    x = traj.x[keep]
    states = x[idx] + frac[:, None] * (x[idx + 1] - x[idx])
    # the first later crossing at (nearly) the same state closes one period
    d = np.linalg.norm(states[1:] - states[0], axis=1)
    k = 1 + int(np.flatnonzero(d < 1e-3)[0])
    n_periods = (len(times) - 1) // k
    period = (times[n_periods * k] - times[0]) / n_periods
    return float(period), float(np.abs(w).max())


def test_large_cycle_period_and_amplitude(large):
    assert large.period == pytest.approx(0.6914, abs=2e-4)  # issue: 0.692 tau
    assert large.amplitude == pytest.approx(0.641, abs=1e-3)
    assert large.w_min == pytest.approx(-large.w_max, abs=1e-6)  # symmetric snap-through cycle
    period, amp = simulated_cycle(None)
    assert large.period == pytest.approx(period, abs=1e-4)
    assert large.amplitude == pytest.approx(amp, abs=1e-4)
    assert large.stable and large.residual <= 1e-9


def test_small_cycle_period_and_amplitude(small):
    assert small.period == pytest.approx(0.4160, abs=2e-4)  # issue: 0.416 tau
    assert small.amplitude == pytest.approx(0.365, abs=1e-3)
    period, amp = simulated_cycle(SMALL_X0)
    assert small.period == pytest.approx(period, abs=1e-4)
    assert small.amplitude == pytest.approx(amp, abs=1e-4)
    assert small.stable


@pytest.mark.parametrize("which", ["large", "small"])
def test_returns_to_x0_and_lies_on_section(which, request):
    orb: Orbit = request.getfixturevalue(which)
    traj = fg.simulate(BASE, t_end=orb.period, dt=orb.period / orb.n_steps, x0=orb.x0)
    assert traj.t[-1] == pytest.approx(orb.period, rel=1e-12)
    np.testing.assert_allclose(traj.x[-1], orb.x0, atol=1e-8)
    sensor = fg.coefficients(BASE).sensor
    assert abs(sensor @ orb.x0[6:]) < 1e-12  # w' = 0: on the section
    # a quarter period later the state is far from x0 (not a fixed point)
    assert np.linalg.norm(traj.x[len(traj.t) // 4] - orb.x0) > 0.1


@pytest.mark.parametrize("which", ["large", "small"])
def test_trivial_multiplier(which, request):
    orb: Orbit = request.getfixturevalue(which)
    assert abs(orb.trivial_multiplier - 1.0) < 1e-6
    assert orb.floquet.shape == (12,) and np.iscomplexobj(orb.floquet)
    assert np.all(np.diff(np.abs(orb.floquet)) <= 1e-12)  # by decreasing modulus
    # Liouville: det M = exp(-N delta T) for the flow (the Jacobian's trace is -N delta); the
    # RK4 map damps the stiff modes a little more ((omega_6 h)^6 / 144 per step: ~2 %)
    delta = fg.coefficients(BASE).delta
    assert np.prod(orb.floquet).real == pytest.approx(math.exp(-6 * delta * orb.period), rel=0.03)
    assert orb.max_multiplier < 1.0


def test_unstable_orbit_between_branch_points(large):
    """The symmetric cycle continued down to lam = 128 is unstable (a real multiplier > 1),
    and a small push along its unstable eigenvector grows by about that factor per period."""
    branch = continue_orbits(BASE, large, "lam", 128.0, max_points=120)
    assert branch.stop_reason == "stop" and branch.values[-1] == pytest.approx(128.0, abs=1e-9)
    p = replace(BASE, lam=128.0)
    orb = periodic_orbit(p, x0=branch.x0[-1], period=float(branch.period[-1]))
    assert orb.iterations <= 2 and not orb.stable
    mu = orb.floquet[0]
    assert abs(mu.imag) < 1e-9 and mu.real > 2.0
    vals, vecs = np.linalg.eig(orb.monodromy)
    v = np.real(vecs[:, np.argmax(np.abs(vals))])
    eps = 1e-7
    traj = fg.simulate(p, t_end=2 * orb.period, dt=orb.period / orb.n_steps, x0=orb.x0 + eps * v, record_dt=orb.period)
    growth = np.linalg.norm(traj.x[-1] - orb.x0) / eps
    assert growth == pytest.approx(mu.real**2, rel=0.05)


def test_default_guess_is_the_paper_state(large):
    again = periodic_orbit(BASE, t_transient=200.0)
    np.testing.assert_allclose(again.x0, large.x0, atol=1e-9)


def test_fixed_point_is_refused():
    with pytest.raises(OrbitNotConverged, match="fewer than twice|fixed point"):
        periodic_orbit(fg.PanelParams(lam=100.0))


def test_unconverged_is_an_error():
    with pytest.raises(OrbitNotConverged, match="no convergence"):
        periodic_orbit(BASE, x0=SMALL_X0, period=0.45, max_iter=1)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(period=-1.0), "period"),
        (dict(dt=0.0), "dt"),
        (dict(t_transient=-1.0), "t_transient"),
        (dict(max_iter=0), "max_iter"),
        (dict(x0=np.zeros(5)), "x0"),
        (dict(dt=0.05), "stability"),
    ],
)
def test_bad_input(kwargs, match):
    with pytest.raises(ValueError, match=match):
        periodic_orbit(BASE, **kwargs)
