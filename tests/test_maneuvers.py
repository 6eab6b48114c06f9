"""Pull-up maneuvers: n(tau), the analytic Omega', validation, and the kernels' evaluation."""

from __future__ import annotations

import math

import numpy as np
import pytest

import flutter_gym as fg
from flutter_gym import kernels

SCALE = 1.45e-5


def test_constant():
    m = fg.ConstantPullUp(load_factor=1.67)
    t = np.linspace(0, 5, 7)
    assert np.all(m.load_factor_at(t) == 1.67)
    assert np.all(m.load_factor_rate_at(t) == 0.0)
    assert m.omega(2.0, SCALE) == pytest.approx(0.67 * SCALE)
    assert fg.PanelParams().omega(1.67) == pytest.approx(0.67 * SCALE)


def test_sinusoidal_shape_and_analytic_rate():
    m = fg.SinusoidalPullUp(load_factor=2.0, t_start=1.0, t_end=11.0)
    assert m.load_factor_at(6.0) == pytest.approx(2.0)  # peak at mid-window
    assert m.load_factor_at(0.5) == 1.0 and m.load_factor_at(11.5) == 1.0
    assert m.load_factor_rate_at(0.5) == 0.0 and m.load_factor_rate_at(12.0) == 0.0
    t = np.linspace(1.1, 10.9, 50)
    h = 1e-6
    fd = (m.load_factor_at(t + h) - m.load_factor_at(t - h)) / (2 * h)
    assert np.allclose(m.load_factor_rate_at(t), fd, rtol=1e-7, atol=1e-9)
    # omega = omega0 sin(alpha (t - t1)), alpha = pi/(t2 - t1), omega0 of a steady n = 2 pull-up
    assert m.omega(3.5, SCALE) == pytest.approx(SCALE * math.sin(math.pi * 2.5 / 10))


def test_scheduled_piecewise_linear():
    m = fg.ScheduledPullUp(times=[0.0, 1.0, 3.0], load_factors=[1.0, 3.0, 2.0])
    assert m.load_factor_at(0.5) == pytest.approx(2.0)
    assert m.load_factor_at(2.0) == pytest.approx(2.5)
    assert m.load_factor_at(-1.0) == 1.0 and m.load_factor_at(9.0) == 2.0
    assert m.load_factor_rate_at(0.5) == pytest.approx(2.0)
    assert m.load_factor_rate_at(2.0) == pytest.approx(-0.5)
    assert m.load_factor_rate_at(1.0) == pytest.approx(-0.5)  # right-continuous at knots
    assert m.load_factor_rate_at(5.0) == 0.0 and m.load_factor_rate_at(-1.0) == 0.0
    assert fg.ScheduledPullUp([0.0], [2.0]).load_factor_rate_at(1.0) == 0.0


@pytest.mark.parametrize(
    "make, match",
    [
        (lambda: fg.ConstantPullUp(math.nan), "finite"),
        (lambda: fg.ConstantPullUp("2"), "real number"),
        (lambda: fg.SinusoidalPullUp(2.0, t_start=5.0, t_end=5.0), "t_end > t_start"),
        (lambda: fg.SinusoidalPullUp(2.0, t_start=5.0, t_end=1.0), "t_end > t_start"),
        (lambda: fg.SinusoidalPullUp(math.inf, 0.0, 1.0), "finite"),
        (lambda: fg.ScheduledPullUp([0.0, 2.0, 1.0], [1.0, 2.0, 3.0]), "strictly increasing"),
        (lambda: fg.ScheduledPullUp([0.0, 1.0], [1.0]), "same length"),
        (lambda: fg.ScheduledPullUp([0.0, math.nan], [1.0, 2.0]), "finite"),
        (lambda: fg.ScheduledPullUp([], []), "at least one"),
    ],
)
def test_invalid_maneuvers(make, match):
    with pytest.raises((ValueError, TypeError), match=match):
        make()


@pytest.mark.parametrize(
    "man",
    [
        fg.ConstantPullUp(2.5),
        fg.SinusoidalPullUp(3.0, 0.5, 2.5),
        fg.ScheduledPullUp([0.2, 0.9, 1.0, 2.0], [1.0, 4.0, 4.0, 1.5]),
    ],
)
def test_kernel_evaluation_matches_python(man):
    mod = kernels.kernels_for(2)
    kind, tab = man.encode(SCALE)
    ts = np.concatenate((np.linspace(-0.5, 3.0, 97), [0.2 + 1e-9, 0.9 + 1e-9, 1.5]))
    for t in ts:
        om, omd = mod.maneuver(kind, tab, float(t))
        assert om == pytest.approx(float(man.omega(t, SCALE)), rel=1e-12, abs=1e-20)
        assert omd == pytest.approx(float(man.omega_rate(t, SCALE)), rel=1e-12, abs=1e-20)


def test_kernel_one_sided_limits_at_breakpoints():
    """A step ending at a breakpoint uses the left limit, one starting there the right one;
    a breakpoint within eps of the time (grid rounding) counts as lying on it."""
    mod = kernels.kernels_for(2)
    sine = fg.SinusoidalPullUp(2.0, 1.0, 3.0)
    kind, tab = sine.encode(SCALE)
    k = math.pi / 2.0
    assert mod.maneuver_eps(kind, tab, 1.0, -1, 1e-9)[1] == 0.0
    assert mod.maneuver_eps(kind, tab, 1.0, +1, 1e-9)[1] == pytest.approx(SCALE * k)
    assert mod.maneuver_eps(kind, tab, 3.0, -1, 1e-9)[1] == pytest.approx(-SCALE * k)
    assert mod.maneuver_eps(kind, tab, 3.0, +1, 1e-9)[1] == 0.0
    assert mod.maneuver_eps(kind, tab, 1.0 + 1e-12, -1, 1e-9)[1] == 0.0
    assert mod.maneuver_eps(kind, tab, 1.0 - 1e-12, +1, 1e-9)[1] == pytest.approx(SCALE * k)
    ramp = fg.ScheduledPullUp([0.0, 1.0, 2.0], [1.0, 3.0, 3.0])
    kind, tab = ramp.encode(SCALE)
    assert mod.maneuver_eps(kind, tab, 1.0, -1, 1e-9)[1] == pytest.approx(2 * SCALE)
    assert mod.maneuver_eps(kind, tab, 1.0, +1, 1e-9)[1] == 0.0
    # the stage evaluation inside a pulse (angle addition) equals direct evaluation
    kind, tab = sine.encode(SCALE)
    vals = mod.stage_maneuver(kind, tab, 1.7, 0.01)
    direct = [
        sine.omega(1.7, SCALE),
        sine.omega_rate(1.7, SCALE),
        sine.omega(1.705, SCALE),
        sine.omega_rate(1.705, SCALE),
        sine.omega(1.71, SCALE),
        sine.omega_rate(1.71, SCALE),
    ]
    assert np.allclose(vals, direct, rtol=1e-12, atol=1e-22)
