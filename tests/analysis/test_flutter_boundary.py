"""Flutter boundary (eigenvalue tracking) and linear flutter analysis vs closed forms and the paper.

Paper values (Sipcic & Morino 1991, Sec. III) and ours, 6 modes, damping="paper":

    case                          paper    ours      (pinned below)
    P=0,  Rx=0, n=1               342.2    343.590   (+0.4 %)
    P=0,  Rx=0, n=3               359.5    348.947   (-2.9 %)
    P=30, Rx=0, n=3               346.0    343.686   (-0.7 %)
    P=60, Rx=0, n=3               341.7    346.372   (+1.4 %, trend 30 -> 60 reversed, see below)
    P=60, Rx=0, n=1               361      358.330   (-0.7 %)
    P=60, Rx=0, n=2               353      351.246   (-0.5 %)
    Rx=-1.5 pi^2, n=1, 2, 3       228, 230, 233   227.496, 230.038, 237.281
"""

from __future__ import annotations

import functools
import math
from dataclasses import replace

import numpy as np
import pytest
import scipy.linalg
import scipy.optimize

import flutter_gym as fg
from flutter_gym.analysis import equilibria, flutter_boundary, linear_eigenvalues

PI = math.pi


@functools.cache
def lam_c_of(params: fg.PanelParams, n: float = 1.0) -> float:
    """flutter_boundary, cached: several tests look at the same case."""
    return flutter_boundary(params, n)


def two_mode_closed_form(params: fg.PanelParams) -> float:
    """Flutter lam of the flat 2-mode plate (P = 0, n = 1, -pi^2 < Rx), in closed form.

    With N = 2, g11 = pi^4 + pi^2 Rx, g22 = 16 pi^4 + 4 pi^2 Rx and
    g12 = 2 lam (1*2)/(1 - 4) * 2 = -8 lam/3, g21 = +8 lam/3, so the eigenvalues of G are
        k = kr +- sqrt(q^2 - 64 lam^2/9),   kr = (g11 + g22)/2,  q = (g22 - g11)/2.
    Without damping the frequencies coalesce (k turns complex) at lam = 3 q/8.
    The damping is delta I (the same on both modes), so each k gives the state eigenvalues
    s = (-delta +- sqrt(delta^2 - 4 k))/2. With z = delta^2 - 4 k, Re s = 0 requires
    Re sqrt(z) = delta, i.e. |z| + Re z = 2 delta^2, i.e. |z|^2 = (delta^2 + 4 kr)^2, i.e.
        Im(k)^2 = delta^2 Re(k)     (stable for Im(k)^2 < delta^2 Re(k)).
    Here Im(k)^2 = 64 lam^2/9 - q^2, Re(k) = kr and delta^2 = c^2 lam with
    c = damping_factor sqrt(mu/M) (delta depends on lam), so the boundary solves the quadratic
        (64/9) lam^2 - c^2 kr lam - q^2 = 0
        lam_c = [c^2 kr + sqrt(c^4 kr^2 + (256/9) q^2)] / (128/9).
    (The flat plate is the only equilibrium: det(G + S diag(cubic)) > 0 for S >= 0.)
    """
    g11 = PI**4 + PI**2 * params.rx
    g22 = 16 * PI**4 + 4 * PI**2 * params.rx
    kr, q = (g11 + g22) / 2, (g22 - g11) / 2
    c2 = params.damping_factor**2 * params.mu_over_mach
    return (c2 * kr + math.sqrt(c2**2 * kr**2 + 256 / 9 * q**2)) / (128 / 9)


@pytest.mark.parametrize("rx", [0.0, -0.5 * PI**2, 2 * PI**2])
@pytest.mark.parametrize("damping", ["paper", "high_mach"])
def test_two_mode_closed_form(rx, damping):
    params = fg.PanelParams(n_modes=2, rx=rx, damping=damping)
    assert flutter_boundary(params) == pytest.approx(two_mode_closed_form(params), rel=1e-9)


def test_two_mode_value_and_damping_effect():
    params = fg.PanelParams(n_modes=2)
    lam_c = flutter_boundary(params)
    assert lam_c == pytest.approx(274.2335, abs=1e-4)
    # damping delays flutter beyond the undamped coalescence point 3 q/8 = 45 pi^4/16
    assert lam_c > 45 * PI**4 / 16


def flat_plate_reference(params: fg.PanelParams) -> float:
    """brentq on max Re eig of the lead's flat-plate state matrix (independent path)."""

    def m(lam: float) -> float:
        return scipy.linalg.eigvals(fg.coefficients(replace(params, lam=lam)).linear_matrix()).real.max()

    return scipy.optimize.brentq(m, 300.0, 400.0, xtol=1e-10)


def test_six_mode_flat_plate_within_one_percent_of_paper():
    params = fg.PanelParams()
    lam_c = lam_c_of(params)
    assert lam_c == pytest.approx(342.2, rel=0.01)  # paper: 342.2
    assert lam_c == pytest.approx(343.5902, abs=1e-3)  # ours, +0.41 %
    assert lam_c == pytest.approx(flat_plate_reference(params), abs=1e-6)


def test_converged_in_modes():
    """Paper Sec. III.A / Fig. 2: six modes are converged, two are not."""
    lam = {n: lam_c_of(fg.PanelParams(n_modes=n)) for n in (2, 4, 6, 8)}
    assert abs(lam[8] - lam[6]) < 1e-3 * lam[6]  # 343.824 vs 343.590
    assert abs(lam[2] - lam[6]) > 0.15 * lam[6]  # 274.2: far off
    assert lam[4] == pytest.approx(341.1154, abs=1e-3)
    assert lam[8] == pytest.approx(343.8242, abs=1e-3)


def test_boundary_separates_stable_from_unstable():
    """Just below lam_c a stable equilibrium exists, just above none (tracking is exact)."""
    for params, n in [
        (fg.PanelParams(), 3.0),
        (fg.PanelParams(rx=-1.5 * PI**2), 2.0),
        (fg.PanelParams(rx=-3 * PI**2), 3.0),
    ]:
        lam_c = lam_c_of(params, n)
        assert any(e.stable for e in equilibria(replace(params, lam=lam_c - 0.01), n))
        assert not any(e.stable for e in equilibria(replace(params, lam=lam_c + 0.01), n))


@pytest.mark.slow
def test_boundary_random_cases_against_grid():
    """Seeded random (Rx, P, n): stable just below lam_c, and no stable equilibrium on a
    4-wide grid from lam_c + 0.01 to 1.25 lam_c (what a scan would see)."""
    rng = np.random.default_rng(1)
    for _ in range(3):
        params = fg.PanelParams(
            rx=float(rng.uniform(-6, 2) * PI**2), pressure=float(rng.choice([0.0, rng.uniform(-80, 80)]))
        )
        n = float(rng.choice([1.0, rng.uniform(0, 5)]))
        lam_c = flutter_boundary(params, n)
        assert any(e.stable for e in equilibria(replace(params, lam=lam_c - 0.01), n))
        for lam in np.arange(lam_c + 0.01, 1.25 * lam_c, 4.0):
            assert not any(e.stable for e in equilibria(replace(params, lam=float(lam)), n)), (params, n, lam)


def test_load_factor_raises_boundary_at_zero_pressure():
    """Paper Sec. III.C: lam_c = 342.2 (n = 1) -> 359.5 (n = 3): the maneuver stabilises."""
    lam1 = lam_c_of(fg.PanelParams(), 1.0)
    lam3 = lam_c_of(fg.PanelParams(), 3.0)
    assert lam3 > lam1
    assert lam3 == pytest.approx(348.9472, abs=1e-3)  # paper 359.5: ours 2.9 % lower


def test_pressure_at_n3():
    """Paper Sec. III.D (n = 3): lam_c = 359.5, 346.0, 341.7 for P = 0, 30, 60 (decreasing).

    Here the pull-up enters only as the load Omega v, which has the shape of p: it is an
    equivalent pressure P_eq = P - (beta lam/mu)(a/h) Omega = P - 34.7 near lam = 345, n = 3
    (gamma Omega^2 ~ 1e-5 is negligible), and the model is symmetric under (a, P) -> (-a, -P).
    So lam_c depends on |P_eq| = 34.7, 4.7, 25.3 for P = 0, 30, 60: it decreases from P = 0 to
    30 (as the paper says) but rises again from 30 to 60 -- the paper's 341.7 at P = 60 is
    below its own 342.2 for the unloaded plate and cannot hold in this model. We pin ours.
    """
    lam = {p: lam_c_of(fg.PanelParams(pressure=p), 3.0) for p in (0.0, 30.0, 60.0)}
    assert lam[0.0] > lam[30.0]  # paper's direction holds
    assert lam[60.0] > lam[30.0]  # paper's 346.0 -> 341.7 does not
    assert lam[30.0] == pytest.approx(343.6856, abs=1e-3)  # paper 346.0
    assert lam[60.0] == pytest.approx(346.3718, abs=1e-3)  # paper 341.7


def test_pressure_sign_symmetry():
    assert flutter_boundary(fg.PanelParams(pressure=-60.0)) == pytest.approx(
        lam_c_of(fg.PanelParams(pressure=60.0)), rel=1e-9
    )


def test_maneuver_lowers_boundary_at_p60():
    """Paper Sec. III.E (P = 60): lam_c = 361 (n = 1), 353 (n = 2); at lam = 355 the n = 1
    panel is at a fixed point and the n = 2 panel flutters (Fig. 8)."""
    lam1 = lam_c_of(fg.PanelParams(pressure=60.0), 1.0)
    lam2 = lam_c_of(fg.PanelParams(pressure=60.0), 2.0)
    assert lam2 < 355.0 < lam1
    assert lam1 == pytest.approx(358.3301, abs=1e-3)  # paper 361
    assert lam2 == pytest.approx(351.2463, abs=1e-3)  # paper 353


def test_load_factor_raises_boundary_with_compression():
    """Paper Sec. III.F (Rx = -1.5 pi^2): lam_c = 228, 230, 233 for n = 1, 2, 3."""
    params = fg.PanelParams(rx=-1.5 * PI**2)
    lam = [lam_c_of(params, n) for n in (1.0, 2.0, 3.0)]
    assert lam[0] < lam[1] < lam[2]
    np.testing.assert_allclose(lam, [227.4961, 230.0376, 237.2812], atol=1e-3)  # paper 228, 230, 233


def test_buckled_base_case_consistent_with_paper_responses():
    """Paper Sec. III.B (lam = 150, Rx = -3 pi^2): n = 1 periodic and n = 1.28 chaotic (so no
    stable fixed point), n = 3 a fixed point."""
    params = fg.PanelParams(rx=-3 * PI**2)
    assert lam_c_of(params, 1.0) < 150.0
    assert lam_c_of(params, 1.28) < 150.0
    assert lam_c_of(params, 3.0) > 150.0
    assert lam_c_of(params, 1.0) == pytest.approx(121.8509, abs=1e-3)
    assert lam_c_of(params, 3.0) == pytest.approx(158.1410, abs=1e-3)


def test_signed_damping_has_no_stable_state():
    with pytest.warns(fg.params.NegativeDampingWarning):
        assert flutter_boundary(fg.PanelParams(damping="signed")) == 0.0


def test_linear_eigenvalues_two_mode_closed_form():
    params = fg.PanelParams(n_modes=2)
    lams = np.array([50.0, 200.0, 273.0, 280.0, 400.0])
    eig = linear_eigenvalues(params, lams)
    g11, g22 = PI**4, 16 * PI**4
    for lam, row in zip(lams, eig):
        k = (g11 + g22) / 2 + np.array([1, -1]) * np.sqrt(complex(((g22 - g11) / 2) ** 2 - 64 * lam**2 / 9))
        delta = params.damping_factor * math.sqrt(lam * params.mu_over_mach)
        s = np.concatenate(((-delta + np.sqrt(delta**2 - 4 * k)) / 2, (-delta - np.sqrt(delta**2 - 4 * k)) / 2))
        np.testing.assert_allclose(np.sort_complex(row), np.sort_complex(s), rtol=1e-10)


def test_linear_eigenvalues_cross_at_boundary():
    """The largest real part changes sign at lam_c, for the flat and the deflected plate;
    with damping the two lowest frequencies have already coalesced just below lam_c, while
    at lam = 300 all six are distinct."""
    for params, n in [(fg.PanelParams(), 1.0), (fg.PanelParams(), 3.0)]:
        lam_c = lam_c_of(params, n)
        eig = linear_eigenvalues(params, [300.0, lam_c - 0.01, lam_c + 0.01], n)
        assert eig[1].real.max() < 0 < eig[2].real.max()
        freq_300 = np.sort(eig[0].imag[eig[0].imag > 0])
        assert freq_300.size == 6 and np.all(np.diff(freq_300) > 1.0)
        freq_c = np.sort(eig[1].imag[eig[1].imag > 0])
        assert freq_c[1] - freq_c[0] < 1e-6 * freq_c[0]


@pytest.mark.parametrize("bad", [math.nan, math.inf])
def test_bad_load_factor(bad):
    with pytest.raises(ValueError, match=r"load_factor.*(nan|inf)"):
        flutter_boundary(fg.PanelParams(), bad)


def test_bad_inputs():
    with pytest.raises(TypeError, match="PanelParams"):
        flutter_boundary("params")
    with pytest.raises(TypeError, match="load_factor"):
        flutter_boundary(fg.PanelParams(), "3")
    with pytest.raises(ValueError, match="lam_max"):
        flutter_boundary(fg.PanelParams(), lam_max=-1.0)
    with pytest.raises(ValueError, match="lam_values"):
        linear_eigenvalues(fg.PanelParams(), [-1.0, 2.0])
    with pytest.raises(TypeError, match="PanelParams"):
        linear_eigenvalues(None, [1.0])
