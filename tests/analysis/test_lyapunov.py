"""Lyapunov exponents: tangent-linear RK4 + Benettin/QR, checked against known values."""

from __future__ import annotations

import numpy as np
import pytest

import flutter_gym as fg
from flutter_gym import kernels
from flutter_gym.analysis import lorenz_lyapunov_spectrum, lyapunov_exponent, lyapunov_spectrum
from tests.helpers import BASE, DECAY


def test_lorenz_reference_value_through_the_shared_driver():
    # Same Benettin/MGS driver as the panel (model flag in the kernel); reference 0.9056.
    spec = lorenz_lyapunov_spectrum(t_transient=10.0, t_measure=500.0, dt=0.01)
    assert spec[0] == pytest.approx(0.906, abs=0.02)
    assert abs(spec[1]) < 0.01
    # sum = trace = -(sigma + 1 + beta), constant
    assert spec.sum() == pytest.approx(-(10.0 + 1.0 + 8.0 / 3.0), rel=1e-3)


@pytest.mark.parametrize("lam", [300.0, 335.0])
def test_stable_flat_plate_gives_least_damped_eigenvalue(lam):
    # Below lam_c the flat plate is a stable focus: lambda_1 = max Re(eig) of the linearisation
    # (near lam_c the two lowest modes have coalesced, so this is not just -delta/2).
    p = fg.PanelParams(lam=lam)
    expected = np.linalg.eigvals(fg.coefficients(p).linear_matrix(0.0)).real.max()
    got = lyapunov_exponent(p, None, t_transient=20.0, t_measure=300.0)
    assert got == pytest.approx(expected, rel=0.02)


def test_buckled_fixed_point_under_maneuver():
    # n = 4 at lam = 150, Rx = -3 pi^2: the paper's x0 settles on a buckled-down equilibrium.
    man = fg.ConstantPullUp(4.0)
    traj = fg.simulate(BASE, man, 200.0, record_dt=1.0)
    x_eq = traj.x[-1]
    mod = kernels.kernels_for(6)
    jac = np.empty((12, 12))
    mod.jacobian(kernels.pack(fg.coefficients(BASE)), BASE.omega(4.0), x_eq, jac)
    expected = np.linalg.eigvals(jac).real.max()
    assert expected < 0.0
    # all modes share Re = -delta/2 here; the non-normal eigenbasis needs a long average
    got = lyapunov_exponent(BASE, man, t_transient=0.0, t_measure=1000.0, x0=x_eq)
    assert got == pytest.approx(expected, rel=0.02)


def test_periodic_orbit_has_zero_leading_exponent():
    # The three-orbit snap-through limit cycle of the paper's base case (n = 1).
    lle = lyapunov_exponent(BASE, fg.ConstantPullUp(1.0), t_transient=200.0, t_measure=500.0)
    assert abs(lle) < 0.01


def test_full_spectrum_sums_to_jacobian_trace():
    # trace(d x'/d x) = -N delta exactly. RK4's own damping of the stiffest mode
    # (|R(i w h)| < 1, w h = 0.36 for mode 6 at dt = 1e-3) adds 0.5 % at dt = 1e-3; it
    # falls as dt^6 (1.5e-4 at dt = 5e-4).
    trace = -BASE.n_modes * fg.coefficients(BASE).delta
    s = lyapunov_spectrum(BASE, None, t_transient=20.0, t_measure=50.0, dt=1e-3)
    assert s.shape == (12,)
    assert s.sum() == pytest.approx(trace, rel=1e-2)
    s_fine = lyapunov_spectrum(BASE, None, t_transient=20.0, t_measure=50.0, dt=5e-4)
    assert s_fine.sum() == pytest.approx(trace, rel=5e-4)
    assert s[0] == pytest.approx(s[:1].max())


def test_spectrum_k_matches_exponent_and_validates():
    l1 = lyapunov_exponent(BASE, None, t_transient=10.0, t_measure=20.0)
    s = lyapunov_spectrum(BASE, None, t_transient=10.0, t_measure=20.0, k=3)
    assert s.shape == (3,)
    # k = 1 runs the lane-vectorised kernel, k > 1 the QR one: the same linearisation,
    # different rounding
    assert s[0] == pytest.approx(l1, rel=1e-6, abs=1e-9)
    with pytest.raises(ValueError, match="k must be"):
        lyapunov_spectrum(BASE, None, 1.0, 1.0, k=13)
    with pytest.raises(ValueError, match="t_measure"):
        lyapunov_exponent(BASE, None, 1.0, -1.0)
    with pytest.raises(ValueError, match="dt="):
        lyapunov_exponent(BASE, None, 1.0, 1.0, dt=0.05)


def test_lyapunov_of_a_decaying_state_is_unchanged():
    # the state is zeroed after about 200 tau of the 700; -1.3139 without the flush
    assert lyapunov_exponent(DECAY) == pytest.approx(-1.3139, abs=1e-4)
